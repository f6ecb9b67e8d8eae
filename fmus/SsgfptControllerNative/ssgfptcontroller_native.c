/*
 * SsgfptControllerNative: SSGFPT adaptive control with rotary time-sharing (Tar,
 * Bito, Rudas 2016), the control law only: its variable table, the law, the
 * validation of its parameters and the hooks of the version-neutral model interface
 * (fmus/toolkit/native/model.h); the FMI glue (fmi2_functions.c, fmi3_functions.c) makes it
 * an FMI 2.0 or 3.0 co-simulation FMU.  A sampled control law has no honest Model
 * Exchange form, so it offers co-simulation only.
 *
 * A port of the controller package (ssgfpt.py, schedule.py, tracking.py,
 * inverse_models.py, law.py, parameters.py) and of the behaviour of
 * fmus/SsgfptController/ssgfptcontroller_slave.py, operation for operation and in
 * Python's order of evaluation, so that both controllers agree to the last bit on
 * the same libm (sin, cos, tanh, atanh, pow, floor are the functions Python's math
 * module calls).  Where Python raises (math domain error, division by zero, floor of
 * a NaN or an infinity) this file reports the same text.  fmus/SsgfptControllerNative/recipe.py
 * checks the variable table below against the Python definitions before compiling.
 */

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

/* ---------------------------------------------------------------------------------
 * The variables, in value-reference order (python -m fmus.SsgfptControllerNative.recipe prints
 * this table from ControllerParameters and the slave's signals; the build checks it).
 * ------------------------------------------------------------------------------ */
#define MODEL_VARIABLES(X)                 \
    X(Lambda, 4.0, TUNABLE)                \
    X(Kc, 0.5, FIXED)                      \
    X(Dc, 0.6, FIXED)                      \
    X(Jc, 0.2, FIXED)                      \
    X(Ac1, -0.75, TUNABLE)                 \
    X(Ac2, -2.0, TUNABLE)                  \
    X(Ac3, -2.0, TUNABLE)                  \
    X(slot1, 2.0, FIXED)                   \
    X(slot2, 2.0, FIXED)                   \
    X(slot3, 1.0, FIXED)                   \
    X(tau_na, 0.005, FIXED)                \
    X(adaptive, 1, TUNABLE_BOOLEAN)        \
    X(M_a, 7.5, TUNABLE)                   \
    X(L_a, 1.5, TUNABLE)                   \
    X(m_a, 3.0, TUNABLE)                   \
    X(Theta_a, 9.0, TUNABLE)               \
    X(g_a, 14.715, TUNABLE)                \
    X(response_delay, 0, FIXED_INTEGER)    \
    X(acc_from_velocity, 0, FIXED_BOOLEAN) \
    X(Q1_max, 1000.0, TUNABLE)             \
    X(contraction_floor, 1e-09, FIXED)     \
    X(qN1_offset, 0.0, FIXED)              \
    X(qN1_amp, 0.4, FIXED)                 \
    X(qN1_omega, 0.8, FIXED)               \
    X(qN1_phase, 0.0, FIXED)               \
    X(qN2_offset, 0.0, FIXED)              \
    X(qN2_amp, -0.3, FIXED)                \
    X(qN2_omega, 1.2, FIXED)               \
    X(qN2_phase, 0.0, FIXED)               \
    X(qN3_offset, 0.0, FIXED)              \
    X(qN3_amp, 0.1, FIXED)                 \
    X(qN3_omega, 0.6, FIXED)               \
    X(qN3_phase, 0.0, FIXED)               \
    X(x_star, 0.0, CALCULATED)             \
    X(q1, 0.0, INPUT)                      \
    X(q2, 0.0, INPUT)                      \
    X(q3, 0.0, INPUT)                      \
    X(dq1, 0.0, INPUT)                     \
    X(dq2, 0.0, INPUT)                     \
    X(dq3, 0.0, INPUT)                     \
    X(ddq1, 0.0, INPUT)                    \
    X(ddq2, 0.0, INPUT)                    \
    X(ddq3, 0.0, INPUT)                    \
    X(Q1, 0.0, OUTPUT)                     \
    X(active_axis, 1, OUTPUT_INTEGER)      \
    X(adaptivity_on, 0, OUTPUT_BOOLEAN)    \
    X(qN1, 0.0, OUTPUT)                    \
    X(qN2, 0.0, OUTPUT)                    \
    X(qN3, 0.0, OUTPUT)                    \
    X(ddq_des, 0.0, OUTPUT)                \
    X(ddq_deformed, 0.0, OUTPUT)           \
    X(contraction, 0.0, OUTPUT)

