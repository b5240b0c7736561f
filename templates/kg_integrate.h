/*
 * kanegen time integrator, included from templates/ after the
 * real first-order form kg_rhs. Dormand-Prince 5(4) with error control (Hairer, Norsett and
 * Wanner, Solving ODEs I, II.5), run in C so that a fit's thousands of simulations do not pay
 * a Python call per right-hand side.
 *
 * The output grid is also the integrator's set of stopping points: every step ends on or before
 * the next grid time. That is what makes sampled inputs cheap and exact to their hold: a
 * measured input is known at the samples and interpolated linearly between them, so it has a
 * kink at every sample; a step that straddled a kink would lose its order and be rejected.
 * With w == NULL the inputs come from the model's own time laws (kg_inputs); the caller
 * restarts at their breakpoints.
 */

#define KG_N2 (2 * KG_NQ)

/* inputs at time s in [t0, t1]: the model's laws, with the sampled channels (sampled[i] != 0,
   or all when sampled == NULL) linear between the samples w0 and w1 */
static void kg_inputs_at(double s, double t0, double t1, const double *w0, const double *w1,
                         const int *sampled, const double *p, double *out)
{
    if (!w0 || sampled) kg_inputs(s, p, out);
    if (!w0) return;
    const double a = (t1 > t0) ? (s - t0) / (t1 - t0) : 0.0;
    for (int i = 0; i < KG_NIN; ++i)
        if (!sampled || sampled[i]) out[i] = w0[i] + a * (w1[i] - w0[i]);
}

static double kg_err_norm(const double *err, const double *y0, const double *y1, double rtol,
                          double atol)
{
    double s = 0.0;
    for (int i = 0; i < KG_N2; ++i) {
        const double m = fabs(y0[i]) > fabs(y1[i]) ? fabs(y0[i]) : fabs(y1[i]);
        const double e = err[i] / (atol + rtol * m);
        s += e * e;
    }
    return sqrt(s / KG_N2);
}

/* Dormand-Prince 5(4) (Hairer, Norsett & Wanner, "Solving ODEs I", II.5): nodes, stage
   weights, the fifth- minus fourth-order weights (the local error estimate) and the fourth-
   order continuous extension's weights (II.6) */
static const double kg_c2 = 1.0 / 5, kg_c3 = 3.0 / 10, kg_c4 = 4.0 / 5, kg_c5 = 8.0 / 9;
static const double kg_a21 = 1.0 / 5;
static const double kg_a31 = 3.0 / 40, kg_a32 = 9.0 / 40;
static const double kg_a41 = 44.0 / 45, kg_a42 = -56.0 / 15, kg_a43 = 32.0 / 9;
static const double kg_a51 = 19372.0 / 6561, kg_a52 = -25360.0 / 2187,
                    kg_a53 = 64448.0 / 6561, kg_a54 = -212.0 / 729;
static const double kg_a61 = 9017.0 / 3168, kg_a62 = -355.0 / 33, kg_a63 = 46732.0 / 5247,
                    kg_a64 = 49.0 / 176, kg_a65 = -5103.0 / 18656;
static const double kg_a71 = 35.0 / 384, kg_a73 = 500.0 / 1113, kg_a74 = 125.0 / 192,
                    kg_a75 = -2187.0 / 6784, kg_a76 = 11.0 / 84;
static const double kg_e1 = 71.0 / 57600, kg_e3 = -71.0 / 16695, kg_e4 = 71.0 / 1920,
                    kg_e5 = -17253.0 / 339200, kg_e6 = 22.0 / 525, kg_e7 = -1.0 / 40;
static const double kg_d1 = -12715105075.0 / 11282082432.0,
                    kg_d3 = 87487479700.0 / 32700410799.0,
                    kg_d4 = -10690763975.0 / 1880347072.0,
                    kg_d5 = 701980252875.0 / 199316789632.0,
                    kg_d6 = -1453857185.0 / 822651844.0, kg_d7 = 69997945.0 / 29380423.0;

