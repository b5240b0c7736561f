/*
 * kanegen public kernels (included from templates/ when a model is compiled), written once
 * against the model-specific functions of <model>_model.h: joint_kinematics, body_inertia,
 * joint_forces, applied_wrenches and base_acceleration. KG_SCALAR / KG_FN as in kg_tree.h.
 *
 * Units: SI. q in m or rad, u = dq/dt, t in s, p the parameter vector, inputs the input channels
 * (loads in N or N m, ground acceleration in m/s^2).
 */
#ifndef KG_TREE_EQUATIONS
#define KG_TREE_EQUATIONS 1   /* a rigid tree: kg_rhs.h may use the articulated-body algorithm */
#endif

/* generalized mass matrix M(q, t), row-major KG_NQ x KG_NQ (kg, kg m, kg m^2) */
static void KG_FN(mass_matrix)(const KG_SCALAR *q, const double *p, double t, KG_SCALAR *M)
{
    KG_FN(joints_t) J;
    KG_SCALAR mass[KG_NB], h[KG_NB][3], Io[KG_NB][9];
    KG_FN(joint_kinematics)(q, 0, 0, t, p, &J);
    KG_FN(body_inertia)(p, mass, h, Io);
    KG_FN(crba)(&J, mass, h, (const KG_SCALAR (*)[9])Io, M);
}

/* velocity-product generalized force of the speeds selected by mask (KG_SPEEDS_*) */
static void KG_FN(velocity_pass)(const KG_SCALAR *q, const KG_SCALAR *u, int mask, double t,
                                 const double *p, const KG_SCALAR *mass, const KG_SCALAR (*h)[3],
                                 const KG_SCALAR (*Io)[9], KG_SCALAR *out)
{
    KG_FN(joints_t) J;
    KG_SCALAR zero3[3] = {0, 0, 0};
    KG_FN(joint_kinematics)(q, u, mask, t, p, &J);
    KG_FN(rnea)(&J, mass, h, Io, (mask & KG_SPEEDS_FREE) ? u : 0, 0, zero3, 0, out, 0, 0);
    for (int r = 0; r < KG_NQ; ++r) out[r] = -out[r];
}

/* generalized forces by kind: terms[k * KG_NQ + r] for the k-th entry of KG_KINDS */
static void KG_FN(forcing_terms)(const KG_SCALAR *q, const KG_SCALAR *u, double t, const double *p,
                                 const KG_SCALAR *inputs, KG_SCALAR *terms)
{
    KG_FN(joints_t) J;
    KG_SCALAR mass[KG_NB], h[KG_NB][3], Io[KG_NB][9], f_ext[KG_NB][6];
    KG_SCALAR a_base[3], g[3], zero3[3] = {0, 0, 0}, tau[KG_NQ], va[KG_NQ], vb[KG_NQ];
    KG_SCALAR joint[KG_NJOINT][KG_NQ];
    KG_FN(joint_kinematics)(q, u, 0, t, p, &J);   /* positions only */
    KG_FN(body_inertia)(p, mass, h, Io);
    KG_FN(applied_wrenches)(&J, p, inputs, f_ext);
    KG_FN(base_acceleration)(p, inputs, a_base, g);
    KG_FN(joint_forces)(q, u, p, joint);
    for (int k = 0; k < KG_NKIND; ++k) {
        KG_SCALAR *out = &terms[k * KG_NQ];
        const int kind = KG_KINDS[k];
        const KG_SCALAR (*hc)[3] = (const KG_SCALAR (*)[3])h;
        const KG_SCALAR (*Ic)[9] = (const KG_SCALAR (*)[9])Io;
        switch (kind) {
        case KG_KIND_GRAVITY:
        case KG_KIND_BASE:
        case KG_KIND_APPLIED: {
            KG_SCALAR a0[3];
            for (int a = 0; a < 3; ++a)
                a0[a] = kind == KG_KIND_GRAVITY ? -g[a] : (kind == KG_KIND_BASE ? a_base[a] : zero3[a]);
            KG_FN(rnea)(&J, mass, hc, Ic, 0, 0, a0,
                        kind == KG_KIND_APPLIED ? (const KG_SCALAR (*)[6])f_ext : 0, tau, 0, 0);
            for (int r = 0; r < KG_NQ; ++r) out[r] = -tau[r];
            break;
        }
        case KG_KIND_VELOCITY:
            KG_FN(velocity_pass)(q, u, KG_SPEEDS_FREE, t, p, mass, hc, Ic, out);
            break;
        case KG_KIND_CENTRIFUGAL:
            KG_FN(velocity_pass)(q, u, KG_SPEEDS_PRESCRIBED, t, p, mass, hc, Ic, out);
            break;
        case KG_KIND_CORIOLIS:  /* cross terms: V(u, w) - V(u, 0) - V(0, w) */
            KG_FN(velocity_pass)(q, u, KG_SPEEDS_FREE | KG_SPEEDS_PRESCRIBED, t, p, mass, hc, Ic, out);
            KG_FN(velocity_pass)(q, u, KG_SPEEDS_FREE, t, p, mass, hc, Ic, va);
            KG_FN(velocity_pass)(q, u, KG_SPEEDS_PRESCRIBED, t, p, mass, hc, Ic, vb);
            for (int r = 0; r < KG_NQ; ++r) out[r] -= va[r] + vb[r];
            break;
        case KG_KIND_EULER:
            KG_FN(velocity_pass)(q, u, KG_ACCEL_PRESCRIBED, t, p, mass, hc, Ic, out);
            break;
        default:
            for (int r = 0; r < KG_NQ; ++r) out[r] = joint[kind - KG_KIND_SPRING][r];
        }
    }
}

