/*
 * ToraPlantNative: the exact TORA variant of eq. (4) as a native FMI 2.0
 * co-simulation slave (no Python inside), over the shared FMI layer in
 * fmus/native/fmi2_common.c.
 *
 * A port of fmus/ToraPlant/toraplant_physics.py (ToraDynamics.accelerations and
 * .stage_accelerations, DormandPrince45.advance_by and ._trial) and of the behaviour
 * of fmus/ToraPlant/toraplant_slave.py, operation for operation, so that both plants
 * agree to the last bit on the same libm.  fmus/native_build.py generates the
 * modelDescription.xml from the Python definitions, checks the variable table below
 * against them and compiles this file with the shared layer:
 *
 *     cc -std=c99 -shared -fPIC -O2 -ffp-contract=off -I<fmpy>/c-code -Ifmus/native \
 *        -DMODEL_GUID='"..."' toraplant_native.c fmus/native/fmi2_common.c -o ToraPlantNative.so -lm
 *
 * Floating point: no FMA contraction and no reassociation (plain -O2, no
 * -ffast-math), so every expression is evaluated exactly as Python evaluates it.
 */

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_common.h"

/* ---------------------------------------------------------------------------------
 * The variables, in value-reference order, with their start values and kind.
 * native_build.py checks this table against toraplant_physics (PlantParameters,
 * INPUT_SIGNALS, OUTPUT_SIGNALS): names, order, start values, kinds.
 * ------------------------------------------------------------------------------ */
#define MODEL_VARIABLES(X)    \
    X(M, 5.0, FIXED)          \
    X(L, 1.0, FIXED)          \
    X(m, 2.0, FIXED)          \
    X(Theta, 6.0, FIXED)      \
    X(g, 9.81, FIXED)         \
    X(q1_0, 0.0, FIXED)       \
    X(q2_0, 0.0, FIXED)       \
    X(q3_0, 0.0, FIXED)       \
    X(dq1_0, 0.0, FIXED)      \
    X(dq2_0, 0.0, FIXED)      \
    X(dq3_0, 0.0, FIXED)      \
    X(rtol, 1e-10, TUNABLE)   \
    X(atol, 1e-12, TUNABLE)   \
    X(Q1, 0.0, INPUT)         \
    X(Q2, 0.0, INPUT)         \
    X(Q3, 0.0, INPUT)         \
    X(q1, 0.0, OUTPUT)        \
    X(q2, 0.0, OUTPUT)        \
    X(q3, 0.0, OUTPUT)        \
    X(dq1, 0.0, OUTPUT)       \
    X(dq2, 0.0, OUTPUT)       \
    X(dq3, 0.0, OUTPUT)       \
    X(ddq1, 0.0, OUTPUT)      \
    X(ddq2, 0.0, OUTPUT)      \
    X(ddq3, 0.0, OUTPUT)

MODEL_TABLES;

#define N_PARAMETERS VR_Q1 /* parameters come first, then the inputs, then the outputs */
#define N_STATES 6

/* ---------------------------------------------------------------------------------
 * The plant: ToraDynamics of toraplant_physics.py.
 * ------------------------------------------------------------------------------ */
typedef struct {
    double M, L, m, Theta, g;
    double mL, mtot, mLL, mLg;
} Dynamics;

static void dynamics_init(Dynamics *d, const double *values) {
    d->M = values[VR_M];
    d->L = values[VR_L];
    d->m = values[VR_m];
    d->Theta = values[VR_Theta];
    d->g = values[VR_g];
    d->mL = d->m * d->L;
    d->mtot = d->m + d->M;
    d->mLL = d->mL * d->L;
    d->mLg = d->mL * d->g;
}

/* ToraDynamics.accelerations: eq. (4) solved in closed form.  NULL, or the text of
 * the exception Python raises (math.sin(inf), a division by zero). */