/* the stages of a step of size hs from (t, y), k1 = rate at (t, y): K[0..4] = k2..k6,
   yn the fifth-order state at t_new, K[5] = k7, the rate there (first same as last: the next
   step's k1); inputs as kg_inputs_at over [ta, tb] (w0 NULL: the laws). Returns the local
   error's norm (NaN when the trial ran away). Six right-hand sides. */
static double kg_dopri_trial(double t, double hs, double t_new, const double *y,
                             const double *k1, double (*K)[KG_N2], double *yn, double ta,
                             double tb, const double *w0, const double *w1, const int *sampled,
                             const double *p, double rtol, double atol)
{
    double ys[KG_N2], err[KG_N2], in[KG_NIN];
    double *k2 = K[0], *k3 = K[1], *k4 = K[2], *k5 = K[3], *k6 = K[4], *k7 = K[5];
#define KG_STAGE(kout, c, EXPR)                                                           \
    for (int i = 0; i < KG_N2; ++i) ys[i] = y[i] + hs * (EXPR);                           \
    kg_inputs_at(t + (c) * hs, ta, tb, w0, w1, sampled, p, in);                           \
    kg_rhs(t + (c) * hs, ys, p, in, kout);
    KG_STAGE(k2, kg_c2, kg_a21 * k1[i])
    KG_STAGE(k3, kg_c3, kg_a31 * k1[i] + kg_a32 * k2[i])
    KG_STAGE(k4, kg_c4, kg_a41 * k1[i] + kg_a42 * k2[i] + kg_a43 * k3[i])
    KG_STAGE(k5, kg_c5, kg_a51 * k1[i] + kg_a52 * k2[i] + kg_a53 * k3[i] + kg_a54 * k4[i])
    KG_STAGE(k6, 1.0, kg_a61 * k1[i] + kg_a62 * k2[i] + kg_a63 * k3[i] + kg_a64 * k4[i]
                      + kg_a65 * k5[i])
#undef KG_STAGE
    for (int i = 0; i < KG_N2; ++i)
        yn[i] = y[i] + hs * (kg_a71 * k1[i] + kg_a73 * k3[i] + kg_a74 * k4[i] + kg_a75 * k5[i]
                             + kg_a76 * k6[i]);
    kg_inputs_at(t_new, ta, tb, w0, w1, sampled, p, in);
    kg_rhs(t_new, yn, p, in, k7);
    for (int i = 0; i < KG_N2; ++i)
        err[i] = hs * (kg_e1 * k1[i] + kg_e3 * k3[i] + kg_e4 * k4[i] + kg_e5 * k5[i]
                       + kg_e6 * k6[i] + kg_e7 * k7[i]);
    return kg_err_norm(err, y, yn, rtol, atol);
}

/* the next step size's factor from an error norm: 0.9 en^(-1/5), within [0.2, 10] */
static double kg_step_factor(double en)
{
    const double fac = (en > 0) ? 0.9 * pow(en, -0.2) : 10.0;
    return fac < 0.2 ? 0.2 : (fac > 10.0 ? 10.0 : fac);
}

/*
 * kg_integrate without sampled inputs: the same Dormand-Prince 5(4) steps and step control,
 * but a step is not cut at every grid time -- the states between are the method's continuous
 * extension (Hairer, Norsett & Wanner, "Solving ODEs I", II.6: the fourth-order dense output
 * of DOPRI5), so a record sampled far above its content costs the steps its dynamics need,
 * not one a sample (a free decay at 4 kHz). The last grid time is hit exactly (an input law
 * may jump there: the caller restarts at its breakpoints). y and k1 hold the state and its
 * rate at grid[0]; the other arguments as kg_integrate's, max_steps counting per grid
 * interval on average.
 */