/* total generalized force F(q, u, t) of M du/dt = F (N or N m): one tree pass when every
   velocity term is in the model, else the sum of the kinds it has */
static void KG_FN(forcing)(const KG_SCALAR *q, const KG_SCALAR *u, double t, const double *p,
                           const KG_SCALAR *inputs, KG_SCALAR *F)
{
#if KG_SINGLE_PASS
    KG_FN(joints_t) J;
    KG_SCALAR mass[KG_NB], h[KG_NB][3], Io[KG_NB][9], f_ext[KG_NB][6];
    KG_SCALAR a_base[3], g[3], a0[3], joint[KG_NJOINT][KG_NQ];
    KG_FN(joint_kinematics)(q, u, KG_SPEEDS_ALL, t, p, &J);
    KG_FN(body_inertia)(p, mass, h, Io);
    KG_FN(applied_wrenches)(&J, p, inputs, f_ext);
    KG_FN(base_acceleration)(p, inputs, a_base, g);
    KG_FN(joint_forces)(q, u, p, joint);
    for (int a = 0; a < 3; ++a) a0[a] = a_base[a] - g[a];
    KG_FN(rnea)(&J, mass, (const KG_SCALAR (*)[3])h, (const KG_SCALAR (*)[9])Io, u, 0, a0,
                (const KG_SCALAR (*)[6])f_ext, F, 0, 0);
    for (int r = 0; r < KG_NQ; ++r) {
        F[r] = -F[r];
        for (int k = 0; k < KG_NJOINT; ++k) F[r] += joint[k][r];
    }
#else
    KG_SCALAR terms[KG_NKIND * KG_NQ];
    KG_FN(forcing_terms)(q, u, t, p, inputs, terms);
    for (int r = 0; r < KG_NQ; ++r) {
        F[r] = 0;
        for (int k = 0; k < KG_NKIND; ++k) F[r] += terms[k * KG_NQ + r];
    }
#endif
}

/*
 * Body states in ground (base) axes: origin position (m) and rotation relative to the base,
 * velocity (omega; v of the origin) relative to the base, and absolute acceleration
 * (alpha; classical acceleration of the origin, including the ground's acceleration).
 */
