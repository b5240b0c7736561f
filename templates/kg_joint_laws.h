/*
 * kanegen: the joint laws a small-motion model keeps nonlinear, included from templates/ at the
 * end of kg_rhs.h (once per scalar type: KG_SCALAR / KG_FN as in kg_tree.h; no include guard
 * on the function). They have no part a linearisation at the equilibrium may keep whole: Coulomb
 * friction, cubic springs, quadratic dampers, backlash, bilinear springs and the model's
 * generalized forces (expressions of q and u, nonlinear in general). The small-motion
 * model (no large_motion) simulates them in full: its linear part holds their first-order
 * terms at the equilibrium (the complex step's, kg_complex_part.h's kg_joint_law_slopes), the
 * remainder is integrated with them (kg_integrate_laws, kanegen.joint_laws).
 */
#ifndef KG_JOINT_LAW
/* the kinds of those laws */
#define KG_JOINT_LAW(kind) ((kind) == KG_KIND_FRICTION || (kind) == KG_KIND_CUBIC ||             \
                            (kind) == KG_KIND_QUADRATIC_DAMPER || (kind) == KG_KIND_GAP ||      \
                            (kind) == KG_KIND_BILINEAR || (kind) == KG_KIND_GENERALIZED)
#endif

/* the laws' forces at each coordinate, out[r] (N or N m) -- a tree's from its joint forces
   alone (no tree pass: the exponential integrator's fixed point calls this a few times a
   substep, and the forcing by kind cost 20x more on a 3-DOF chain), a rod model's from its
   forcing by kind */
static void KG_FN(joint_laws)(const KG_SCALAR *q, const KG_SCALAR *u, const double *p,
                              KG_SCALAR *out)
{
#if defined(KG_TREE_EQUATIONS)
    KG_SCALAR joint[KG_NJOINT][KG_NQ];
    KG_FN(joint_forces)(q, u, p, joint);
    for (int r = 0; r < KG_NQ; ++r) {
        out[r] = 0.0;
        for (int k = 0; k < KG_NJOINT; ++k)
            if (KG_JOINT_LAW(KG_KIND_SPRING + k)) out[r] += joint[k][r];
    }
#else
    KG_SCALAR terms[KG_NKIND * KG_NQ], zero_in[KG_NIN];
    for (int i = 0; i < KG_NIN; ++i) zero_in[i] = 0.0;
    KG_FN(forcing_terms)(q, u, 0.0, p, zero_in, terms);
    for (int r = 0; r < KG_NQ; ++r) {
        out[r] = 0.0;
        for (int k = 0; k < KG_NKIND; ++k)
            if (KG_JOINT_LAW(KG_KINDS[k])) out[r] += terms[k * KG_NQ + r];
    }
#endif
}
