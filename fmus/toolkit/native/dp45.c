/*
 * Dormand-Prince 5(4) with step control (see dp45.h): a port of DormandPrince45 of
 * fmus/ToraPlant/toraplant_physics.py.  Each stage sums h a_ij k_j from j = 1 on,
 * skipping the tableau's zeros, as Python does; the error norm is the RMS of
 * h sum(e_j k_j) / (atol + rtol max(|y|, |y_new|)).
 */

#include "dp45.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "python_parity.h"

#define SAFETY 0.9
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0
#define MAX_SUBSTEPS 100000

/* The Butcher tableau: rows 2..6 of a, the 5th-order weights b (row 7), and the
 * error weights e = b - b* (FSAL: stage 7 is the derivative at the solution). */
static const double A[6][6] = {
    {0.0},
    {1.0 / 5.0},
    {3.0 / 40.0, 9.0 / 40.0},
    {44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0},
    {19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0},
    {9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0},
};
static const double B[6] = {35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0};
static const double E[7] = {71.0 / 57600.0,      0.0,          -71.0 / 16695.0, 71.0 / 1920.0,
                            -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0};

/* y + sum_j (h w_j) k_j over the non-zero weights, left to right. */
static void combine(size_t n, const double *y, double h, const double *weights, size_t count,
                    double k[][DP45_MAX_STATES], double *out) {
    double scaled[7];
    size_t i, j;
    for (j = 0; j < count; j++) scaled[j] = h * weights[j];
    for (i = 0; i < n; i++) {
        double sum = y[i];
        for (j = 0; j < count; j++)
            if (weights[j] != 0.0) sum = sum + scaled[j] * k[j][i];
        out[i] = sum;
    }
}

/* One trial step of size h from (y, k[0]): y_new, k[6] (its derivative) and the
 * error norm, or infinity where Python catches an exception. */
static double trial_step(const Dp45 *it, const Dp45System *s, double h, const double *y,
                         double k[7][DP45_MAX_STATES], double *y_new) {
    double stage_y[DP45_MAX_STATES], scaled[7], total = 0.0;
    size_t i, j, n = s->n;
    int row;
    if (s->stage == NULL) return INFINITY;
    for (row = 1; row < 6; row++) {
        combine(n, y, h, A[row], (size_t)row, k, stage_y);
        if (s->stage(s->stage_context, stage_y, k[row])) return INFINITY;
    }
    combine(n, y, h, B, 6, k, y_new);
    if (s->stage(s->stage_context, y_new, k[6])) return INFINITY;
    for (j = 0; j < 7; j++) scaled[j] = h * E[j];
    for (i = 0; i < n; i++) {
        double sum = 0.0, error;
        int first = 1;
        for (j = 0; j < 7; j++) {
            if (E[j] == 0.0) continue;
            sum = first ? scaled[j] * k[j][i] : sum + scaled[j] * k[j][i];
            first = 0;
        }
        error = sum / (it->atol + it->rtol * py_max(fabs(y[i]), fabs(y_new[i])));
        total += error * error;
    }
    return sqrt(total / (double)n);
}

int dp45_advance(Dp45 *it, const Dp45System *s, const double *y0, double duration, double start, double *y_out,
                 char *message, size_t capacity) {
    double y[DP45_MAX_STATES], y_new[DP45_MAX_STATES], k[7][DP45_MAX_STATES];
    double t = 0.0, t1, h, remaining, error_norm, factor;
    size_t n = s->n, bytes = s->n * sizeof(double);
    int landing, rejected_before = 0, substep;
    const char *why;
    if (n == 0 || n > DP45_MAX_STATES) {
        snprintf(message, capacity, "the integrator takes 1 to %d states, not %u", DP45_MAX_STATES, (unsigned)n);
        return 1;
    }
    if (!(duration > 0.0)) {
        if (duration == 0.0) {
            memcpy(y_out, y0, bytes);
            return 0;
        }
        snprintf(message, capacity, "cannot integrate a step of %s s at t = %s", py_repr(duration).text,
                 py_repr(start).text);
        return 1;
    }
    t1 = duration;
    h = it->has_step_size ? it->step_size : duration;
    memcpy(y, y0, bytes);
    why = s->first(s->first_context, y, k[0]);
    if (why) {
        snprintf(message, capacity, "derivative undefined at t = %s (%s)", py_repr(start).text, why);
        return 1;
    }
    for (substep = 0; substep < MAX_SUBSTEPS; substep++) {
        remaining = t1 - t;
        landing = h >= remaining;
        if (landing) h = remaining;
        if (h <= 1e-14 * py_max(1.0, fabs(start + t))) {
            snprintf(message, capacity, "step size %s too small to meet rtol = %s, atol = %s at t = %s",
                     py_repr(h).text, py_repr(it->rtol).text, py_repr(it->atol).text, py_repr(start + t).text);
            return 1;
        }
        error_norm = trial_step(it, s, h, y, k, y_new);
        it->substeps += 1;
        if (error_norm <= 1.0) {
            if (error_norm == 0.0)
                factor = MAX_FACTOR;
            else
                factor = py_min(MAX_FACTOR, SAFETY * pow(error_norm, -0.2));
            if (rejected_before) factor = py_min(1.0, factor);
            if (!landing || !it->has_step_size || h * factor > it->step_size) {
                /* A shortened landing step says little about the step the dynamics
                 * allow; keep the larger of the two proposals. */
                it->step_size = h * factor;
                it->has_step_size = 1;
            }
            if (landing) {
                memcpy(y_out, y_new, bytes);
                return 0;
            }
            t += h;
            h = it->step_size;
            memcpy(y, y_new, bytes);
            memcpy(k[0], k[6], bytes);
            rejected_before = 0;
        } else {
            if (!isfinite(error_norm))
                factor = MIN_FACTOR;
            else
                factor = py_max(MIN_FACTOR, SAFETY * pow(error_norm, -0.2));
            h *= factor;
            it->rejected += 1;
            rejected_before = 1;
        }
    }
    snprintf(message, capacity, "more than %d substeps in one step at t = %s", MAX_SUBSTEPS,
             py_repr(start + t).text);
    return 1;
}