static void KG_FN(body_states)(const KG_SCALAR *q, const KG_SCALAR *u, const KG_SCALAR *qdd, double t,
                               const double *p, const KG_SCALAR *inputs, KG_SCALAR (*pos)[3],
                               KG_SCALAR (*R)[9], KG_SCALAR (*vel)[6], KG_SCALAR (*acc)[6])
{
    KG_FN(joints_t) J;
    KG_SCALAR mass[KG_NB], h[KG_NB][3], Io[KG_NB][9], a_base[3], g[3], tau[KG_NQ];
    KG_SCALAR v[KG_NB][6], a[KG_NB][6];
    KG_FN(joint_kinematics)(q, u, KG_SPEEDS_ALL, t, p, &J);
    KG_FN(body_inertia)(p, mass, h, Io);
    KG_FN(base_acceleration)(p, inputs, a_base, g);
    KG_FN(global_frames)(&J, R, pos);
    KG_FN(rnea)(&J, mass, (const KG_SCALAR (*)[3])h, (const KG_SCALAR (*)[9])Io, u, qdd, a_base, 0,
                tau, v, a);
    for (int i = 0; i < KG_NB; ++i) {
        KG_SCALAR wv[3];
        KG_FN(cross3)(v[i], &v[i][3], wv);  /* classical = spatial + omega x v */
        for (int c = 0; c < 3; ++c) {
            vel[i][c] = R[i][3 * c] * v[i][0] + R[i][3 * c + 1] * v[i][1] + R[i][3 * c + 2] * v[i][2];
            vel[i][3 + c] = R[i][3 * c] * v[i][3] + R[i][3 * c + 1] * v[i][4] + R[i][3 * c + 2] * v[i][5];
        }
        {
            KG_SCALAR lin[3] = {a[i][3] + wv[0], a[i][4] + wv[1], a[i][5] + wv[2]};
            for (int c = 0; c < 3; ++c) {
                acc[i][c] = R[i][3 * c] * a[i][0] + R[i][3 * c + 1] * a[i][1] + R[i][3 * c + 2] * a[i][2];
                acc[i][3 + c] = R[i][3 * c] * lin[0] + R[i][3 * c + 1] * lin[1] + R[i][3 * c + 2] * lin[2];
            }
        }
    }
}

/* energies relative to the base frame (J): out[0] kinetic, out[1] gravity potential,
   out[2] joint-spring potential */
static void KG_FN(energy)(const KG_SCALAR *q, const KG_SCALAR *u, double t, const double *p,
                          KG_SCALAR *out)
{
    KG_FN(joints_t) J;
    KG_SCALAR mass[KG_NB], h[KG_NB][3], Io[KG_NB][9], a_base[3], g[3], tau[KG_NQ];
    KG_SCALAR v[KG_NB][6], R[KG_NB][9], pos[KG_NB][3], zero_in[KG_NIN], zero3[3] = {0, 0, 0};
    for (int i = 0; i < KG_NIN; ++i) zero_in[i] = 0;
    KG_FN(joint_kinematics)(q, u, KG_SPEEDS_FREE | KG_SPEEDS_PRESCRIBED, t, p, &J);
    KG_FN(body_inertia)(p, mass, h, Io);
    KG_FN(base_acceleration)(p, zero_in, a_base, g);
    KG_FN(global_frames)(&J, R, pos);
    KG_FN(rnea)(&J, mass, (const KG_SCALAR (*)[3])h, (const KG_SCALAR (*)[9])Io, u, 0, zero3, 0,
                tau, v, 0);
    out[0] = out[1] = 0;
    for (int i = 0; i < KG_NB; ++i) {
        KG_SCALAR Iv[6], Rh[3];
        KG_FN(inertia_motion)(mass[i], h[i], Io[i], v[i], Iv);
        for (int k = 0; k < 6; ++k) out[0] += 0.5 * v[i][k] * Iv[k];
        for (int a = 0; a < 3; ++a)
            Rh[a] = R[i][3 * a] * h[i][0] + R[i][3 * a + 1] * h[i][1] + R[i][3 * a + 2] * h[i][2];
        for (int a = 0; a < 3; ++a) out[1] -= g[a] * (mass[i] * pos[i][a] + Rh[a]);
    }
    out[2] = KG_FN(spring_energy)(q, p);
}
