/*
 * kanegen tree assembly of Kane's equations (included from templates/ when a model is compiled).
 *
 * Included once per scalar type: KG_SCALAR is `double` for the kernels and `double complex`
 * for complex-step derivatives (exact Jacobians and linear matrices); KG_FN(name) gives each
 * instantiation its own names. No include guard on purpose.
 *
 * Conventions (Featherstone's spatial notation, body axes):
 *   motion vector  m = (omega; v), v the velocity of the body-fixed point at the body origin;
 *   force vector   f = (moment about the body origin; force);
 *   joint i: E = parent->child direction cosines (row-major), r = child origin in parent axes.
 * Kane's generalized inertia forces sum_k (m_k v_k^r . a_k + omega_k^r . (I_k alpha_k + ...)) over
 * the bodies k carried by DOF r are accumulated here body by body along the tree: the partial
 * velocities of DOF r are the joint columns S_r carried outward by the shifter transforms X, so
 * the mass matrix is S_r^T (composite inertia) S_s and the forcing is S_r^T (body wrenches summed
 * outward) -- O(N) and O(N d) work instead of an O(n^2) symbolic expansion.
 */

#include "kg_kinks.h"   /* |x|, min, max, sign for both scalar types (the joint laws' kinks) */

typedef struct {
    KG_SCALAR E[KG_NB][9];   /* parent -> child direction cosines, row-major */
    KG_SCALAR r[KG_NB][3];   /* child origin relative to parent origin, parent axes, m */
    KG_SCALAR S[KG_NB][36];  /* free joint columns (omega; v), column c at S[6c .. 6c+5] */
    KG_SCALAR vp[KG_NB][6];  /* joint velocity from prescribed coordinates */
    KG_SCALAR c[KG_NB][6];   /* velocity-product joint acceleration dS/dt u (+ prescribed) */
} KG_FN(joints_t);

/* out = X in (motion vector, parent -> child) */
static inline void KG_FN(x_motion)(const KG_SCALAR *E, const KG_SCALAR *r, const KG_SCALAR *in,
                                   KG_SCALAR *out)
{
    KG_SCALAR d0 = in[3] - (r[1] * in[2] - r[2] * in[1]);
    KG_SCALAR d1 = in[4] - (r[2] * in[0] - r[0] * in[2]);
    KG_SCALAR d2 = in[5] - (r[0] * in[1] - r[1] * in[0]);
    out[0] = E[0] * in[0] + E[1] * in[1] + E[2] * in[2];
    out[1] = E[3] * in[0] + E[4] * in[1] + E[5] * in[2];
    out[2] = E[6] * in[0] + E[7] * in[1] + E[8] * in[2];
    out[3] = E[0] * d0 + E[1] * d1 + E[2] * d2;
    out[4] = E[3] * d0 + E[4] * d1 + E[5] * d2;
    out[5] = E[6] * d0 + E[7] * d1 + E[8] * d2;
}

/* out = X^T in (force vector, child -> parent) */
static inline void KG_FN(x_force_T)(const KG_SCALAR *E, const KG_SCALAR *r, const KG_SCALAR *in,
                                    KG_SCALAR *out)
{
    KG_SCALAR f0 = E[0] * in[3] + E[3] * in[4] + E[6] * in[5];
    KG_SCALAR f1 = E[1] * in[3] + E[4] * in[4] + E[7] * in[5];
    KG_SCALAR f2 = E[2] * in[3] + E[5] * in[4] + E[8] * in[5];
    out[0] = E[0] * in[0] + E[3] * in[1] + E[6] * in[2] + (r[1] * f2 - r[2] * f1);
    out[1] = E[1] * in[0] + E[4] * in[1] + E[7] * in[2] + (r[2] * f0 - r[0] * f2);
    out[2] = E[2] * in[0] + E[5] * in[1] + E[8] * in[2] + (r[0] * f1 - r[1] * f0);
    out[3] = f0;
    out[4] = f1;
    out[5] = f2;
}