static int kg_integrate_dense(const double *grid, int n_grid, double *y, double *k1,
                              const double *p, double rtol, double atol, double h,
                              int max_steps, double bound2, double *out, double *t_fail,
                              long *n_rhs, long evals)
{
    double yn[KG_N2], K[6][KG_N2];
    double r2[KG_N2], r3[KG_N2], r4[KG_N2], r5[KG_N2];
    const double *k3 = K[1], *k4 = K[2], *k5 = K[3], *k6 = K[4], *k7 = K[5];
    const double t_end = grid[n_grid - 1];
    const long step_limit = (long)max_steps * (long)(n_grid - 1);
    double t = grid[0];
    long steps = 0;
    int g = 1;   /* the next grid time to fill */
    while (g < n_grid) {
        if (++steps > step_limit) { *t_fail = t; *n_rhs = evals; return 1; }
        if (!(h >= 1e-14 * (fabs(t) + 1.0))) { *t_fail = t; *n_rhs = evals; return 2; }
        double hs = h;
        int last = 0;
        if (t + 1.01 * h >= t_end) { hs = t_end - t; last = 1; }
        const double t_new = last ? t_end : t + hs;
        const double en = kg_dopri_trial(t, hs, t_new, y, k1, K, yn, grid[0], t_end, 0, 0, 0,
                                         p, rtol, atol);
        evals += 6;
        if (!(en == en)) { h = 0.1 * hs; continue; }   /* NaN: the trial ran away */
        const double fac = kg_step_factor(en);
        if (!(en <= 1.0)) { h = hs * fac; continue; }
        /* accepted: the grid times in (t, t_new] from the continuous extension */
        for (int i = 0; i < KG_N2; ++i) {
            const double dy = yn[i] - y[i], bspl = hs * k1[i] - dy;
            r2[i] = dy;
            r3[i] = bspl;
            r4[i] = dy - hs * k7[i] - bspl;
            r5[i] = hs * (kg_d1 * k1[i] + kg_d3 * k3[i] + kg_d4 * k4[i] + kg_d5 * k5[i]
                          + kg_d6 * k6[i] + kg_d7 * k7[i]);
        }
        while (g < n_grid && (grid[g] <= t_new || last)) {
            double *row = out + (long)g * KG_N2;
            if (grid[g] >= t_new) {
                for (int i = 0; i < KG_N2; ++i) row[i] = yn[i];
            } else {
                const double th = (grid[g] - t) / hs, th1 = 1.0 - th;
                for (int i = 0; i < KG_N2; ++i)
                    row[i] = y[i] + th * (r2[i] + th1 * (r3[i] + th * (r4[i] + th1 * r5[i])));
            }
            ++g;
        }
        double norm2 = 0;
        for (int i = 0; i < KG_N2; ++i) {
            y[i] = yn[i];
            k1[i] = k7[i];
            norm2 += y[i] * y[i];
        }
        t = t_new;
        if (!(norm2 < bound2)) { *t_fail = t; *n_rhs = evals; return 3; }
        h = (last && fac >= 1.0) ? fmax(h, hs * fac) : hs * fac;
    }
    *t_fail = t;
    *n_rhs = evals;
    return 0;
}

/*
 * Integrate from x0 at grid[0] and store the state at every grid time (out: n_grid rows of
 * 2 KG_NQ, row 0 = x0). w: NULL, or n_grid rows of KG_NIN input samples, of which the
 * channels flagged in ``sampled`` are used (NULL: all; the others from the laws). bound2: squared
 * state norm taken as divergence. Returns 0 on success; 1 when a grid interval needs more
 * than max_steps steps (a stiff or very fast system: the caller falls back to an implicit
 * method), 2 when the step size underflows, 3 when the state diverges or turns NaN. *t_fail
 * is the time reached, *n_rhs counts right-hand-side evaluations.
 */
