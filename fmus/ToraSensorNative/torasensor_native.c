/*
 * ToraSensorNative: the TORA sensor (delay, bias, seeded Gaussian noise, quantization,
 * first-order low-pass per channel), its variable table, the validation of its
 * parameters and the hooks of the version-neutral model interface
 * (fmus/toolkit/native/model.h); the FMI glue (fmi2_functions.c, fmi3_functions.c) makes it
 * an FMI 2.0 or 3.0 co-simulation FMU with direct feedthrough (the evaluate hook:
 * outputs are computed when read, from the inputs set at the communication point;
 * doStep commits the point from its last evaluation, as Sensor.advance does).
 *
 * A port of fmus/ToraSensor/torasensor_model.py (Sensor, the generator, the
 * problems of SensorParameters) and of the behaviour of torasensor_slave.py,
 * operation for operation, so that both sensors agree to the last bit on the same
 * libm (log, cos, sqrt, exp), with -ffp-contract=off.  fmus/ToraSensorNative/recipe.py checks
 * the variable table below against the Python definitions before compiling.
 */

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

/* ---------------------------------------------------------------------------------
 * The variables, in value-reference order (python -m fmus.ToraSensorNative.recipe prints this
 * table from SensorParameters and the signal tables; the build checks it).
 * ------------------------------------------------------------------------------ */
#define MODEL_VARIABLES(X)          \
    X(seed, 0, FIXED_INTEGER)       \
    X(sigma_q1, 0.0, FIXED)         \
    X(sigma_q2, 0.0, FIXED)         \
    X(sigma_q3, 0.0, FIXED)         \
    X(sigma_dq1, 0.0, FIXED)        \
    X(sigma_dq2, 0.0, FIXED)        \
    X(sigma_dq3, 0.0, FIXED)        \
    X(sigma_ddq1, 0.0, FIXED)       \
    X(sigma_ddq2, 0.0, FIXED)       \
    X(sigma_ddq3, 0.0, FIXED)       \
    X(bias_q1, 0.0, FIXED)          \
    X(bias_q2, 0.0, FIXED)          \
    X(bias_q3, 0.0, FIXED)          \
    X(bias_dq1, 0.0, FIXED)         \
    X(bias_dq2, 0.0, FIXED)         \
    X(bias_dq3, 0.0, FIXED)         \
    X(bias_ddq1, 0.0, FIXED)        \
    X(bias_ddq2, 0.0, FIXED)        \
    X(bias_ddq3, 0.0, FIXED)        \
    X(quantum_q1, 0.0, FIXED)       \
    X(quantum_q2, 0.0, FIXED)       \
    X(quantum_q3, 0.0, FIXED)       \
    X(quantum_dq1, 0.0, FIXED)      \
    X(quantum_dq2, 0.0, FIXED)      \
    X(quantum_dq3, 0.0, FIXED)      \
    X(quantum_ddq1, 0.0, FIXED)     \
    X(quantum_ddq2, 0.0, FIXED)     \
    X(quantum_ddq3, 0.0, FIXED)     \
    X(delay_q1, 0, FIXED_INTEGER)   \
    X(delay_q2, 0, FIXED_INTEGER)   \
    X(delay_q3, 0, FIXED_INTEGER)   \
    X(delay_dq1, 0, FIXED_INTEGER)  \
    X(delay_dq2, 0, FIXED_INTEGER)  \
    X(delay_dq3, 0, FIXED_INTEGER)  \
    X(delay_ddq1, 0, FIXED_INTEGER) \
    X(delay_ddq2, 0, FIXED_INTEGER) \
    X(delay_ddq3, 0, FIXED_INTEGER) \
    X(tau_q1, 0.0, FIXED)           \
    X(tau_q2, 0.0, FIXED)           \
    X(tau_q3, 0.0, FIXED)           \
    X(tau_dq1, 0.0, FIXED)          \
    X(tau_dq2, 0.0, FIXED)          \
    X(tau_dq3, 0.0, FIXED)          \
    X(tau_ddq1, 0.0, FIXED)         \
    X(tau_ddq2, 0.0, FIXED)         \
    X(tau_ddq3, 0.0, FIXED)         \
    X(q1, 0.0, INPUT)               \
    X(q2, 0.0, INPUT)               \
    X(q3, 0.0, INPUT)               \
    X(dq1, 0.0, INPUT)              \
    X(dq2, 0.0, INPUT)              \
    X(dq3, 0.0, INPUT)              \
    X(ddq1, 0.0, INPUT)             \
    X(ddq2, 0.0, INPUT)             \
    X(ddq3, 0.0, INPUT)             \
    X(q1_measured, 0.0, OUTPUT)     \
    X(q2_measured, 0.0, OUTPUT)     \
    X(q3_measured, 0.0, OUTPUT)     \
    X(dq1_measured, 0.0, OUTPUT)    \
    X(dq2_measured, 0.0, OUTPUT)    \
    X(dq3_measured, 0.0, OUTPUT)    \
    X(ddq1_measured, 0.0, OUTPUT)   \
    X(ddq2_measured, 0.0, OUTPUT)   \
    X(ddq3_measured, 0.0, OUTPUT)