MODEL_TABLES;

#define N_PARAMETERS VR_x_star /* the fields of ControllerParameters come first */
#define MAX_RESPONSE_DELAY 1000 /* ControllerParameters.problems: 0..1000 */
#define SLOT_TOLERANCE 1e-9     /* schedule.SLOT_TOLERANCE */
#define FIXED_POINT_SAMPLES 4096 /* Ssgfpt.fixed_points(samples=4096) */

/* Record the first error only: Python stops at the first exception it raises. */
static void raise_error(const char **error, const char *text) {
    if (*error == NULL) *error = text;
}

/* math.sin, math.cos, math.atanh: libm, and Python's ValueError where it raises. */
static double py_sin(double x, const char **error) {
    if (isinf(x)) raise_error(error, DOMAIN_ERROR);
    return sin(x);
}

static double py_cos(double x, const char **error) {
    if (isinf(x)) raise_error(error, DOMAIN_ERROR);
    return cos(x);
}

static double py_atanh(double x, const char **error) {
    if (!isnan(x) && !(fabs(x) < 1.0)) raise_error(error, DOMAIN_ERROR);
    return atanh(x);
}

/* math.floor(x) as the float Python multiplies with (an int, converted back exactly). */
static double py_floor(double x, const char **error) {
    if (isnan(x)) raise_error(error, "cannot convert float NaN to integer");
    if (isinf(x)) raise_error(error, "cannot convert float infinity to integer");
    return floor(x);
}

/* ---------------------------------------------------------------------------------
 * The SSGFPT map: Ssgfpt of ssgfpt.py.
 * ------------------------------------------------------------------------------ */
typedef struct {
    double Kc, Dc, Jc, half, s;
} Map;

static void map_init(Map *m, double Kc, double Dc, double Jc) {
    m->Kc = Kc;
    m->Dc = Dc;
    m->Jc = Jc;
    m->half = 0.5 * (Kc + Jc);
    m->s = 1.0 + m->half;
}

static double h_inv(const Map *m, double y, const char **error) {
    return m->Dc + m->s * py_atanh((y + m->half) / m->s, error);
}

/* x_{n+1} = h^-1(g(x_n)) = Dc + s atanh((tanh(x) - Kc + (Kc+Jc)/2) / s) */
static double map_F(const Map *m, double x, const char **error) {
    return m->Dc + m->s * py_atanh((tanh(x) - m->Kc + m->half) / m->s, error);
}

static double map_F_prime(const Map *m, double x, const char **error) {
    double u = (map_F(m, x, error) - m->Dc) / m->s;
    double denominator = 1.0 - pow(tanh(u), 2.0);
    if (denominator == 0.0) {
        raise_error(error, DIVISION_BY_ZERO);
        return NAN;
    }
    return (1.0 - pow(tanh(x), 2.0)) / denominator;
}

/* Ssgfpt._bisect: the sign change of F(x) - x in [lo, hi], to adjacent floats. */
static double bisect(const Map *m, double lo, double hi, const char **error) {
    for (;;) {
        double mid = 0.5 * (lo + hi), residual;
        if (mid <= lo || mid >= hi || isnan(mid) || *error) return mid; /* (NaN: Python would loop for ever) */
        residual = map_F(m, mid, error) - mid;
        if (residual == 0.0) return mid;
        if (residual > 0.0)
            lo = mid;
        else
            hi = mid;
    }
}

static double fixed_point(const Map *m, const char **error) {
    double lo = h_inv(m, -1.0 - m->Kc, error), hi = h_inv(m, 1.0 - m->Kc, error);
    return *error ? NAN : bisect(m, lo, hi, error);
}

