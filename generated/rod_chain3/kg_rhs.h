/*
 * kanegen first-order form (copied verbatim into every generated model), included after the
 * model's mass_matrix and forcing. KG_SCALAR / KG_FN as in kg_tree.h; the mass matrix is
 * factorised along the coordinate tree (kg_tree.h's L^T D L), no pivoting, valid for
 * complex-step arguments.
 */

/* first-order form x = (q, u): dx/dt = (u, M^-1 F) */
static void KG_FN(rhs)(double t, const KG_SCALAR *x, const double *p, const KG_SCALAR *inputs,
                       KG_SCALAR *dx)
{
    KG_SCALAR M[KG_NQ * KG_NQ];
    KG_FN(mass_matrix)(x, p, t, M);
    KG_FN(forcing)(x, x + KG_NQ, t, p, inputs, dx + KG_NQ);
    KG_FN(ltdl)(M);
    KG_FN(ltdl_solve)(M, dx + KG_NQ);
    for (int r = 0; r < KG_NQ; ++r) dx[r] = x[KG_NQ + r];
}