MODEL_TABLES;

#define N_CHANNELS 9
#define MAX_DELAY 1000 /* torasensor_model.MAX_DELAY */
/* The first variable of each kind of per-channel parameter, of the inputs, of the outputs. */
#define SIGMA VR_sigma_q1
#define BIAS VR_bias_q1
#define QUANTUM VR_quantum_q1
#define DELAY VR_delay_q1
#define TAU VR_tau_q1
#define INPUTS VR_q1
#define OUTPUTS VR_q1_measured

/* ---------------------------------------------------------------------------------
 * The noise generator (torasensor_model: mix64, stream_key, uniform_pair,
 * standard_normal): SplitMix64 outputs 2n+1 and 2n+2 from the channel's key,
 * Box-Muller, cosine branch.
 * ------------------------------------------------------------------------------ */
#define GOLDEN 0x9E3779B97F4A7C15ull
#define TWO_PI 6.283185307179586

static uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static uint64_t stream_key(uint64_t seed, uint64_t channel) { return mix64((16u * seed + channel + 1u) * GOLDEN); }

static double standard_normal(uint64_t key, int64_t n) {
    uint64_t k = (uint64_t)n;
    uint64_t a = mix64(key + (2u * k + 1u) * GOLDEN), b = mix64(key + (2u * k + 2u) * GOLDEN);
    double u1 = (double)((a >> 11) + 1u) * 0x1p-53, u2 = (double)(b >> 11) * 0x1p-53;
    return sqrt(-2.0 * log(u1)) * cos(TWO_PI * u2);
}

/* round_half_even of torasensor_model: ties to even, the sign kept, non-finite passed through. */
static double round_half_even(double x) { return isfinite(x) ? copysign(py_round(x), x) : x; }

/* ---------------------------------------------------------------------------------
 * Parameter validation: SensorParameters.problems, the same messages joined by "; ".
 * ------------------------------------------------------------------------------ */
static void add_problem(char *buffer, size_t capacity, int *count, const char *name, const char *value,
                        const char *rule) {
    size_t used = strlen(buffer);
    if (used < capacity) snprintf(buffer + used, capacity - used, "%s%s = %s: %s", *count ? "; " : "", name, value, rule);
    *count += 1;
}

static int parameter_problems(const double *values, char *buffer, size_t capacity) {
    static const int checked[] = {SIGMA, QUANTUM, TAU};
    char text[32];
    int count = 0, i, c;
    buffer[0] = '\0';
    for (i = 0; i < VR_q1; i++)
        if (TYPES[i] == TYPE_REAL && !isfinite(values[i]))
            add_problem(buffer, capacity, &count, VARIABLE_NAMES[i], py_repr(values[i]).text, "must be finite");
    if (count) return count;
    if (!(values[VR_seed] >= 0.0)) {
        snprintf(text, sizeof text, "%d", (int)values[VR_seed]);
        add_problem(buffer, capacity, &count, "seed", text, "must be >= 0");
    }
    for (i = 0; i < 3; i++)
        for (c = 0; c < N_CHANNELS; c++)
            if (!(values[checked[i] + c] >= 0.0))
                add_problem(buffer, capacity, &count, VARIABLE_NAMES[checked[i] + c], py_repr(values[checked[i] + c]).text,
                            "must be >= 0");
    for (c = 0; c < N_CHANNELS; c++)
        if (!(0.0 <= values[DELAY + c] && values[DELAY + c] <= MAX_DELAY)) {
            snprintf(text, sizeof text, "%d", (int)values[DELAY + c]);
            add_problem(buffer, capacity, &count, VARIABLE_NAMES[DELAY + c], text, "must be in 0..1000");
        }
    return count;
}

/* ---------------------------------------------------------------------------------
 * The sensor's memory (torasensor_model.Sensor): the model's part of the FMU state.
 * ------------------------------------------------------------------------------ */
typedef struct {
    int64_t n;                  /* the communication point: doSteps since initialization */
    double step;                /* h of the last committed step */
    int32_t running;            /* initialization has ended */
    int32_t evaluated;          /* point n was read: its last evaluation is below (Sensor.evaluation) */
    double filtered[N_CHANNELS]; /* y[n - 1] */
    double evaluated_inputs[N_CHANNELS];  /* the inputs of the last read at point n */
    double evaluated_outputs[N_CHANNELS]; /* and its outputs */
    /* per channel with a delay d: x[k] at k mod d (the last d committed samples) */
    double history[N_CHANNELS][MAX_DELAY];
} Sensor;