/* out = v x m (motion cross product) */
static inline void KG_FN(cross_motion)(const KG_SCALAR *v, const KG_SCALAR *m, KG_SCALAR *out)
{
    out[0] = v[1] * m[2] - v[2] * m[1];
    out[1] = v[2] * m[0] - v[0] * m[2];
    out[2] = v[0] * m[1] - v[1] * m[0];
    out[3] = v[1] * m[5] - v[2] * m[4] + v[4] * m[2] - v[5] * m[1];
    out[4] = v[2] * m[3] - v[0] * m[5] + v[5] * m[0] - v[3] * m[2];
    out[5] = v[0] * m[4] - v[1] * m[3] + v[3] * m[1] - v[4] * m[0];
}

/* out = v x* f (force cross product) */
static inline void KG_FN(cross_force)(const KG_SCALAR *v, const KG_SCALAR *f, KG_SCALAR *out)
{
    out[0] = v[1] * f[2] - v[2] * f[1] + v[4] * f[5] - v[5] * f[4];
    out[1] = v[2] * f[0] - v[0] * f[2] + v[5] * f[3] - v[3] * f[5];
    out[2] = v[0] * f[1] - v[1] * f[0] + v[3] * f[4] - v[4] * f[3];
    out[3] = v[1] * f[5] - v[2] * f[4];
    out[4] = v[2] * f[3] - v[0] * f[5];
    out[5] = v[0] * f[4] - v[1] * f[3];
}

/* out = I m for a rigid-body inertia (mass kg, h = mass * mass centre, Io about origin) */
static inline void KG_FN(inertia_motion)(KG_SCALAR mass, const KG_SCALAR *h, const KG_SCALAR *Io,
                                         const KG_SCALAR *m, KG_SCALAR *out)
{
    out[0] = Io[0] * m[0] + Io[1] * m[1] + Io[2] * m[2] + (h[1] * m[5] - h[2] * m[4]);
    out[1] = Io[3] * m[0] + Io[4] * m[1] + Io[5] * m[2] + (h[2] * m[3] - h[0] * m[5]);
    out[2] = Io[6] * m[0] + Io[7] * m[1] + Io[8] * m[2] + (h[0] * m[4] - h[1] * m[3]);
    out[3] = mass * m[3] - (h[1] * m[2] - h[2] * m[1]);
    out[4] = mass * m[4] - (h[2] * m[0] - h[0] * m[2]);
    out[5] = mass * m[5] - (h[0] * m[1] - h[1] * m[0]);
}

/*
 * Recursive Newton-Euler pass: tau = generalized inertia and gyroscopic forces minus applied
 * body wrenches, i.e. the negative of Kane's F_r* + F_r for the given speeds and accelerations.
 *   u      free speeds (NULL: zero)
 *   qdd    free accelerations (NULL: zero)
 *   a0     linear acceleration of the base frame minus gravity, base axes (m/s^2)
 *   f_ext  applied wrench on each body, body axes at the body origin (NULL: none)
 * The joint terms J->vp and J->c carry whichever speeds joint_kinematics was evaluated with
 * (its mask), which is how the velocity-product terms are split into their kinds.
 * Optionally returns each body's spatial velocity and acceleration (v_out, a_out, may be NULL).
 */