/* len(Ssgfpt.fixed_points()): a grid over F's range, sign changes bisected, and
 * the saturated ends counted as Python counts them. */
static int fixed_point_count(const Map *m, const char **error) {
    double lo = h_inv(m, -1.0 - m->Kc, error), hi = h_inv(m, 1.0 - m->Kc, error), left, right, residual;
    int count, left_positive, right_positive, i;
    if (*error) return 0;
    count = map_F(m, lo, error) - lo <= 0.0 ? 1 : 0;
    left = lo;
    left_positive = !count;
    for (i = 1; i <= FIXED_POINT_SAMPLES && !*error; i++) {
        right = lo + (hi - lo) * (double)i / (double)FIXED_POINT_SAMPLES;
        residual = map_F(m, right, error) - right;
        right_positive = residual > 0.0;
        if (residual == 0.0) {
            count++;
        } else if (right_positive != left_positive) {
            bisect(m, left, right, error);
            count++;
        }
        left = right;
        left_positive = right_positive;
    }
    if (left_positive) count++;
    return count;
}

/* ---------------------------------------------------------------------------------
 * Parameter validation: ControllerParameters.problems and ssgfpt_problems of
 * parameters.py, with the same messages joined by "; ".
 * ------------------------------------------------------------------------------ */
typedef struct {
    char *text;
    size_t capacity;
    int count;
} Problems;

static void add_problem(Problems *p, const char *format, const char *name, const char *value, const char *other) {
    size_t used = strlen(p->text);
    if (used < p->capacity) {
        if (p->count) snprintf(p->text + used, p->capacity - used, "; ");
        used = strlen(p->text);
        snprintf(p->text + used, p->capacity - used, format, name, value, other);
    }
    p->count += 1;
}

static void ssgfpt_problems(Problems *p, double Kc, double Dc, double Jc) {
    char names[160], text[64];
    const char *error = NULL;
    double x_star, slope;
    int count;
    Map m;
    map_init(&m, Kc, Dc, Jc);
    snprintf(names, sizeof names, "Kc, Dc, Jc = %s, %s, %s", py_repr(Kc).text, py_repr(Dc).text, py_repr(Jc).text);
    x_star = fixed_point(&m, &error);
    count = error ? 0 : fixed_point_count(&m, &error);
    if (!error && count != 1) {
        snprintf(text, sizeof text, "%d", count);
        add_problem(p, "%s: the SSGFPT map has %s fixed points; it needs exactly one (x*)%s", names, text, "");
        return;
    }
    slope = error ? NAN : map_F_prime(&m, x_star, &error);
    if (error) {
        add_problem(p, "%s: %s%s", names, error, "");
        return;
    }
    if (!(slope > 1e-9)) {
        if (isnan(slope))
            snprintf(text, sizeof text, "nan");
        else
            snprintf(text, sizeof text, "%.1e", slope);
        add_problem(p, "%s: the SSGFPT map is saturated at x* (F'(x*) = %s); adaptivity would do nothing%s", names,
                    text, "");
    }
}

/* The count of problems, their text in buffer.  with_map: also the SSGFPT map's
 * (Kc, Dc, Jc are fixed: once accepted at initialization, they stay accepted). */