/* Sensor.outputs: the measured values at point n from the inputs x (nothing changed). */
static void sensor_outputs(const double *values, const Sensor *s, const double *x, double *y) {
    const uint64_t seed = (uint64_t)values[VR_seed];
    int c;
    for (c = 0; c < N_CHANNELS; c++) {
        const int64_t d = (int64_t)values[DELAY + c];
        const double bias = values[BIAS + c], sigma = values[SIGMA + c], q = values[QUANTUM + c],
                     tau = values[TAU + c];
        double v;
        if (d == 0)
            v = x[c];
        else if (s->n - d >= 0)
            v = s->history[c][(s->n - d) % d];
        else
            v = s->n == 0 ? x[c] : s->history[c][0]; /* x before the first sample is x[0] */
        if (bias != 0.0) v = v + bias;
        if (sigma > 0.0) v = v + sigma * standard_normal(stream_key(seed, (uint64_t)c), s->n);
        if (q > 0.0) v = q * round_half_even(v / q);
        if (tau > 0.0 && s->n > 0) {
            const double previous = s->filtered[c];
            v = previous + (1.0 - exp(-s->step / tau)) * (v - previous);
        }
        y[c] = v;
    }
}

/* Sensor.commit: point n's inputs and outputs become the past; n + 1 next. */
static void sensor_commit(const double *values, Sensor *s, const double *x, const double *y, double step) {
    int c;
    for (c = 0; c < N_CHANNELS; c++) {
        const int64_t d = (int64_t)values[DELAY + c];
        if (d) s->history[c][s->n % d] = x[c];
        s->filtered[c] = y[c];
    }
    s->step = step;
    s->n += 1;
    s->evaluated = 0;
}

/* ---------------------------------------------------------------------------------
 * The hooks of the shared FMI layer.
 * ------------------------------------------------------------------------------ */
/* Before initialization ends the outputs are those of a fresh sensor of the current
 * parameters at point 0, if they are valid (the slave's _evaluate). */
static Status sensor_outputs_before_run(Instance *inst) {
    char problems[MESSAGE_CAPACITY];
    double *values = fmu_values(inst);
    Sensor *s = (Sensor *)fmu_data(inst);
    if (parameter_problems(values, problems, sizeof problems)) return STATUS_OK;
    s->n = 0;
    sensor_outputs(values, s, values + INPUTS, values + OUTPUTS);
    return STATUS_OK;
}

static Status sensor_exit_initialization(Instance *inst) {
    char problems[MESSAGE_CAPACITY];
    double *values = fmu_values(inst);
    Sensor *s = (Sensor *)fmu_data(inst);
    if (parameter_problems(values, problems, sizeof problems)) return fmu_fail(inst, problems);
    memset(s, 0, sizeof *s);
    s->running = 1;
    return STATUS_OK;
}

/* Direct feedthrough: the outputs at point n from the inputs set now, remembered as
 * point n's last evaluation (Sensor.read). */
static Status sensor_evaluate(Instance *inst) {
    double *values = fmu_values(inst);
    Sensor *s = (Sensor *)fmu_data(inst);
    sensor_outputs(values, s, values + INPUTS, values + OUTPUTS);
    memcpy(s->evaluated_inputs, values + INPUTS, sizeof s->evaluated_inputs);
    memcpy(s->evaluated_outputs, values + OUTPUTS, sizeof s->evaluated_outputs);
    s->evaluated = 1;
    return STATUS_OK;
}

/* fmi2DoStep(t_n, h): commit point n from its last evaluation (Sensor.advance: the
 * inputs set after the last read do not count; with no read at n, the inputs set
 * now), then n + 1. */
static Status sensor_do_step(Instance *inst, double raw_time, double time, double step) {
    char text[256];
    double *values = fmu_values(inst);
    Sensor *s = (Sensor *)fmu_data(inst);
    const double *committed = s->evaluated ? s->evaluated_inputs : values + INPUTS; /* Sensor.committed_inputs */
    int c;
    (void)time;
    for (c = 0; c < N_CHANNELS; c++)
        if (!isfinite(committed[c])) {
            snprintf(text, sizeof text, "input %s = %s is not finite at t = %s", VARIABLE_NAMES[INPUTS + c],
                     py_repr(committed[c]).text, py_repr(raw_time).text);
            return fmu_fail(inst, text);
        }
    if (!s->evaluated) sensor_evaluate(inst); /* no read at this point */
    sensor_commit(values, s, s->evaluated_inputs, s->evaluated_outputs, step);
    return STATUS_OK;
}

static int sensor_valid_data(const void *data) {
    const Sensor *s = (const Sensor *)data;
    return (s->running == 0 || s->running == 1) && (s->evaluated == 0 || s->evaluated == 1) && s->n >= 0;
}

const Model MODEL = {
    "ToraSensorNative",
    MODEL_GUID,
    N_VARIABLES,
    VARIABLE_NAMES,
    START_VALUES,
    KINDS,
    TYPES,
    sizeof(Sensor),
    0x53454e53u, /* "SENS" */
    2u,          /* layout of the state block (2: with the last evaluation) */
    {'S', 'E', 'N', 'S', 'N', 'A', 'T', '\0'},
    sensor_outputs_before_run,
    sensor_exit_initialization,
    NULL, /* no tunable parameters */
    sensor_do_step,
    sensor_valid_data,
    0, /* no continuous states: co-simulation only */
    NULL,
    NULL,
    NULL,
    NULL,
    sensor_evaluate,
};
