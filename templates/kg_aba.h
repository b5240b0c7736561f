/*
 * kanegen articulated-body algorithm, included from templates/ by kg_rhs.h for rigid-tree
 * models (after kg_tree.h, the model header and kg_equations.h). KG_SCALAR / KG_FN as in
 * kg_tree.h; no include guard on purpose (once per scalar type).
 *
 * Featherstone, Rigid Body Dynamics Algorithms (Springer 2008), ch. 7, with every joint's
 * free coordinates as one block (up to 6 columns of S): the accelerations qdd = M^-1 F in
 * O(N) work over the N bodies, without forming or factorising M. The same conventions and
 * inputs as kg_tree.h's rnea, whose equations it solves: the joint terms J carry every speed
 * (KG_SPEEDS_ALL), a0 is the base frame's linear acceleration minus gravity (base axes,
 * m/s^2), f_ext the applied wrenches (body axes, at the origin), tau the joint forces (springs,
 * dampers, friction, cubic springs, quadratic dampers, backlash, bilinear springs; N or N m per
 * coordinate). The joint-space blocks D = S^T I^A S are symmetric positive definite and are
 * inverted without pivoting: only arithmetic, so the complex-step copy differentiates through
 * it exactly.
 */

/* A = spatial inertia of a rigid body as a 6 x 6 row-major matrix (the map inertia_motion
   applies): [[Io, h x], [-(h x), mass 1]] */
static void KG_FN(inertia_matrix)(KG_SCALAR mass, const KG_SCALAR *h, const KG_SCALAR *Io,
                                  KG_SCALAR *A)
{
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
            A[6 * a + b] = Io[3 * a + b];
            A[6 * (3 + a) + 3 + b] = (a == b) ? mass : 0;
        }
    /* h x = [[0, -h2, h1], [h2, 0, -h0], [-h1, h0, 0]] */
    const KG_SCALAR hx[9] = {0, -h[2], h[1], h[2], 0, -h[0], -h[1], h[0], 0};
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
            A[6 * a + 3 + b] = hx[3 * a + b];
            A[6 * (3 + a) + b] = -hx[3 * a + b];
        }
}

/* y = A x, A 6 x 6 row-major */
static inline void KG_FN(mat6_vec)(const KG_SCALAR *A, const KG_SCALAR *x, KG_SCALAR *y)
{
    for (int a = 0; a < 6; ++a) {
        KG_SCALAR s = 0;
        for (int b = 0; b < 6; ++b) s += A[6 * a + b] * x[b];
        y[a] = s;
    }
}

/* out += X^T Ia X: a child's articulated-body inertia Ia (6 x 6 row-major, child axes) in its
   parent's axes, X = (E, r) the parent -> child motion transform of x_motion. With
   Ia = [[A, B], [B^T, C]], P' = E^T P E for each block and (r x) the cross-product matrix:
   X^T Ia X = [[A' - B'(r x) - (B'(r x))^T - (r x) C'(r x), B' + (r x) C'], [sym., C']]
   (the rigid-body case is crba's composite-inertia shift) */
static void KG_FN(add_transformed_inertia)(const KG_SCALAR *E, const KG_SCALAR *r,
                                           const KG_SCALAR *Ia, KG_SCALAR *out)
{
    KG_SCALAR R[3][9];    /* A', B', C' */
    for (int blk = 0; blk < 3; ++blk) {
        const int r0 = (blk == 2) ? 3 : 0, c0 = (blk == 0) ? 0 : 3;
        KG_SCALAR T[9];
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                T[3 * a + b] = Ia[6 * (r0 + a) + c0] * E[b] + Ia[6 * (r0 + a) + c0 + 1] * E[3 + b]
                               + Ia[6 * (r0 + a) + c0 + 2] * E[6 + b];
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                R[blk][3 * a + b] = E[a] * T[b] + E[3 + a] * T[3 + b] + E[6 + a] * T[6 + b];
    }
    const KG_SCALAR *A = R[0], *B = R[1], *C = R[2];
    KG_SCALAR rC[9], Br[9], rCr[9];
    for (int b = 0; b < 3; ++b) {           /* (r x) C', column by column */
        rC[b] = r[1] * C[6 + b] - r[2] * C[3 + b];
        rC[3 + b] = r[2] * C[b] - r[0] * C[6 + b];
        rC[6 + b] = r[0] * C[3 + b] - r[1] * C[b];
    }
    for (int a = 0; a < 3; ++a) {           /* M (r x), row by row: row a = M[a,:] x r */
        Br[3 * a] = B[3 * a + 1] * r[2] - B[3 * a + 2] * r[1];
        Br[3 * a + 1] = B[3 * a + 2] * r[0] - B[3 * a] * r[2];
        Br[3 * a + 2] = B[3 * a] * r[1] - B[3 * a + 1] * r[0];
        rCr[3 * a] = rC[3 * a + 1] * r[2] - rC[3 * a + 2] * r[1];
        rCr[3 * a + 1] = rC[3 * a + 2] * r[0] - rC[3 * a] * r[2];
        rCr[3 * a + 2] = rC[3 * a] * r[1] - rC[3 * a + 1] * r[0];
    }
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
            const KG_SCALAR Bb = B[3 * a + b] + rC[3 * a + b];
            out[6 * a + b] += A[3 * a + b] - Br[3 * a + b] - Br[3 * b + a] - rCr[3 * a + b];
            out[6 * a + 3 + b] += Bb;
            out[6 * (3 + b) + a] += Bb;
            out[6 * (3 + a) + 3 + b] += C[3 * a + b];
        }
}