static int parameter_problems(const double *values, char *buffer, size_t capacity, int with_map) {
    static const int positive[] = {VR_Lambda, VR_Kc,  VR_Dc,  VR_Jc,      VR_slot1, VR_slot2,
                                   VR_slot3,  VR_M_a, VR_L_a, VR_m_a, VR_Theta_a, VR_Q1_max};
    static const int slots[] = {VR_slot1, VR_slot2, VR_slot3};
    Problems p;
    char delay[24];
    int i;
    p.text = buffer;
    p.capacity = capacity;
    p.count = 0;
    buffer[0] = '\0';
    for (i = 0; i < N_PARAMETERS; i++)
        if (TYPES[i] == TYPE_REAL && !isfinite(values[i]))
            add_problem(&p, "%s = %s: must be finite%s", VARIABLE_NAMES[i], py_repr(values[i]).text, "");
    if (p.count) return p.count;
    for (i = 0; i < (int)(sizeof positive / sizeof positive[0]); i++)
        if (!(values[positive[i]] > 0.0))
            add_problem(&p, "%s = %s: must be > 0%s", VARIABLE_NAMES[positive[i]], py_repr(values[positive[i]]).text, "");
    if (!(values[VR_tau_na] >= 0.0)) add_problem(&p, "%s = %s: must be >= 0%s", "tau_na", py_repr(values[VR_tau_na]).text, "");
    if (!(values[VR_contraction_floor] >= 0.0))
        add_problem(&p, "%s = %s: must be >= 0%s", "contraction_floor", py_repr(values[VR_contraction_floor]).text, "");
    for (i = 0; i < 3; i++)
        if (!(values[slots[i]] >= values[VR_tau_na]))
            add_problem(&p, "%s = %s: must be >= tau_na = %s", VARIABLE_NAMES[slots[i]], py_repr(values[slots[i]]).text,
                        py_repr(values[VR_tau_na]).text);
    if (!(0.0 <= values[VR_response_delay] && values[VR_response_delay] <= MAX_RESPONSE_DELAY)) {
        snprintf(delay, sizeof delay, "%d", (int)values[VR_response_delay]);
        add_problem(&p, "%s = %s: must be in 0..1000%s", "response_delay", delay, "");
    }
    if (with_map && values[VR_Kc] > 0.0 && values[VR_Dc] > 0.0 && values[VR_Jc] > 0.0)
        ssgfpt_problems(&p, values[VR_Kc], values[VR_Dc], values[VR_Jc]);
    return p.count;
}

/* ---------------------------------------------------------------------------------
 * The law's memory (ControlLaw of law.py): the model's part of the FMU state.
 * ------------------------------------------------------------------------------ */
typedef struct {
    Map map;
    double x_star;
    double period, starts[3]; /* RotarySchedule */
    /* r_{k-3p} .. r_{k-1}, p = response_delay + 1: deque(maxlen = 3p) as a ring */
    double history[3 * (MAX_RESPONSE_DELAY + 1)];
    int32_t history_capacity, history_length, history_oldest;
    int32_t stride;          /* p */
    int32_t adaptive_streak; /* consecutive adaptive cycles of one axis, capped at 2p + 1 */
    int32_t previous_axis;   /* the axis of the last cycle, 0 before the first */
    int32_t running;           /* the law exists (initialization has ended) */
    int32_t has_previous_time; /* acc_from_velocity: a previous cycle exists */
    int32_t x_star_before_run;
    double previous_time, previous_dq[3];
    int64_t saturation_count;
} Law;

/* RotarySchedule.locate: the axis (1..3) at t and the time since its slot began. */
static int locate(const Law *law, double t, double *time_in_slot, const char **error) {
    double turns = py_floor((t + SLOT_TOLERANCE) / law->period, error);
    double phase = t - turns * law->period;
    int axis;
    if (phase < law->starts[1] - SLOT_TOLERANCE)
        axis = 1;
    else if (phase < law->starts[2] - SLOT_TOLERANCE)
        axis = 2;
    else
        axis = 3;
    *time_in_slot = py_max(0.0, phase - law->starts[axis - 1]);
    return axis;
}

/* SinusoidalMotion.at: (q_N, dq_N, ddq_N) of axis i (0..2) at t. */
static void nominal_at(const double *values, int i, double t, double out[3], const char **error) {
    const int base = VR_qN1_offset + 4 * i;
    double offset = values[base], amp = values[base + 1], omega = values[base + 2], phase = values[base + 3];
    double angle = omega * t + phase;
    double s = py_sin(angle, error), c = py_cos(angle, error);
    out[0] = offset + amp * s;
    out[1] = amp * omega * c;
    out[2] = -amp * omega * omega * s;
}