static const char *accelerations(const Dynamics *d, double q1, double dq1, double Q1, double Q2, double Q3,
                                 double a[3]) {
    double s, c, mL, mtot, cart, numerator, denominator, a1;
    if (isinf(q1)) return DOMAIN_ERROR;
    s = sin(q1);
    c = cos(q1);
    mL = d->mL;
    mtot = d->mtot;
    cart = Q3 + mL * s * dq1 * dq1; /* (m+M) q3'' + mL cos q1 q1'' = cart */
    if (mtot == 0.0) return DIVISION_BY_ZERO;
    numerator = Q1 - Q2 + d->mLg * s - mL * c * cart / mtot;
    denominator = d->mLL - mL * mL * c * c / mtot;
    if (denominator == 0.0) return DIVISION_BY_ZERO;
    a1 = numerator / denominator;
    if (d->Theta == 0.0) return DIVISION_BY_ZERO;
    a[0] = a1;
    a[1] = Q2 / d->Theta - a1;
    a[2] = (cart - mL * c * a1) / mtot;
    return NULL;
}

/* ToraDynamics.stage_accelerations: the same accelerations with the constants and
 * the held inputs folded in beforehand (the integrator's stages use this form; it
 * rounds differently from accelerations(), as in Python). */
typedef struct {
    double Q3, mL, mLg, mLL, inv_mtot, mLmt, dial, drive;
} StageAccelerations;

static const char *stage_init(StageAccelerations *sa, const Dynamics *d, const double inputs[3]) {
    sa->Q3 = inputs[2];
    sa->mL = d->mL;
    sa->mLg = d->mLg;
    sa->mLL = d->mLL;
    if (d->mtot == 0.0 || d->Theta == 0.0) return DIVISION_BY_ZERO;
    sa->inv_mtot = 1.0 / d->mtot;
    sa->mLmt = d->mL * sa->inv_mtot;
    sa->dial = inputs[1] / d->Theta;
    sa->drive = inputs[0] - inputs[1];
    return NULL;
}

static const char *stage_accelerations(const StageAccelerations *sa, double q1, double dq1, double a[3]) {
    double s, c, cart, mLc, denominator, a1;
    if (isinf(q1)) return DOMAIN_ERROR;
    s = sin(q1);
    c = cos(q1);
    cart = sa->Q3 + sa->mL * s * dq1 * dq1;
    mLc = sa->mL * c;
    denominator = sa->mLL - mLc * sa->mLmt * c;
    if (denominator == 0.0) return DIVISION_BY_ZERO;
    a1 = (sa->drive + sa->mLg * s - mLc * cart * sa->inv_mtot) / denominator;
    a[0] = a1;
    a[1] = sa->dial - a1;
    a[2] = (cart - mLc * a1) * sa->inv_mtot;
    return NULL;
}

/* DormandPrince45.derivative */
static const char *derivative(const Dynamics *d, const double y[N_STATES], const double inputs[3],
                              double dy[N_STATES]) {
    double a[3];
    const char *why = accelerations(d, y[0], y[3], inputs[0], inputs[1], inputs[2], a);
    if (why) return why;
    dy[0] = y[3];
    dy[1] = y[4];
    dy[2] = y[5];
    dy[3] = a[0];
    dy[4] = a[1];
    dy[5] = a[2];
    return NULL;
}

/* ---------------------------------------------------------------------------------
 * The integrator: DormandPrince45 of toraplant_physics.py.
 * ------------------------------------------------------------------------------ */
#define SAFETY 0.9
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0
#define MAX_SUBSTEPS 100000

typedef struct {
    double rtol, atol;
    double step_size;      /* the proposal carried to the next call, if has_step_size */
    int32_t has_step_size; /* Python's step_size is not None */
    int32_t reserved;
    int64_t substeps, rejected;
} Integrator;

/* DormandPrince45._trial: one Dormand-Prince 5(4) trial step of size h from (y, k1),
 * written out for the six states exactly as in Python (positions integrate the stage
 * velocities, velocities the stage accelerations).  Gives y_new, k7 and returns the
 * RMS error norm, or infinity where Python catches an exception (the state left the
 * domain of the model). */