/* Ainv = A^-1 for a symmetric positive definite n x n block (n <= 6, row stride 6), by
   Gauss-Jordan elimination without pivoting (a positive definite matrix needs none) */
static void KG_FN(spd_inverse)(int n, const KG_SCALAR *A, KG_SCALAR *Ainv)
{
    KG_SCALAR W[36];
    for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) {
            W[6 * a + b] = A[6 * a + b];
            Ainv[6 * a + b] = (a == b) ? 1 : 0;
        }
    for (int k = 0; k < n; ++k) {
        const KG_SCALAR inv = 1 / W[6 * k + k];
        for (int b = 0; b < n; ++b) {
            W[6 * k + b] *= inv;
            Ainv[6 * k + b] *= inv;
        }
        for (int a = 0; a < n; ++a) {
            if (a == k) continue;
            const KG_SCALAR f = W[6 * a + k];
            for (int b = 0; b < n; ++b) {
                W[6 * a + b] -= f * W[6 * k + b];
                Ainv[6 * a + b] -= f * Ainv[6 * k + b];
            }
        }
    }
}

static void KG_FN(aba)(const KG_FN(joints_t) *J, const KG_SCALAR *mass, const KG_SCALAR (*h)[3],
                       const KG_SCALAR (*Io)[9], const KG_SCALAR *u, const KG_SCALAR *a0,
                       const KG_SCALAR (*f_ext)[6], const KG_SCALAR *tau, KG_SCALAR *qdd)
{
    KG_SCALAR v[KG_NB][6], cb[KG_NB][6], IA[KG_NB][36], pA[KG_NB][6];
    KG_SCALAR U[KG_NB][36];      /* I^A S, column c at U[6c .. 6c+5] */
    KG_SCALAR Dinv[KG_NB][36];   /* (S^T I^A S)^-1, row stride 6 */
    KG_SCALAR uu[KG_NB][6];      /* tau - S^T p^A */
    const KG_SCALAR zero[6] = {0, 0, 0, 0, 0, 0};
    const KG_SCALAR base_a[6] = {0, 0, 0, a0[0], a0[1], a0[2]};

    /* outward: velocities, bias accelerations, rigid-body inertias and bias forces */
    for (int i = 0; i < KG_NB; ++i) {
        const int p = KG_PARENT[i];
        const KG_SCALAR *S = J->S[i];
        KG_SCALAR vj[6], tmp[6], Iv[6];
        for (int k = 0; k < 6; ++k) vj[k] = J->vp[i][k];
        for (int c = 0; c < KG_DOF_COUNT[i]; ++c) {
            const KG_SCALAR ud = u[KG_DOF_START[i] + c];
            for (int k = 0; k < 6; ++k) vj[k] += S[6 * c + k] * ud;
        }
        KG_FN(x_motion)(J->E[i], J->r[i], p < 0 ? zero : v[p], v[i]);
        for (int k = 0; k < 6; ++k) v[i][k] += vj[k];
        KG_FN(cross_motion)(v[i], vj, tmp);
        for (int k = 0; k < 6; ++k) cb[i][k] = J->c[i][k] + tmp[k];
        KG_FN(inertia_matrix)(mass[i], h[i], Io[i], IA[i]);
        KG_FN(inertia_motion)(mass[i], h[i], Io[i], v[i], Iv);
        KG_FN(cross_force)(v[i], Iv, pA[i]);
        if (f_ext)
            for (int k = 0; k < 6; ++k) pA[i][k] -= f_ext[i][k];
    }
    /* inward: articulated-body inertias and bias forces, leaves to root */
    for (int i = KG_NB - 1; i >= 0; --i) {
        const int p = KG_PARENT[i], n = KG_DOF_COUNT[i], s0 = KG_DOF_START[i];
        const KG_SCALAR *S = J->S[i];
        KG_SCALAR D[36];
        for (int c = 0; c < n; ++c) {
            KG_FN(mat6_vec)(IA[i], &S[6 * c], &U[i][6 * c]);
            KG_SCALAR sp = 0;
            for (int k = 0; k < 6; ++k) sp += S[6 * c + k] * pA[i][k];
            uu[i][c] = tau[s0 + c] - sp;
        }
        for (int a = 0; a < n; ++a)
            for (int b = a; b < n; ++b) {
                KG_SCALAR d = 0;
                for (int k = 0; k < 6; ++k) d += S[6 * a + k] * U[i][6 * b + k];
                D[6 * a + b] = d;
                D[6 * b + a] = d;
            }
        KG_FN(spd_inverse)(n, D, Dinv[i]);
        if (p < 0) continue;
        /* pa = pA + Ia cb + U Dinv uu, Ia = IA - U Dinv U^T; a joint with 6 free coordinates
           transmits no inertia to its parent (Ia = 0 exactly), and then pa = pA + U Dinv uu */
        KG_SCALAR UD[36], Ia[36], pa[6], w[6];
        for (int c = 0; c < n; ++c)          /* UD column c = sum_b U_b Dinv[b][c] */
            for (int k = 0; k < 6; ++k) {
                KG_SCALAR s = 0;
                for (int b = 0; b < n; ++b) s += U[i][6 * b + k] * Dinv[i][6 * b + c];
                UD[6 * c + k] = s;
            }
        for (int k = 0; k < 6; ++k) {
            KG_SCALAR s = pA[i][k];
            for (int c = 0; c < n; ++c) s += UD[6 * c + k] * uu[i][c];
            pa[k] = s;
        }
        if (n < 6) {
            for (int a = 0; a < 6; ++a)
                for (int b = a; b < 6; ++b) {
                    KG_SCALAR s = IA[i][6 * a + b];
                    for (int c = 0; c < n; ++c) s -= UD[6 * c + a] * U[i][6 * c + b];
                    Ia[6 * a + b] = s;
                    Ia[6 * b + a] = s;
                }
            KG_FN(mat6_vec)(Ia, cb[i], w);
            for (int k = 0; k < 6; ++k) pa[k] += w[k];
            KG_FN(add_transformed_inertia)(J->E[i], J->r[i], Ia, IA[p]);
        }
        KG_FN(x_force_T)(J->E[i], J->r[i], pa, w);
        for (int k = 0; k < 6; ++k) pA[p][k] += w[k];
    }
    /* outward: accelerations */
    KG_SCALAR acc[KG_NB][6];
    for (int i = 0; i < KG_NB; ++i) {
        const int p = KG_PARENT[i], n = KG_DOF_COUNT[i], s0 = KG_DOF_START[i];
        const KG_SCALAR *S = J->S[i];
        KG_SCALAR r[6];
        KG_FN(x_motion)(J->E[i], J->r[i], p < 0 ? base_a : acc[p], acc[i]);
        for (int k = 0; k < 6; ++k) acc[i][k] += cb[i][k];
        for (int c = 0; c < n; ++c) {
            KG_SCALAR s = uu[i][c];
            for (int k = 0; k < 6; ++k) s -= U[i][6 * c + k] * acc[i][k];
            r[c] = s;
        }
        for (int c = 0; c < n; ++c) {
            KG_SCALAR s = 0;
            for (int b = 0; b < n; ++b) s += Dinv[i][6 * c + b] * r[b];
            qdd[s0 + c] = s;
            for (int k = 0; k < 6; ++k) acc[i][k] += S[6 * c + k] * s;
        }
    }
}