/* ApproximateModel.torque: eq. (5), (6) or (7) for the deformed input r. */
static double torque(const double *values, int axis, double q1, double dq1, double acceleration, const char **error) {
    double m = values[VR_m_a], M = values[VR_M_a], L = values[VR_L_a], g = values[VR_g_a];
    double s = sin(q1), c = cos(q1), mL = m * L, gravity = mL * g * s, inertia, coupling;
    if (axis == 3) {
        if (c == 0.0) raise_error(error, DIVISION_BY_ZERO);
        return (-(m + M) * L / c + mL * c) * acceleration + mL * L * s * dq1 * dq1 / c - gravity;
    }
    if (m + M == 0.0) raise_error(error, DIVISION_BY_ZERO);
    inertia = mL * L - mL * mL * c * c / (m + M);
    coupling = mL * mL * c * s * dq1 * dq1 / (m + M);
    if (axis == 1) return inertia * acceleration + coupling - gravity;
    return -inertia * acceleration + coupling - gravity;
}

/* law.contraction_estimate: the ratio of successive second differences of one chain
 * of eq. (2), in exactly the order of the Python function. */
static double contraction_estimate(double r, double r_p, double r_2p, double r_3p, double floor_) {
    double step = r - r_p;
    double step_p = r_p - r_2p;
    double step_2p = r_2p - r_3p;
    double numerator = step - step_p;
    double denominator = step_p - step_2p;
    if (fabs(denominator) > floor_) return numerator / denominator;
    return 0.0;
}

/* history[-n] of the Python deque: the n-th newest entry (1 <= n <= history_length). */
static double history_back(const Law *law, int32_t n) {
    return law->history[(law->history_oldest + law->history_length - n) % law->history_capacity];
}

static void write_outputs(double *values, double Q1, int axis, int adaptivity_on, const double qN[3], double ddq_des,
                    double ddq_deformed, double contraction) {
    values[VR_Q1] = Q1;
    values[VR_active_axis] = (double)axis;
    values[VR_adaptivity_on] = adaptivity_on ? 1.0 : 0.0;
    values[VR_qN1] = qN[0];
    values[VR_qN2] = qN[1];
    values[VR_qN3] = qN[2];
    values[VR_ddq_des] = ddq_des;
    values[VR_ddq_deformed] = ddq_deformed;
    values[VR_contraction] = contraction;
}

/* ---------------------------------------------------------------------------------
 * The hooks of the shared FMI layer.
 * ------------------------------------------------------------------------------ */
/* In initialization mode x_star follows Kc, Dc, Jc (the slave's _outputs_before_run); until a
 * valid set is seen it is that of the defaults, as the slave starts with. */
static Status controller_outputs_before_run(Instance *inst) {
    char problems[MESSAGE_CAPACITY];
    double *values = fmu_values(inst);
    Law *law = (Law *)fmu_data(inst);
    const double *source = values;
    const char *error = NULL;
    Map m;
    if (parameter_problems(values, problems, sizeof problems, 1)) {
        if (law->x_star_before_run) return STATUS_OK;
        source = START_VALUES;
    }
    map_init(&m, source[VR_Kc], source[VR_Dc], source[VR_Jc]);
    values[VR_x_star] = fixed_point(&m, &error);
    law->x_star_before_run = 1;
    return STATUS_OK;
}

static Status controller_exit_initialization(Instance *inst) {
    char problems[MESSAGE_CAPACITY], text[MESSAGE_CAPACITY + 64];
    double *values = fmu_values(inst), t = inst->state->grid.start, qN[3], motion[3], time_in_slot;
    Law *law = (Law *)fmu_data(inst);
    const char *error = NULL;
    int axis, i;
    if (parameter_problems(values, problems, sizeof problems, 1)) return fmu_fail(inst, problems);
    memset(law, 0, sizeof *law);
    map_init(&law->map, values[VR_Kc], values[VR_Dc], values[VR_Jc]);
    law->x_star = fixed_point(&law->map, &error);
    law->period = values[VR_slot1] + values[VR_slot2] + values[VR_slot3];
    law->starts[0] = 0.0;
    law->starts[1] = values[VR_slot1];
    law->starts[2] = values[VR_slot1] + values[VR_slot2];
    law->stride = (int32_t)values[VR_response_delay] + 1;
    law->history_capacity = 3 * law->stride;
    axis = locate(law, t, &time_in_slot, &error);
    for (i = 0; i < 3; i++) {
        nominal_at(values, i, t, motion, &error);
        qN[i] = motion[0];
    }
    if (error) {
        snprintf(text, sizeof text, "initial outputs at t = %s: %s", py_repr(t).text, error);
        return fmu_fail(inst, text);
    }
    law->running = 1;
    law->x_star_before_run = 1;
    values[VR_x_star] = law->x_star;
    write_outputs(values, 0.0, axis, 0, qN, 0.0, 0.0, 0.0);
    return STATUS_OK;
}