static int kg_integrate(const double *grid, int n_grid, const double *x0, const double *p,
                        const double *w, const int *sampled, double rtol, double atol, double h0, int max_steps,
                        double bound2, double *out, double *t_fail, long *n_rhs)
{
    double y[KG_N2], yn[KG_N2], k1[KG_N2], K[6][KG_N2];
    double in[KG_NIN];
    const double *w0 = 0, *w1 = 0;
    double t = grid[0], h = h0;
    long evals = 0;

    for (int i = 0; i < KG_N2; ++i) { y[i] = x0[i]; out[i] = y[i]; }
    *t_fail = t;
    if (n_grid < 2) { *n_rhs = 0; return 0; }
    if (w) { w0 = w; w1 = w + KG_NIN; }
    kg_inputs_at(t, grid[0], grid[1], w0, w1, sampled, p, in);
    kg_rhs(t, y, p, in, k1);
    ++evals;
    if (!(h > 0)) {   /* first step from the size of the state and its rate */
        double d0 = 0, d1 = 0;
        for (int i = 0; i < KG_N2; ++i) {
            const double sc = atol + rtol * fabs(y[i]);
            d0 += (y[i] / sc) * (y[i] / sc);
            d1 += (k1[i] / sc) * (k1[i] / sc);
        }
        h = (d0 < 1e-10 || d1 < 1e-10) ? 1e-6 : 0.01 * sqrt(d0 / d1);
    }
    if (!w)   /* no sampled input: the steps need not end on the samples */
        return kg_integrate_dense(grid, n_grid, y, k1, p, rtol, atol, h, max_steps, bound2,
                                  out, t_fail, n_rhs, evals);
    for (int g = 1; g < n_grid; ++g) {
        const double t_end = grid[g];
        if (w) { w0 = w + (g - 1) * KG_NIN; w1 = w + g * KG_NIN; }
        const double ta = grid[g - 1];
        /* k1 carries over the grid time: a sampled input is continuous there (only its slope
           jumps), so the rate is the same on both sides */
        int steps = 0;
        while (t < t_end) {
            if (++steps > max_steps) { *t_fail = t; *n_rhs = evals; return 1; }
            if (!(h >= 1e-14 * (fabs(t) + 1.0))) { *t_fail = t; *n_rhs = evals; return 2; }
            double hs = h;
            int last = 0;
            if (t + 1.01 * h >= t_end) { hs = t_end - t; last = 1; }
            const double t_new = last ? t_end : t + hs;
            const double en = kg_dopri_trial(t, hs, t_new, y, k1, K, yn, ta, t_end, w0, w1,
                                             sampled, p, rtol, atol);
            evals += 6;
            if (!(en == en)) {   /* NaN: the trial ran away; shrink hard */
                h = 0.1 * hs;
                continue;
            }
            const double fac = kg_step_factor(en);
            if (en <= 1.0) {
                double norm2 = 0;
                for (int i = 0; i < KG_N2; ++i) {
                    y[i] = yn[i];
                    k1[i] = K[5][i];
                    norm2 += y[i] * y[i];
                }
                t = t_new;
                if (!(norm2 < bound2)) { *t_fail = t; *n_rhs = evals; return 3; }
                /* a step cut short to land on the grid does not shrink the next one */
                h = (last && fac >= 1.0) ? fmax(h, hs * fac) : hs * fac;
            } else {
                h = hs * fac;
            }
        }
        for (int i = 0; i < KG_N2; ++i) out[g * KG_N2 + i] = y[i];
    }
    *t_fail = t;
    *n_rhs = evals;
    return 0;
}

/*
 * The small-oscillation model with nonlinear joint laws, y = x - (q0, 0):
 *     y' = A y + B w + [0; M0^-1 g(q, u)],   g = F_laws(q, u) - F0 - kd (q - q0) - cd u
 * (F_laws the joint laws of kg_joint_laws.h: friction, cubic springs, quadratic dampers,
 * backlash, bilinear springs; diagonal: kd, cd their first-order terms at the equilibrium, from
 * kg_joint_law_slopes), by an exponential integrator: over each of ``substeps`` steps h per
 * grid interval, w and g are held first-order and the linear part is exact,
 *     y1 = Phi y0 + G0w w0 + G1w (w1 - w0) + (G0g - G1g) g0 + G1g g1,
 * the matrices from one matrix exponential of the augmented system (made by the caller; G1
 * already divided by h), g1 by fixed-point iteration from its extrapolation. Only the
 * ``n_active`` coordinates whose laws are not zero carry g. Row-major matrices: Phi (2n x 2n),
 * G0w, G1w (2n x n_w), G0g, G1g (2n x n_active). w: n_grid rows of KG_NIN samples (the first
 * n_w used), or NULL. Returns 0, 1 when the fixed point does not converge (the caller falls
 * back to an implicit method), 3 when the state diverges.
 */
