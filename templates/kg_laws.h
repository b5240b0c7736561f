/*
 * kanegen time laws (included from templates/ when a model is compiled). Real-valued in t (s).
 * Each returns the value and writes its first and second time derivatives to d1, d2
 * (needed when a law prescribes a coordinate).
 */
#ifndef KG_LAWS_H
#define KG_LAWS_H
#include <math.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* value; amplitude, frequency f (Hz), phase (rad), offset */
static double kg_law_harmonic(double t, double A, double f, double phase, double offset,
                              double *d1, double *d2)
{
    const double w = 2.0 * M_PI * f, s = sin(w * t + phase), c = cos(w * t + phase);
    *d1 = A * w * c;
    *d2 = -A * w * w * s;
    return A * s + offset;
}

/* square pulse of height A from start for duration (s) */
static double kg_law_pulse(double t, double A, double start, double duration, double *d1, double *d2)
{
    *d1 = 0.0;
    *d2 = 0.0;
    return (t >= start && t < start + duration) ? A : 0.0;
}

/* linear sine sweep f_start -> f_end (Hz) over duration (s), from start; zero outside */
static double kg_law_sweep(double t, double A, double f0, double f1, double duration, double start,
                           double *d1, double *d2)
{
    const double tau = t - start;
    *d1 = 0.0;
    *d2 = 0.0;
    if (tau < 0.0 || tau > duration) return 0.0;
    const double k = (f1 - f0) / duration;
    const double phase = 2.0 * M_PI * (f0 * tau + 0.5 * k * tau * tau);
    const double w = 2.0 * M_PI * (f0 + k * tau);
    *d1 = A * w * cos(phase);
    *d2 = A * (2.0 * M_PI * k * cos(phase) - w * w * sin(phase));
    return A * sin(phase);
}

/* linear interpolation in a table (t strictly increasing), held constant outside */
static double kg_law_table(double t, const double *tt, const double *vv, int n, double *d1, double *d2)
{
    *d2 = 0.0;
    if (t <= tt[0]) { *d1 = 0.0; return vv[0]; }
    if (t >= tt[n - 1]) { *d1 = 0.0; return vv[n - 1]; }
    int lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        const int mid = (lo + hi) / 2;
        if (tt[mid] <= t) lo = mid; else hi = mid;
    }
    const double slope = (vv[hi] - vv[lo]) / (tt[hi] - tt[lo]);
    *d1 = slope;
    return vv[lo] + slope * (t - tt[lo]);
}

/* prescribed coordinate turning at a constant rate (rad/s or m/s) */
static double kg_law_constant_rate(double t, double rate, double initial, double *d1, double *d2)
{
    *d1 = rate;
    *d2 = 0.0;
    return initial + rate * t;
}

/* smooth spin-up from rest to `rate` over `duration` (zero jerk at both ends), then constant */
static double kg_law_spin_up(double t, double rate, double duration, double initial,
                             double *d1, double *d2)
{
    if (t <= 0.0) { *d1 = 0.0; *d2 = 0.0; return initial; }
    if (t >= duration) {
        *d1 = rate;
        *d2 = 0.0;
        return initial + rate * (0.5 * duration + (t - duration));
    }
    const double w = 2.0 * M_PI / duration;
    *d1 = rate * (t / duration - sin(w * t) / (2.0 * M_PI));
    *d2 = rate / duration * (1.0 - cos(w * t));
    return initial + rate * (t * t / (2.0 * duration) + (cos(w * t) - 1.0) / (w * w * duration));
}

static double kg_law_constant(double t, double value, double *d1, double *d2)
{
    (void)t;
    *d1 = 0.0;
    *d2 = 0.0;
    return value;
}
#endif