/* A tunable parameter set after initialization (the slave's _parameter_changed): the law reads
 * gains, model and limits from the values, so only a refusal has work to do. */
static Status controller_parameter_changed(Instance *inst, uint32_t vr, double old_value) {
    char problems[MESSAGE_CAPACITY];
    double *values = fmu_values(inst);
    if (parameter_problems(values, problems, sizeof problems, 0)) {
        values[vr] = old_value;
        return fmu_fail(inst, problems);
    }
    return STATUS_OK;
}

static const char *const INPUT_NAMES[] = {"q1", "q2", "q3", "dq1", "dq2", "dq3", "ddq1", "ddq2", "ddq3"};

/* ControlLaw._reject_non_finite: name the first non-finite measurement. */
static Status reject_non_finite(Instance *inst, double t, const double *inputs, int count) {
    char text[256];
    int i;
    for (i = 0; i < count; i++)
        if (!isfinite(inputs[i])) {
            snprintf(text, sizeof text, "input %s = %s is not finite at t = %s", INPUT_NAMES[i], py_repr(inputs[i]).text,
                     py_repr(t).text);
            return fmu_fail(inst, text);
        }
    snprintf(text, sizeof text, "inputs overflow at t = %s", py_repr(t).text);
    return fmu_fail(inst, text);
}

