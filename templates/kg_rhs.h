/*
 * kanegen first-order form, included from templates/ after the model's mass_matrix and
 * forcing. KG_SCALAR / KG_FN as in kg_tree.h.
 *
 * Rigid-tree models (kg_equations.h defines KG_TREE_EQUATIONS) whose forcing is one
 * Newton-Euler pass (KG_SINGLE_PASS: every velocity-product kind is in the model) solve for
 * the accelerations by the articulated-body algorithm (kg_aba.h), O(N) in the bodies. The
 * others -- rod models' explicit equations, and trees with prescribed motion whose forcing
 * leaves a velocity-product kind out -- factorise the mass matrix along the coordinate tree
 * (kg_tree.h's L^T D L, no pivoting, valid for complex-step arguments) and solve M du/dt = F.
 */
#if defined(KG_TREE_EQUATIONS) && KG_SINGLE_PASS
#include "kg_aba.h"

/* first-order form x = (q, u): dx/dt = (u, qdd), qdd by the articulated-body algorithm */
static void KG_FN(rhs)(double t, const KG_SCALAR *x, const double *p, const KG_SCALAR *inputs,
                       KG_SCALAR *dx)
{
    const KG_SCALAR *q = x, *u = x + KG_NQ;
    KG_FN(joints_t) J;
    KG_SCALAR mass[KG_NB], h[KG_NB][3], Io[KG_NB][9], f_ext[KG_NB][6];
    KG_SCALAR a_base[3], g[3], a0[3], joint[KG_NJOINT][KG_NQ], tau[KG_NQ];
    KG_FN(joint_kinematics)(q, u, KG_SPEEDS_ALL, t, p, &J);
    KG_FN(body_inertia)(p, mass, h, Io);
    KG_FN(applied_wrenches)(&J, p, inputs, f_ext);
    KG_FN(base_acceleration)(p, inputs, a_base, g);
    KG_FN(joint_forces)(q, u, p, joint);
    for (int a = 0; a < 3; ++a) a0[a] = a_base[a] - g[a];
    for (int r = 0; r < KG_NQ; ++r) {
        tau[r] = joint[0][r];
        for (int k = 1; k < KG_NJOINT; ++k) tau[r] += joint[k][r];
    }
    KG_FN(aba)(&J, mass, (const KG_SCALAR (*)[3])h, (const KG_SCALAR (*)[9])Io, u, a0,
               (const KG_SCALAR (*)[6])f_ext, tau, dx + KG_NQ);
    for (int r = 0; r < KG_NQ; ++r) dx[r] = u[r];
}
#else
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
#endif

/* the joint laws a small-motion model keeps nonlinear (for both scalar types) */
#include "kg_joint_laws.h"
