/*
 * kanegen: the complex-step part of a model, included from templates/ at the end of
 * <model>_cs.c after the kernels' double complex instantiation (KG_FN = kg_cs_). Its entry
 * points on interleaved (re, im) doubles, the exact Jacobian of the rhs, the linear matrices
 * and the joint laws' slopes by the complex step, their table (kg_table.h) and the extension module
 * `_kernels_cs` (kg_module.h). The same for every model: not copied into generated code.
 */

/* complex entry points on interleaved (re, im) doubles, for the wrapper */
static void kg_cs_forcing_d(const double *q, const double *u, double t, const double *p,
                            const double *inputs, double *F)
{
    kg_cs_forcing((const double complex *)q, (const double complex *)u, t, p,
                  (const double complex *)inputs, (double complex *)F);
}

static void kg_cs_rhs_d(double t, const double *x, const double *p, const double *inputs, double *dx)
{
    kg_cs_rhs(t, (const double complex *)x, p, (const double complex *)inputs, (double complex *)dx);
}

static void kg_cs_mass_matrix_d(const double *q, const double *p, double t, double *M)
{
    kg_cs_mass_matrix((const double complex *)q, p, t, (double complex *)M);
}

/* d(rhs)/dx, row-major (2 KG_NQ) x (2 KG_NQ), exact by complex step through the complex kernels;
   the q-rows are known (dq/dt = u) and not recomputed */
static void kg_rhs_jacobian(double t, const double *x, const double *p, const double *inputs,
                            double *jac)
{
    const double h = 1e-30;
    const int n2 = 2 * KG_NQ;
    double complex xc[2 * KG_NQ], in_c[KG_NIN], out[2 * KG_NQ];
    for (int i = 0; i < n2; ++i) xc[i] = x[i];
    for (int i = 0; i < KG_NIN; ++i) in_c[i] = inputs[i];
    for (int j = 0; j < n2; ++j) {
        xc[j] = x[j] + h * _Complex_I;
        kg_cs_rhs(t, xc, p, in_c, out);
        xc[j] = x[j];
        for (int i = 0; i < KG_NQ; ++i) jac[i * n2 + j] = (j == KG_NQ + i) ? 1.0 : 0.0;
        for (int i = KG_NQ; i < n2; ++i) jac[i * n2 + j] = cimag(out[i]) / h;
    }
}

/* small-oscillation matrices about (q0, u = 0) at time t: K = -dF/dq, C = -dF/du (row-major
   n x n) and B = dF/dw (row-major n x KG_NIN), exact by complex step */
static void kg_linear_matrices(const double *q0, double t, const double *p, double *K, double *C,
                               double *B)
{
    const double h = 1e-30;
    double complex qc[KG_NQ], uc[KG_NQ], in_c[KG_NIN], out[KG_NQ];
    for (int i = 0; i < KG_NQ; ++i) { qc[i] = q0[i]; uc[i] = 0; }
    for (int i = 0; i < KG_NIN; ++i) in_c[i] = 0;
    for (int j = 0; j < KG_NQ; ++j) {
        qc[j] = q0[j] + h * _Complex_I;
        kg_cs_forcing(qc, uc, t, p, in_c, out);
        qc[j] = q0[j];
        for (int i = 0; i < KG_NQ; ++i) K[i * KG_NQ + j] = -cimag(out[i]) / h;
        uc[j] = h * _Complex_I;
        kg_cs_forcing(qc, uc, t, p, in_c, out);
        uc[j] = 0;
        for (int i = 0; i < KG_NQ; ++i) C[i * KG_NQ + j] = -cimag(out[i]) / h;
    }
    for (int j = 0; j < KG_NIN; ++j) {
        in_c[j] = h * _Complex_I;
        kg_cs_forcing(qc, uc, t, p, in_c, out);
        in_c[j] = 0;
        for (int i = 0; i < KG_NQ; ++i) B[i * KG_NIN + j] = cimag(out[i]) / h;
    }
}

/* first-order terms of the joint laws a small-motion model keeps nonlinear (kg_joint_laws.h)
   about (q0, u = 0): kd = dF_laws/dq (N/m or N m/rad) and cd = dF_laws/du (N s/m or N m s/rad)
   per coordinate, exact by complex step -- every coordinate at once, as each law acts on its
   own q_r, u_r only. At a kink (a gap's edge, a bilinear spring's rest) the slope on the side
   of increasing q or u (kg_kinks.h), the one kg_linear_matrices takes: the remainder
   F_laws - F0 - kd (q - q0) - cd u is exactly what the linear part leaves out */
static void kg_joint_law_slopes(const double *q0, const double *p, double *kd, double *cd)
{
    const double h = 1e-30;
    double complex qc[KG_NQ], uc[KG_NQ], out[KG_NQ];
    for (int i = 0; i < KG_NQ; ++i) { qc[i] = q0[i] + h * _Complex_I; uc[i] = 0; }
    kg_cs_joint_laws(qc, uc, p, out);
    for (int i = 0; i < KG_NQ; ++i) {
        kd[i] = cimag(out[i]) / h;
        qc[i] = q0[i];
        uc[i] = h * _Complex_I;
    }
    kg_cs_joint_laws(qc, uc, p, out);
    for (int i = 0; i < KG_NQ; ++i) cd[i] = cimag(out[i]) / h;
}

static const kg_complex_table KG_TABLE = {
    KG_ABI, KG_NQ, KG_NIN, KG_SOURCES_SHA256,
    kg_cs_forcing_d, kg_cs_rhs_d, kg_cs_mass_matrix_d, kg_rhs_jacobian, kg_linear_matrices,
    kg_joint_law_slopes,
};
#define KG_MODULE _kernels_cs
#define KG_CAPSULE "kanegen.kg_complex_table"
#include "kg_module.h"