static double trial_step(const Integrator *it, const StageAccelerations *acc, double h, const double y[N_STATES],
                         const double k1[N_STATES], double y_new[N_STATES], double k7[N_STATES]) {
    const double q1 = y[0], q2 = y[1], q3 = y[2], v1 = y[3], v2 = y[4], v3 = y[5];
    const double a11 = k1[3], a21 = k1[4], a31 = k1[5];
    double a[3], b1, b2, b3, b4, b5, b6, c, w1, w2, w3;
    double a12, a22, a32, v12, a13, a23, a33, v13, v23, v33, a14, a24, a34, v14, v24, v34;
    double a15, a25, a35, v15, v25, v35, a16, a26, a36, v16, v26, v36, a17, a27, a37;
    double n1, n2, n3, m1, m2, m3, e1, e3, e4, e5, e6, e7, errors[N_STATES], total;
    const double rtol = it->rtol, atol = it->atol;
    int i;
    /* stage 2 */
    c = h * 0.2;
    w1 = v1 + c * a11, w2 = v2 + c * a21, w3 = v3 + c * a31;
    if (stage_accelerations(acc, q1 + c * v1, w1, a)) return INFINITY;
    a12 = a[0], a22 = a[1], a32 = a[2];
    v12 = w1; /* (the dial's and the cart's stage-2 velocities have weight 0 later on) */
    /* stage 3 */
    b1 = h * (3.0 / 40.0), b2 = h * (9.0 / 40.0);
    w1 = v1 + b1 * a11 + b2 * a12, w2 = v2 + b1 * a21 + b2 * a22, w3 = v3 + b1 * a31 + b2 * a32;
    if (stage_accelerations(acc, q1 + b1 * v1 + b2 * v12, w1, a)) return INFINITY;
    a13 = a[0], a23 = a[1], a33 = a[2];
    v13 = w1, v23 = w2, v33 = w3;
    /* stage 4 */
    b1 = h * (44.0 / 45.0), b2 = h * (-56.0 / 15.0), b3 = h * (32.0 / 9.0);
    w1 = v1 + b1 * a11 + b2 * a12 + b3 * a13;
    w2 = v2 + b1 * a21 + b2 * a22 + b3 * a23;
    w3 = v3 + b1 * a31 + b2 * a32 + b3 * a33;
    if (stage_accelerations(acc, q1 + b1 * v1 + b2 * v12 + b3 * v13, w1, a)) return INFINITY;
    a14 = a[0], a24 = a[1], a34 = a[2];
    v14 = w1, v24 = w2, v34 = w3;
    /* stage 5 */
    b1 = h * (19372.0 / 6561.0), b2 = h * (-25360.0 / 2187.0), b3 = h * (64448.0 / 6561.0),
    b4 = h * (-212.0 / 729.0);
    w1 = v1 + b1 * a11 + b2 * a12 + b3 * a13 + b4 * a14;
    w2 = v2 + b1 * a21 + b2 * a22 + b3 * a23 + b4 * a24;
    w3 = v3 + b1 * a31 + b2 * a32 + b3 * a33 + b4 * a34;
    if (stage_accelerations(acc, q1 + b1 * v1 + b2 * v12 + b3 * v13 + b4 * v14, w1, a)) return INFINITY;
    a15 = a[0], a25 = a[1], a35 = a[2];
    v15 = w1, v25 = w2, v35 = w3;
    /* stage 6 */
    b1 = h * (9017.0 / 3168.0), b2 = h * (-355.0 / 33.0), b3 = h * (46732.0 / 5247.0), b4 = h * (49.0 / 176.0),
    b5 = h * (-5103.0 / 18656.0);
    w1 = v1 + b1 * a11 + b2 * a12 + b3 * a13 + b4 * a14 + b5 * a15;
    w2 = v2 + b1 * a21 + b2 * a22 + b3 * a23 + b4 * a24 + b5 * a25;
    w3 = v3 + b1 * a31 + b2 * a32 + b3 * a33 + b4 * a34 + b5 * a35;
    if (stage_accelerations(acc, q1 + b1 * v1 + b2 * v12 + b3 * v13 + b4 * v14 + b5 * v15, w1, a)) return INFINITY;
    a16 = a[0], a26 = a[1], a36 = a[2];
    v16 = w1, v26 = w2, v36 = w3;
    /* 5th-order solution (stage 7 is its derivative: FSAL) */
    b1 = h * (35.0 / 384.0), b3 = h * (500.0 / 1113.0), b4 = h * (125.0 / 192.0), b5 = h * (-2187.0 / 6784.0),
    b6 = h * (11.0 / 84.0);
    n1 = q1 + b1 * v1 + b3 * v13 + b4 * v14 + b5 * v15 + b6 * v16;
    n2 = q2 + b1 * v2 + b3 * v23 + b4 * v24 + b5 * v25 + b6 * v26;
    n3 = q3 + b1 * v3 + b3 * v33 + b4 * v34 + b5 * v35 + b6 * v36;
    m1 = v1 + b1 * a11 + b3 * a13 + b4 * a14 + b5 * a15 + b6 * a16;
    m2 = v2 + b1 * a21 + b3 * a23 + b4 * a24 + b5 * a25 + b6 * a26;
    m3 = v3 + b1 * a31 + b3 * a33 + b4 * a34 + b5 * a35 + b6 * a36;
    if (stage_accelerations(acc, n1, m1, a)) return INFINITY;
    a17 = a[0], a27 = a[1], a37 = a[2];
    /* error estimate: h * sum(E_j k_j) per component, scaled by atol + rtol max(|y|, |y_new|) */
    e1 = h * (71.0 / 57600.0), e3 = h * (-71.0 / 16695.0), e4 = h * (71.0 / 1920.0),
    e5 = h * (-17253.0 / 339200.0), e6 = h * (22.0 / 525.0), e7 = h * (-1.0 / 40.0);
    errors[0] = (e1 * v1 + e3 * v13 + e4 * v14 + e5 * v15 + e6 * v16 + e7 * m1) / (atol + rtol * py_max(fabs(q1), fabs(n1)));
    errors[1] = (e1 * v2 + e3 * v23 + e4 * v24 + e5 * v25 + e6 * v26 + e7 * m2) / (atol + rtol * py_max(fabs(q2), fabs(n2)));
    errors[2] = (e1 * v3 + e3 * v33 + e4 * v34 + e5 * v35 + e6 * v36 + e7 * m3) / (atol + rtol * py_max(fabs(q3), fabs(n3)));
    errors[3] = (e1 * a11 + e3 * a13 + e4 * a14 + e5 * a15 + e6 * a16 + e7 * a17) / (atol + rtol * py_max(fabs(v1), fabs(m1)));
    errors[4] = (e1 * a21 + e3 * a23 + e4 * a24 + e5 * a25 + e6 * a26 + e7 * a27) / (atol + rtol * py_max(fabs(v2), fabs(m2)));
    errors[5] = (e1 * a31 + e3 * a33 + e4 * a34 + e5 * a35 + e6 * a36 + e7 * a37) / (atol + rtol * py_max(fabs(v3), fabs(m3)));
    total = 0.0;
    for (i = 0; i < N_STATES; i++) total += errors[i] * errors[i];
    y_new[0] = n1, y_new[1] = n2, y_new[2] = n3, y_new[3] = m1, y_new[4] = m2, y_new[5] = m3;
    k7[0] = m1, k7[1] = m2, k7[2] = m3, k7[3] = a17, k7[4] = a27, k7[5] = a37;
    return sqrt(total / 6.0);
}