/* ControlLaw.cycle at t = t_k (snapped to the grid) with the inputs at t_k. */
static Status controller_do_step(Instance *inst, double raw_time, double t, double step) {
    char text[512];
    double *values = fmu_values(inst);
    Law *law = (Law *)fmu_data(inst);
    const double *q = values + VR_q1, *dq = values + VR_dq1, *ddq = values + VR_ddq1;
    const int from_velocity = values[VR_acc_from_velocity] != 0.0;
    const char *error = NULL;
    double nominal[3][3], qN[3], time_in_slot, ddq_des, response = 0.0, r, Q1, limit, Lambda, e, de, contraction;
    int axis, j, i, has_response, adaptivity_on, saturated;
    int32_t stride = law->stride, streak;
    (void)step;
    if (!isfinite(q[0] + q[1] + q[2] + (dq[0] + dq[1] + dq[2]) + (from_velocity ? 0.0 : ddq[0] + ddq[1] + ddq[2])))
        return reject_non_finite(inst, t, q, from_velocity ? 6 : 9);
    axis = locate(law, t, &time_in_slot, &error);
    j = axis - 1;
    for (i = 0; i < 3; i++) {
        nominal_at(values, i, t, nominal[i], &error);
        qN[i] = nominal[i][0];
    }
    /* tracking.desired_acceleration, eq. (8c) */
    Lambda = values[VR_Lambda];
    e = nominal[j][0] - q[j];
    de = nominal[j][1] - dq[j];
    ddq_des = nominal[j][2] + 2.0 * Lambda * de + Lambda * Lambda * e;
    if (from_velocity) {
        has_response = law->has_previous_time;
        if (has_response) {
            double dt = t - law->previous_time;
            if (dt == 0.0) raise_error(&error, DIVISION_BY_ZERO);
            response = (dq[j] - law->previous_dq[j]) / dt;
        }
        law->previous_time = t;
        law->has_previous_time = 1;
        for (i = 0; i < 3; i++) law->previous_dq[i] = dq[i];
    } else {
        has_response = 1;
        response = ddq[j];
    }
    adaptivity_on = values[VR_adaptive] != 0.0 && has_response && law->history_length >= stride &&
                    time_in_slot >= values[VR_tau_na] - SLOT_TOLERANCE;
    if (adaptivity_on) {
        /* Ssgfpt.deform, eq. (2): r_k = F(Ac (f - r_des) + x*) + r_{k-p} - x*, p = d + 1 */
        double gain = values[VR_Ac1 + j], x_star = law->x_star;
        double previous = history_back(law, stride);
        r = map_F(&law->map, gain * (response - ddq_des) + x_star, &error) + previous - x_star;
        streak = axis == law->previous_axis ? (law->adaptive_streak + 1 < 2 * stride + 1 ? law->adaptive_streak + 1
                                                                                          : 2 * stride + 1)
                                            : 1;
    } else {
        r = ddq_des;
        streak = 0;
    }
    law->adaptive_streak = streak;
    law->previous_axis = axis;
    if (streak >= 2 * stride + 1)
        contraction = contraction_estimate(r, history_back(law, stride), history_back(law, 2 * stride),
                                           history_back(law, 3 * stride), values[VR_contraction_floor]);
    else
        contraction = 0.0;
    if (law->history_length < law->history_capacity) {
        law->history[(law->history_oldest + law->history_length) % law->history_capacity] = r;
        law->history_length += 1;
    } else {
        law->history[law->history_oldest] = r;
        law->history_oldest = (law->history_oldest + 1) % law->history_capacity;
    }
    Q1 = torque(values, axis, q[0], dq[0], r, &error);
    limit = values[VR_Q1_max];
    saturated = !(-limit <= Q1 && Q1 <= limit);
    if (saturated) {
        if (isnan(Q1) && error == NULL) {
            snprintf(text, sizeof text, "torque is not a number at t = %s (axis %d, q1 = %s)", py_repr(t).text, axis,
                     py_repr(q[0]).text);
            return fmu_fail(inst, text);
        }
        Q1 = copysign(limit, Q1);
        law->saturation_count += 1;
    }
    if (error) return fmu_fail(inst, error);
    write_outputs(values, Q1, axis, adaptivity_on, qN, ddq_des, r, contraction);
    if (saturated && law->saturation_count == 1) {
        snprintf(text, sizeof text,
                 "|Q1| saturated at Q1_max = %s at t = %s (further saturations are counted, not logged)",
                 py_repr(limit).text, py_repr(raw_time).text);
        fmu_warn(inst, text);
    }
    return STATUS_OK;
}

static int controller_valid_data(const void *data) {
    const Law *law = (const Law *)data;
    if (law->running != 0 && law->running != 1) return 0;
    if (!law->running) return 1;
    return law->stride >= 1 && law->stride <= MAX_RESPONSE_DELAY + 1 && law->history_capacity == 3 * law->stride &&
           law->history_length >= 0 && law->history_length <= law->history_capacity && law->history_oldest >= 0 &&
           law->history_oldest < law->history_capacity && law->adaptive_streak >= 0 &&
           law->adaptive_streak <= 2 * law->stride + 1 && law->previous_axis >= 0 && law->previous_axis <= 3 &&
           (law->has_previous_time == 0 || law->has_previous_time == 1);
}

const Model MODEL = {
    "SsgfptControllerNative",
    MODEL_GUID,
    N_VARIABLES,
    VARIABLE_NAMES,
    START_VALUES,
    KINDS,
    TYPES,
    sizeof(Law),
    0x53534746u, /* "SSGF" */
    2u,          /* layout of the state block (2: the contraction estimate's memory) */
    {'S', 'S', 'G', 'F', 'N', 'A', 'T', '\0'},
    controller_outputs_before_run,
    controller_exit_initialization,
    controller_parameter_changed,
    controller_do_step,
    controller_valid_data,
    0, /* no continuous states: co-simulation only */
    NULL,
    NULL,
    NULL,
    NULL,
    NULL, /* no direct feedthrough: the outputs are those of the last step */
};