static int kg_integrate_laws(int n_grid, int substeps, const double *x0, const double *p,
                             const double *w, int n_w, const double *Phi, const double *G0w,
                             const double *G1w, int n_active, const int *active,
                             const double *G0g, const double *G1g, const double *q0,
                             const double *F0, const double *kd, const double *cd, double tol,
                             int max_iter, double bound2, double *out)
{
    double y[KG_N2], base[KG_N2], yb[KG_N2], q[KG_NQ], laws[KG_NQ];
    double ga[KG_NQ], gp[KG_NQ], gb[KG_NQ], gn[KG_NQ], wa[KG_NIN], wb[KG_NIN];
    for (int i = 0; i < KG_N2; ++i) { y[i] = x0[i]; out[i] = x0[i]; }
#define KG_LAWS(Y, G)                                                                     \
    do {                                                                                  \
        for (int r = 0; r < KG_NQ; ++r) q[r] = (Y)[r] + q0[r];                            \
        kg_joint_laws(q, (Y) + KG_NQ, p, laws);                                           \
        for (int a = 0; a < n_active; ++a) {                                              \
            const int r = active[a];                                                      \
            (G)[a] = laws[r] - F0[r] - kd[r] * (Y)[r] - cd[r] * (Y)[KG_NQ + r];           \
        }                                                                                 \
    } while (0)
    KG_LAWS(y, ga);
    for (int a = 0; a < n_active; ++a) gp[a] = ga[a];
    for (int g = 1; g < n_grid; ++g) {
        for (int j = 0; j < substeps; ++j) {
            for (int i = 0; i < n_w; ++i) {
                const double w0 = w[(g - 1) * KG_NIN + i], w1 = w[g * KG_NIN + i];
                wa[i] = w0 + (w1 - w0) * ((double)j / substeps);
                wb[i] = w0 + (w1 - w0) * ((double)(j + 1) / substeps);
            }
            for (int r = 0; r < KG_N2; ++r) {
                double s = 0.0;
                const double *Pr = Phi + r * KG_N2;
                for (int c = 0; c < KG_N2; ++c) s += Pr[c] * y[c];
                for (int i = 0; i < n_w; ++i)
                    s += G0w[r * n_w + i] * wa[i] + G1w[r * n_w + i] * (wb[i] - wa[i]);
                for (int a = 0; a < n_active; ++a)
                    s += (G0g[r * n_active + a] - G1g[r * n_active + a]) * ga[a];
                base[r] = s;
            }
            for (int a = 0; a < n_active; ++a) gb[a] = 2.0 * ga[a] - gp[a];   /* extrapolated */
            int it = 0, done = 0;
            while (!done) {
                if (++it > max_iter) return 1;
                for (int r = 0; r < KG_N2; ++r) {
                    double s = base[r];
                    for (int a = 0; a < n_active; ++a) s += G1g[r * n_active + a] * gb[a];
                    yb[r] = s;
                }
                KG_LAWS(yb, gn);
                double dmax = 0.0, gmax = 0.0;
                for (int a = 0; a < n_active; ++a) {
                    const double d = fabs(gn[a] - gb[a]);
                    if (!(d <= dmax)) dmax = d;   /* NaN propagates */
                    if (fabs(gn[a]) > gmax) gmax = fabs(gn[a]);
                    gb[a] = gn[a];
                }
                if (!(dmax == dmax)) return 3;
                done = dmax <= tol * (1.0 + gmax);
            }
            double norm2 = 0.0;
            for (int r = 0; r < KG_N2; ++r) {
                double s = base[r];
                for (int a = 0; a < n_active; ++a) s += G1g[r * n_active + a] * gb[a];
                y[r] = s;
                norm2 += s * s;
            }
            if (!(norm2 < bound2)) return 3;
            for (int a = 0; a < n_active; ++a) { gp[a] = ga[a]; ga[a] = gb[a]; }
        }
        for (int i = 0; i < KG_N2; ++i) out[g * KG_N2 + i] = y[i];
    }
#undef KG_LAWS
    return 0;
}

#undef KG_N2