/* DormandPrince45.advance_by: the state after `duration` from y0 with constant
 * generalized forces, on the step's own clock from 0 (`start` only labels messages).
 * Returns 0, or 1 with the IntegrationError's message in message[]. */
static int advance_by(Integrator *it, const Dynamics *d, const double y0[N_STATES], double duration,
                      const double inputs[3], double start, double y_out[N_STATES], char *message,
                      size_t capacity) {
    double y[N_STATES], k1[N_STATES], y_new[N_STATES], k7[N_STATES];
    double rtol = it->rtol, atol = it->atol, t, t1, h, remaining, error_norm, factor;
    int landing, rejected_before = 0, substep, stages_defined;
    const char *why;
    StageAccelerations acc;
    if (!(duration > 0.0)) {
        if (duration == 0.0) {
            memcpy(y_out, y0, sizeof y);
            return 0;
        }
        snprintf(message, capacity, "cannot integrate a step of %s s at t = %s", py_repr(duration).text,
                 py_repr(start).text);
        return 1;
    }
    t1 = duration;
    t = 0.0;
    h = it->has_step_size ? it->step_size : duration;
    memcpy(y, y0, sizeof y);
    why = derivative(d, y, inputs, k1);
    if (why) {
        snprintf(message, capacity, "derivative undefined at t = %s (%s)", py_repr(start).text, why);
        return 1;
    }
    stages_defined = stage_init(&acc, d, inputs) == NULL;
    for (substep = 0; substep < MAX_SUBSTEPS; substep++) {
        remaining = t1 - t;
        landing = h >= remaining;
        if (landing) h = remaining;
        if (h <= 1e-14 * py_max(1.0, fabs(start + t))) {
            snprintf(message, capacity, "step size %s too small to meet rtol = %s, atol = %s at t = %s",
                     py_repr(h).text, py_repr(rtol).text, py_repr(atol).text, py_repr(start + t).text);
            return 1;
        }
        error_norm = stages_defined ? trial_step(it, &acc, h, y, k1, y_new, k7) : INFINITY;
        it->substeps += 1;
        if (error_norm <= 1.0) {
            if (error_norm == 0.0)
                factor = MAX_FACTOR;
            else
                factor = py_min(MAX_FACTOR, SAFETY * pow(error_norm, -0.2));
            if (rejected_before) factor = py_min(1.0, factor);
            if (!landing) {
                it->step_size = h * factor;
                it->has_step_size = 1;
            } else if (!it->has_step_size || h * factor > it->step_size) {
                /* A shortened landing step says little about the step the dynamics
                 * allow; keep the larger of the two proposals. */
                it->step_size = h * factor;
                it->has_step_size = 1;
            }
            if (landing) {
                memcpy(y_out, y_new, sizeof y);
                return 0;
            }
            t += h;
            h = it->step_size;
            memcpy(y, y_new, sizeof y);
            memcpy(k1, k7, sizeof k1);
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


/* ---------------------------------------------------------------------------------
 * Parameter validation: PlantParameters.problems() of toraplant_physics.py.
 * Writes every out-of-range value, each as 'name = value: allowed range', joined by
 * "; " (as the Python slave joins them); returns how many there are.
 * ------------------------------------------------------------------------------ */
static void append(char *buffer, size_t capacity, int *count, const char *name, double value, const char *rule) {
    size_t used = strlen(buffer);
    if (used < capacity)
        snprintf(buffer + used, capacity - used, "%s%s = %s: %s", *count ? "; " : "", name, py_repr(value).text,
                 rule);
    *count += 1;
}

static int parameter_problems(const double *values, char *buffer, size_t capacity) {
    static const int positive[] = {VR_M, VR_L, VR_m, VR_Theta};
    int count = 0, i;
    double rtol = values[VR_rtol], atol = values[VR_atol];
    buffer[0] = '\0';
    for (i = 0; i < N_PARAMETERS; i++)
        if (!isfinite(values[i])) append(buffer, capacity, &count, VARIABLE_NAMES[i], values[i], "must be finite");
    if (count) return count;
    for (i = 0; i < (int)(sizeof positive / sizeof positive[0]); i++)
        if (!(values[positive[i]] > 0.0))
            append(buffer, capacity, &count, VARIABLE_NAMES[positive[i]], values[positive[i]], "must be > 0");
    if (!(1e-14 <= rtol && rtol <= 0.1)) append(buffer, capacity, &count, "rtol", rtol, "must be in [1e-14, 0.1]");
    if (!(0.0 < atol && atol <= 0.1)) append(buffer, capacity, &count, "atol", atol, "must be in (0, 0.1]");
    return count;
}


/* ---------------------------------------------------------------------------------
 * The model's part of the FMU state, and the hooks of the shared FMI layer.
 * ------------------------------------------------------------------------------ */
typedef struct {
    double y[N_STATES];         /* q1 q2 q3 dq1 dq2 dq3 at the state's time */
    Dynamics dynamics;          /* from the parameters, at fmi2ExitInitializationMode */
    Integrator integrator;
} PlantData;

/* Outputs from the state y, with the accelerations for the current inputs
 * (the Python slave's _publish).  NULL, or the text of Python's exception. */
static const char *publish(double *values, const Dynamics *d, const double y[N_STATES]) {
    double a[3];
    const char *why;
    int i;
    for (i = 0; i < N_STATES; i++) values[VR_q1 + i] = y[i];
    why = accelerations(d, y[0], y[3], values[VR_Q1], values[VR_Q2], values[VR_Q3], a);
    if (why) return why;
    values[VR_ddq1] = a[0];
    values[VR_ddq2] = a[1];
    values[VR_ddq3] = a[2];
    return NULL;
}

static void initial_state(const double *values, double y[N_STATES]) {
    int i;
    for (i = 0; i < N_STATES; i++) y[i] = values[VR_q1_0 + i];
}

static fmi2Status undefined_at_start(Instance *inst, const char *why) {
    char text[MESSAGE_CAPACITY + 64];
    snprintf(text, sizeof text, "accelerations undefined at the initial state (%s)", why);
    return fmu_fail(inst, text);
}

/* Before initialization ends, outputs follow the parameters and inputs (the Python
 * slave's _preview): nothing changes while a parameter is out of range. */
static fmi2Status plant_preview(Instance *inst) {
    char problems[MESSAGE_CAPACITY];
    double *values = fmu_values(inst);
    PlantData *data = (PlantData *)fmu_data(inst);
    Dynamics d;
    const char *why;
    if (parameter_problems(values, problems, sizeof problems)) return fmi2OK;
    dynamics_init(&d, values);
    initial_state(values, data->y);
    why = publish(values, &d, data->y);
    return why ? undefined_at_start(inst, why) : fmi2OK;
}

static fmi2Status plant_exit_initialization(Instance *inst) {
    char problems[MESSAGE_CAPACITY];
    double *values = fmu_values(inst);
    PlantData *data = (PlantData *)fmu_data(inst);
    const char *why;
    if (parameter_problems(values, problems, sizeof problems)) return fmu_fail(inst, problems);
    dynamics_init(&data->dynamics, values);
    memset(&data->integrator, 0, sizeof data->integrator);
    data->integrator.rtol = values[VR_rtol];
    data->integrator.atol = values[VR_atol];
    initial_state(values, data->y);
    why = publish(values, &data->dynamics, data->y);
    return why ? undefined_at_start(inst, why) : fmi2OK;
}

/* rtol or atol set after initialization: validate, then hand it to the integrator
 * (the Python slave's _retune); a refused value is taken back. */
static fmi2Status plant_retune(Instance *inst, fmi2ValueReference vr, double old_value) {
    char problems[MESSAGE_CAPACITY];
    double *values = fmu_values(inst);
    PlantData *data = (PlantData *)fmu_data(inst);
    if (parameter_problems(values, problems, sizeof problems)) {
        values[vr] = old_value;
        return fmu_fail(inst, problems);
    }
    if (vr == VR_rtol)
        data->integrator.rtol = values[vr];
    else
        data->integrator.atol = values[vr];
    return fmi2OK;
}

static fmi2Status plant_do_step(Instance *inst, double raw_time, double time, double step) {
    char message[MESSAGE_CAPACITY], text[MESSAGE_CAPACITY + 64];
    double inputs[3], y_new[N_STATES];
    double *values = fmu_values(inst);
    PlantData *data = (PlantData *)fmu_data(inst);
    const char *why;
    inputs[0] = values[VR_Q1];
    inputs[1] = values[VR_Q2];
    inputs[2] = values[VR_Q3];
    if (!isfinite(inputs[0]) || !isfinite(inputs[1]) || !isfinite(inputs[2])) {
        snprintf(message, sizeof message, "non-finite input Q = (%s, %s, %s) at t = %s", py_repr(inputs[0]).text,
                 py_repr(inputs[1]).text, py_repr(inputs[2]).text, py_repr(raw_time).text);
        return fmu_fail(inst, message);
    }
    if (advance_by(&data->integrator, &data->dynamics, data->y, step, inputs, time, y_new, message, sizeof message))
        return fmu_fail(inst, message);
    memcpy(data->y, y_new, sizeof data->y);
    why = publish(values, &data->dynamics, data->y);
    if (why) {
        snprintf(text, sizeof text, "accelerations undefined at t = %s (%s)", py_repr(time + step).text, why);
        return fmu_fail(inst, text);
    }
    return fmi2OK;
}

static int plant_valid_data(const void *data) {
    const PlantData *p = (const PlantData *)data;
    return p->integrator.has_step_size == 0 || p->integrator.has_step_size == 1;
}

const Model MODEL = {
    "ToraPlantNative",
    MODEL_GUID,
    N_VARIABLES,
    VARIABLE_NAMES,
    START_VALUES,
    KINDS,
    TYPES,
    sizeof(PlantData),
    0x544f5241u, /* "TORA" */
    2u,          /* layout of the state block */
    {'T', 'O', 'R', 'A', 'N', 'A', 'T', '\0'},
    plant_preview,
    plant_exit_initialization,
    plant_retune,
    plant_do_step,
    plant_valid_data,
};
