/*
 * kanegen total force for models whose equations are explicit (elastic rods, see
 * kanegen.elastic), included from templates/ when such a model is compiled. The model-specific header gives
 * mass_matrix and forcing_terms entry by entry; kg_rhs.h adds the first-order form, reusing
 * kg_tree.h's L^T D L factorisation along the coordinate tree (rods on different branches do
 * not couple in M either). KG_SCALAR / KG_FN as in kg_tree.h.
 *
 * Units: SI. q in m (modal amplitudes), u = dq/dt, t in s, p the parameter vector, inputs the
 * load magnitudes (N).
 */

/* total generalized force F(q, u, t) of M du/dt = F (N): the sum of the kinds */
static void KG_FN(forcing)(const KG_SCALAR *q, const KG_SCALAR *u, double t, const double *p,
                           const KG_SCALAR *inputs, KG_SCALAR *F)
{
    KG_SCALAR terms[KG_NKIND * KG_NQ];
    KG_FN(forcing_terms)(q, u, t, p, inputs, terms);
    for (int r = 0; r < KG_NQ; ++r) {
        F[r] = 0;
        for (int k = 0; k < KG_NKIND; ++k) F[r] += terms[k * KG_NQ + r];
    }
}