static void KG_FN(rnea)(const KG_FN(joints_t) *J, const KG_SCALAR *mass, const KG_SCALAR (*h)[3],
                        const KG_SCALAR (*Io)[9], const KG_SCALAR *u, const KG_SCALAR *qdd,
                        const KG_SCALAR *a0, const KG_SCALAR (*f_ext)[6],
                        KG_SCALAR *tau, KG_SCALAR (*v_out)[6], KG_SCALAR (*a_out)[6])
{
    KG_SCALAR v[KG_NB][6], a[KG_NB][6], f[KG_NB][6];
    KG_SCALAR base_a[6] = {0, 0, 0, a0[0], a0[1], a0[2]};
    KG_SCALAR zero[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 0; i < KG_NB; ++i) {
        const int p = KG_PARENT[i];
        const KG_SCALAR *S = J->S[i];
        KG_SCALAR vj[6], tmp[6], Iv[6];
        for (int k = 0; k < 6; ++k)
            vj[k] = J->vp[i][k];
        for (int c = 0; c < KG_DOF_COUNT[i]; ++c) {
            const int d = KG_DOF_START[i] + c;
            for (int k = 0; k < 6; ++k) {
                if (u) vj[k] += S[6 * c + k] * u[d];
            }
        }
        KG_FN(x_motion)(J->E[i], J->r[i], p < 0 ? zero : v[p], v[i]);
        KG_FN(x_motion)(J->E[i], J->r[i], p < 0 ? base_a : a[p], a[i]);
        for (int k = 0; k < 6; ++k) {
            v[i][k] += vj[k];
            a[i][k] += J->c[i][k];
        }
        for (int c = 0; c < KG_DOF_COUNT[i]; ++c) {
            const int d = KG_DOF_START[i] + c;
            if (qdd)
                for (int k = 0; k < 6; ++k) a[i][k] += S[6 * c + k] * qdd[d];
        }
        KG_FN(cross_motion)(v[i], vj, tmp);
        for (int k = 0; k < 6; ++k) a[i][k] += tmp[k];
        /* f = I a + v x* I v - f_ext */
        KG_FN(inertia_motion)(mass[i], h[i], Io[i], a[i], f[i]);
        KG_FN(inertia_motion)(mass[i], h[i], Io[i], v[i], Iv);
        KG_FN(cross_force)(v[i], Iv, tmp);
        for (int k = 0; k < 6; ++k) {
            f[i][k] += tmp[k];
            if (f_ext) f[i][k] -= f_ext[i][k];
        }
    }
    for (int i = KG_NB - 1; i >= 0; --i) {
        const int p = KG_PARENT[i];
        for (int c = 0; c < KG_DOF_COUNT[i]; ++c) {
            KG_SCALAR s = 0;
            for (int k = 0; k < 6; ++k) s += J->S[i][6 * c + k] * f[i][k];
            tau[KG_DOF_START[i] + c] = s;
        }
        if (p >= 0) {
            KG_SCALAR fp[6];
            KG_FN(x_force_T)(J->E[i], J->r[i], f[i], fp);
            for (int k = 0; k < 6; ++k) f[p][k] += fp[k];
        }
    }
    if (v_out)
        for (int i = 0; i < KG_NB; ++i)
            for (int k = 0; k < 6; ++k) v_out[i][k] = v[i][k];
    if (a_out)
        for (int i = 0; i < KG_NB; ++i)
            for (int k = 0; k < 6; ++k) a_out[i][k] = a[i][k];
}

/* skew-symmetric product helper: out = a x b */
static inline void KG_FN(cross3)(const KG_SCALAR *a, const KG_SCALAR *b, KG_SCALAR *out)
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/*
 * Generalized mass matrix (Kane's generalized inertia coefficients), row-major NQ x NQ, by
 * composite inertias: m_rs = S_r^T I^c S_s, I^c the inertia of every body the DOF carries.
 * Entries between DOFs on different branches are structurally zero and are set to 0.
 */
