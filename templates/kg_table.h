/*
 * kanegen's binary interface between a compiled model and the one generic wrapper
 * (kanegen/kernel_wrapper.pyx), included from templates/ when a model is compiled. A model's
 * extension `_kernels` exports a kg_real_table, its `_kernels_cs` a kg_complex_table, each in
 * a capsule named after the struct; the wrapper checks KG_ABI and the sizes before any call.
 * Change KG_ABI whenever a field changes.
 *
 * Units: SI. q in m or rad, u = dq/dt, t in s, p the parameter vector (its order is the
 * model's metadata.json "parameters"), inputs the input channels (N, N m, m/s^2).
 * Complex entry points take double complex arrays as interleaved (re, im) doubles.
 */
#ifndef KG_TABLE_H
#define KG_TABLE_H

#define KG_ABI 3

typedef struct {
    int abi, nq, nb, np, nin, nkind, nbreak;
    const char *sources_sha256;
    void (*inputs)(double t, const double *p, double *inputs);
    void (*mass_matrix)(const double *q, const double *p, double t, double *M);
    void (*forcing)(const double *q, const double *u, double t, const double *p,
                    const double *inputs, double *F);
    void (*forcing_terms)(const double *q, const double *u, double t, const double *p,
                          const double *inputs, double *terms);
    void (*rhs)(double t, const double *x, const double *p, const double *inputs, double *dx);
    void (*body_states)(const double *q, const double *u, const double *qdd, double t,
                        const double *p, const double *inputs, double (*pos)[3],
                        double (*R)[9], double (*vel)[6], double (*acc)[6]);
    int (*breakpoints)(const double *p, double *out);
    void (*energy)(const double *q, const double *u, double t, const double *p, double *out);
    void (*rest_position)(const double *p, double *q);
    int (*integrate)(const double *grid, int n_grid, const double *x0, const double *p,
                     const double *w, const int *sampled, double rtol, double atol, double h0,
                     int max_steps, double bound2, double *out, double *t_fail, long *n_rhs);
    int (*integrate_laws)(int n_grid, int substeps, const double *x0, const double *p,
                          const double *w, int n_w, const double *Phi, const double *G0w,
                          const double *G1w, int n_active, const int *active,
                          const double *G0g, const double *G1g, const double *q0,
                          const double *F0, const double *kd, const double *cd, double tol,
                          int max_iter, double bound2, double *out);
    void (*joint_laws)(const double *q, const double *u, const double *p, double *out);
} kg_real_table;

typedef struct {
    int abi, nq, nin;
    const char *sources_sha256;
    void (*forcing)(const double *q, const double *u, double t, const double *p,
                    const double *inputs, double *F);
    void (*rhs)(double t, const double *x, const double *p, const double *inputs, double *dx);
    void (*mass_matrix)(const double *q, const double *p, double t, double *M);
    void (*rhs_jacobian)(double t, const double *x, const double *p, const double *inputs,
                         double *jac);
    void (*linear_matrices)(const double *q0, double t, const double *p, double *K, double *C,
                            double *B);
    void (*joint_law_slopes)(const double *q0, const double *p, double *kd, double *cd);
} kg_complex_table;

#endif
