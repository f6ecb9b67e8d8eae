/*
 * ToraPlantNative: the exact TORA variant of eq. (4), the physics only: its variable
 * table, its equations of motion, the validation of its parameters, and the hooks of
 * the version-neutral model interface (fmus/toolkit/native/model.h).  The FMI glue
 * (fmi2_functions.c, fmi3_functions.c) makes it an FMI 2.0 or 3.0 FMU, for
 * co-simulation (the generic Dormand-Prince integrator of dp45.c steps it) and for
 * Model Exchange (the host's solver integrates the six states q, dq).
 *
 * A port of fmus/ToraPlant/toraplant_physics.py (ToraDynamics.accelerations and
 * .stage_accelerations) and of the behaviour of fmus/ToraPlant/toraplant_slave.py,
 * operation for operation, so that both plants agree to the last bit on the same
 * libm.  fmus/toolkit/native_build.py generates the model descriptions from the Python
 * definitions, checks the variable table below against them and compiles this file
 * with fmus/toolkit/native/ (-O2 -ffp-contract=off, no -ffast-math: every expression is
 * evaluated exactly as Python evaluates it).
 */

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dp45.h"
#include "model.h"

/* ---------------------------------------------------------------------------------
 * The variables, in value-reference order, with their start values and kind.
 * recipe.py checks this table against toraplant_physics (PlantParameters,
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

/* DormandPrince45.derivative: y' = (dq, ddq) for y = (q, dq). */
typedef struct {
    const Dynamics *dynamics;
    const double *inputs; /* Q1, Q2, Q3 */
} DerivativeContext;

static const char *derivative(const void *context, const double *y, double *dy) {
    const DerivativeContext *dc = (const DerivativeContext *)context;
    double a[3];
    const char *why = accelerations(dc->dynamics, y[0], y[3], dc->inputs[0], dc->inputs[1], dc->inputs[2], a);
    if (why) return why;
    dy[0] = y[3];
    dy[1] = y[4];
    dy[2] = y[5];
    dy[3] = a[0];
    dy[4] = a[1];
    dy[5] = a[2];
    return NULL;
}

/* The integrator's stages: the same derivative in the stage_accelerations form. */
static const char *stage_derivative(const void *context, const double *y, double *dy) {
    double a[3];
    const char *why = stage_accelerations((const StageAccelerations *)context, y[0], y[3], a);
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
    Dynamics dynamics;          /* from the parameters, at the end of initialization */
    Dp45 integrator;
} PlantData;

/* Outputs from the state y, with the accelerations for the current inputs
 * (the Python slave's _write_outputs).  NULL, or the text of Python's exception. */
static const char *write_outputs(double *values, const Dynamics *d, const double y[N_STATES]) {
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

static Status undefined_at_start(Instance *inst, const char *why) {
    char text[MESSAGE_CAPACITY + 64];
    snprintf(text, sizeof text, "accelerations undefined at the initial state (%s)", why);
    return fmu_fail(inst, text);
}

/* Before initialization ends, outputs follow the parameters and inputs (the Python
 * slave's _outputs_before_run): nothing changes while a parameter is out of range. */
static Status plant_outputs_before_run(Instance *inst) {
    char problems[MESSAGE_CAPACITY];
    double *values = fmu_values(inst);
    PlantData *data = (PlantData *)fmu_data(inst);
    const char *why;
    if (parameter_problems(values, problems, sizeof problems)) return STATUS_OK;
    dynamics_init(&data->dynamics, values); /* (Model Exchange: derivatives at the start) */
    initial_state(values, data->y);
    why = write_outputs(values, &data->dynamics, data->y);
    return why ? undefined_at_start(inst, why) : STATUS_OK;
}

static Status plant_exit_initialization(Instance *inst) {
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
    why = write_outputs(values, &data->dynamics, data->y);
    return why ? undefined_at_start(inst, why) : STATUS_OK;
}

/* rtol or atol set after initialization: validate, then hand it to the integrator
 * (the Python slave's _parameter_changed); a refused value is taken back. */
static Status plant_parameter_changed(Instance *inst, uint32_t vr, double old_value) {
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
    return STATUS_OK;
}

static Status plant_do_step(Instance *inst, double raw_time, double time, double step) {
    char message[MESSAGE_CAPACITY], text[MESSAGE_CAPACITY + 64];
    double inputs[3], y_new[N_STATES];
    double *values = fmu_values(inst);
    PlantData *data = (PlantData *)fmu_data(inst);
    const char *why;
    DerivativeContext derivatives;
    StageAccelerations stages;
    Dp45System system;
    inputs[0] = values[VR_Q1];
    inputs[1] = values[VR_Q2];
    inputs[2] = values[VR_Q3];
    if (!isfinite(inputs[0]) || !isfinite(inputs[1]) || !isfinite(inputs[2])) {
        snprintf(message, sizeof message, "non-finite input Q = (%s, %s, %s) at t = %s", py_repr(inputs[0]).text,
                 py_repr(inputs[1]).text, py_repr(inputs[2]).text, py_repr(raw_time).text);
        return fmu_fail(inst, message);
    }
    derivatives.dynamics = &data->dynamics;
    derivatives.inputs = inputs;
    system.n = N_STATES;
    system.first = derivative;
    system.first_context = &derivatives;
    system.stage = stage_init(&stages, &data->dynamics, inputs) == NULL ? stage_derivative : NULL;
    system.stage_context = &stages;
    if (dp45_advance(&data->integrator, &system, data->y, step, time, y_new, message, sizeof message))
        return fmu_fail(inst, message);
    memcpy(data->y, y_new, sizeof data->y);
    why = write_outputs(values, &data->dynamics, data->y);
    if (why) {
        snprintf(text, sizeof text, "accelerations undefined at t = %s (%s)", py_repr(time + step).text, why);
        return fmu_fail(inst, text);
    }
    return STATUS_OK;
}

static int plant_valid_data(const void *data) {
    const PlantData *p = (const PlantData *)data;
    return p->integrator.has_step_size == 0 || p->integrator.has_step_size == 1;
}

/* Model Exchange: the states are q1..q3, dq1..dq3 (value-reference order). */
static const uint32_t STATES[N_STATES] = {VR_q1, VR_q2, VR_q3, VR_dq1, VR_dq2, VR_dq3};
static const double NOMINALS[N_STATES] = {1.0, 1.0, 1.0, 1.0, 1.0, 1.0};

static const char *plant_set_states(Instance *inst, const double *x) {
    PlantData *data = (PlantData *)fmu_data(inst);
    memcpy(data->y, x, sizeof data->y);
    return write_outputs(fmu_values(inst), &data->dynamics, data->y);
}

static const char *plant_get_derivatives(Instance *inst, double *dx) {
    const double *values = fmu_values(inst);
    PlantData *data = (PlantData *)fmu_data(inst);
    DerivativeContext context;
    context.dynamics = &data->dynamics;
    context.inputs = values + VR_Q1;
    return derivative(&context, data->y, dx);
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
    plant_outputs_before_run,
    plant_exit_initialization,
    plant_parameter_changed,
    plant_do_step,
    plant_valid_data,
    N_STATES,
    STATES,
    NOMINALS,
    plant_set_states,
    plant_get_derivatives,
    NULL, /* no direct feedthrough: the outputs are those of the last step */
};