static void KG_FN(crba)(const KG_FN(joints_t) *J, const KG_SCALAR *mass, const KG_SCALAR (*h)[3],
                        const KG_SCALAR (*Io)[9], KG_SCALAR *M)
{
    KG_SCALAR cm[KG_NB], ch[KG_NB][3], cI[KG_NB][9];
    for (int i = 0; i < KG_NQ * KG_NQ; ++i) M[i] = 0;
    for (int i = 0; i < KG_NB; ++i) {
        cm[i] = mass[i];
        for (int k = 0; k < 3; ++k) ch[i][k] = h[i][k];
        for (int k = 0; k < 9; ++k) cI[i][k] = Io[i][k];
    }
    /* composite inertias, leaves to root: I_p += X^T I_i X */
    for (int i = KG_NB - 1; i >= 0; --i) {
        const int p = KG_PARENT[i];
        if (p < 0) continue;
        const KG_SCALAR *E = J->E[i], *r = J->r[i];
        KG_SCALAR Eh[3], hp[3], EI[9], Ip[9];
        for (int a = 0; a < 3; ++a)
            Eh[a] = E[a] * ch[i][0] + E[3 + a] * ch[i][1] + E[6 + a] * ch[i][2];
        for (int a = 0; a < 3; ++a) hp[a] = Eh[a] + cm[i] * r[a];
        /* E^T I E */
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                EI[3 * a + b] = E[a] * cI[i][b] + E[3 + a] * cI[i][3 + b] + E[6 + a] * cI[i][6 + b];
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                Ip[3 * a + b] = EI[3 * a] * E[b] + EI[3 * a + 1] * E[3 + b] + EI[3 * a + 2] * E[6 + b];
        /* - r x (E^T h) x - (E^T h + m r) x r x ; (a x)(b x) = b a^T - (a.b) 1 */
        {
            KG_SCALAR rEh = r[0] * Eh[0] + r[1] * Eh[1] + r[2] * Eh[2];
            KG_SCALAR hpr = hp[0] * r[0] + hp[1] * r[1] + hp[2] * r[2];
            for (int a = 0; a < 3; ++a)
                for (int b = 0; b < 3; ++b) {
                    KG_SCALAR t1 = Eh[a] * r[b] - (a == b ? rEh : 0);
                    KG_SCALAR t2 = r[a] * hp[b] - (a == b ? hpr : 0);
                    Ip[3 * a + b] -= t1 + t2;
                }
        }
        cm[p] += cm[i];
        for (int k = 0; k < 3; ++k) ch[p][k] += hp[k];
        for (int k = 0; k < 9; ++k) cI[p][k] += Ip[k];
    }
    for (int i = 0; i < KG_NB; ++i) {
        for (int c = 0; c < KG_DOF_COUNT[i]; ++c) {
            const int col = KG_DOF_START[i] + c;
            KG_SCALAR F[6], Fp[6];
            KG_FN(inertia_motion)(cm[i], ch[i], cI[i], &J->S[i][6 * c], F);
            int j = i;
            for (;;) {
                for (int cc = 0; cc < KG_DOF_COUNT[j]; ++cc) {
                    const int row = KG_DOF_START[j] + cc;
                    if (j == i && row > col) continue;
                    KG_SCALAR s = 0;
                    for (int k = 0; k < 6; ++k) s += J->S[j][6 * cc + k] * F[k];
                    M[row * KG_NQ + col] = s;
                    M[col * KG_NQ + row] = s;
                }
                const int p = KG_PARENT[j];
                if (p < 0) break;
                KG_FN(x_force_T)(J->E[j], J->r[j], F, Fp);
                for (int k = 0; k < 6; ++k) F[k] = Fp[k];
                j = p;
            }
        }
    }
}

/*
 * In-place L^T D L factorisation of the mass matrix along the DOF tree (Featherstone's LTDL):
 * fill-in stays inside the tree's sparsity pattern, so the cost is O(n d^2), d the tree depth.
 * Only arithmetic, no square roots or pivoting: valid for complex-step arguments.
 *
 * The ancestors of a coordinate are walked in runs of consecutive coordinates (KG_DOF_RUN[i]:
 * the first of the run that ends at i; a body's own coordinates and a chain of one-DOF joints
 * are one run), so the inner loops are contiguous row segments the compiler vectorises,
 * instead of one parent link at a time. Entries off the tree pattern are never read.
 */
static void KG_FN(ltdl)(KG_SCALAR *H)
{
    for (int k = KG_NQ - 1; k >= 0; --k) {
        KG_SCALAR *Hk = H + k * KG_NQ;
        const KG_SCALAR dk = Hk[k];
        for (int top = KG_DOF_PARENT[k]; top >= 0; top = KG_DOF_PARENT[KG_DOF_RUN[top]]) {
            for (int i = top; i >= KG_DOF_RUN[top]; --i) {
                const KG_SCALAR a = Hk[i] / dk;
                KG_SCALAR *Hi = H + i * KG_NQ;
                /* row i over the ancestors of i and i itself; Hk[j], j <= i, not yet scaled */
                for (int jt = i; jt >= 0; jt = KG_DOF_PARENT[KG_DOF_RUN[jt]])
                    for (int j = KG_DOF_RUN[jt]; j <= jt; ++j) Hi[j] -= a * Hk[j];
                Hk[i] = a;
            }
        }
    }
}

/* Solve (L^T D L) x = b in place on b, with H from ltdl(). */
static void KG_FN(ltdl_solve)(const KG_SCALAR *H, KG_SCALAR *b)
{
    for (int i = KG_NQ - 1; i >= 0; --i) {
        const KG_SCALAR *Hi = H + i * KG_NQ;
        const KG_SCALAR bi = b[i];
        for (int jt = KG_DOF_PARENT[i]; jt >= 0; jt = KG_DOF_PARENT[KG_DOF_RUN[jt]])
            for (int j = KG_DOF_RUN[jt]; j <= jt; ++j) b[j] -= Hi[j] * bi;
    }
    for (int i = 0; i < KG_NQ; ++i) b[i] /= H[i * KG_NQ + i];
    for (int i = 0; i < KG_NQ; ++i) {
        const KG_SCALAR *Hi = H + i * KG_NQ;
        KG_SCALAR s = b[i];
        for (int jt = KG_DOF_PARENT[i]; jt >= 0; jt = KG_DOF_PARENT[KG_DOF_RUN[jt]])
            for (int j = KG_DOF_RUN[jt]; j <= jt; ++j) s -= Hi[j] * b[j];
        b[i] = s;
    }
}

/* global rotation (body -> ground axes, row-major) and origin position (m) of every body */
static void KG_FN(global_frames)(const KG_FN(joints_t) *J, KG_SCALAR (*R)[9], KG_SCALAR (*pos)[3])
{
    for (int i = 0; i < KG_NB; ++i) {
        const int p = KG_PARENT[i];
        const KG_SCALAR *E = J->E[i];
        if (p < 0) {
            for (int a = 0; a < 3; ++a)
                for (int b = 0; b < 3; ++b) R[i][3 * a + b] = E[3 * b + a];
            for (int a = 0; a < 3; ++a) pos[i][a] = J->r[i][a];
        } else {
            for (int a = 0; a < 3; ++a) {
                for (int b = 0; b < 3; ++b)
                    R[i][3 * a + b] = R[p][3 * a] * E[3 * b] + R[p][3 * a + 1] * E[3 * b + 1]
                                      + R[p][3 * a + 2] * E[3 * b + 2];
                pos[i][a] = pos[p][a] + R[p][3 * a] * J->r[i][0] + R[p][3 * a + 1] * J->r[i][1]
                            + R[p][3 * a + 2] * J->r[i][2];
            }
        }
    }
}

/* add a force (or torque) of magnitude `mag` along `dir` at `point` (body axes) to wrench f */
static void KG_FN(add_load)(KG_SCALAR *f, const KG_SCALAR *R, const double *dir, const KG_SCALAR *point,
                            int is_torque, KG_SCALAR mag)
{
    KG_SCALAR F[3];
    for (int a = 0; a < 3; ++a)  /* R == NULL: direction fixed in body axes */
        F[a] = R ? mag * (R[a] * dir[0] + R[3 + a] * dir[1] + R[6 + a] * dir[2]) : mag * dir[a];
    if (is_torque) {
        for (int a = 0; a < 3; ++a) f[a] += F[a];
    } else {
        KG_SCALAR m[3];
        KG_FN(cross3)(point, F, m);
        for (int a = 0; a < 3; ++a) {
            f[a] += m[a];
            f[3 + a] += F[a];
        }
    }
}
