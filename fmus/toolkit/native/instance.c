/*
 * The neutral core of the native FMUs (see model.h): everything an FMI call does
 * that does not depend on the FMI version, over the model that the FMU's own file
 * defines (const Model MODEL).  The glue files check the mode first; this file
 * checks arguments, causality and variability, and keeps the state block.
 */

#include "model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const MODE_NAMES[] = {"?", "instantiated", "initialization mode", "step mode", "terminated", "error",
                                  "event mode", "continuous-time mode"};

const char *const LOG_CATEGORIES[] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll",
};
const size_t N_LOG_CATEGORIES = sizeof LOG_CATEGORIES / sizeof LOG_CATEGORIES[0];
#define INSTANCE_MAGIC 0x464d5532u /* "FMU2" */

/* ---------------------------------------------------------------------------------
 * Logging: errors and warnings are always logged, as "<instance>: <message>" (like
 * the Python slaves).
 * ------------------------------------------------------------------------------ */
static void log_line(Instance *inst, Status status, const char *category, const char *message) {
    char text[MESSAGE_CAPACITY + 256];
    if (inst == NULL || inst->sink == NULL) return;
    snprintf(text, sizeof text, "%s: %s", inst->instance_name, message);
    inst->sink(inst, status, category, text);
}

Status fmu_fail(Instance *inst, const char *message) {
    log_line(inst, STATUS_ERROR, "logStatusError", message);
    return STATUS_ERROR;
}

void fmu_warn(Instance *inst, const char *message) { log_line(inst, STATUS_WARNING, "logStatusWarning", message); }

Status fail_in_interface(Instance *inst, const char *function) {
    char text[256];
    snprintf(text, sizeof text, "%s must not be called in a %s instance", function,
             inst->interface == INTERFACE_MODEL_EXCHANGE ? "Model Exchange" : "co-simulation");
    return fmu_fail(inst, text);
}

Status null_argument(Instance *inst, const char *function) {
    char text[256];
    snprintf(text, sizeof text, "%s: NULL argument", function);
    return fmu_fail(inst, text);
}

Status fail_in_mode(Instance *inst, const char *function) {
    char text[256];
    unsigned mode = inst->state->mode;
    snprintf(text, sizeof text, "%s must not be called in %s", function, MODE_NAMES[mode <= MODE_LAST ? mode : 0]);
    return fmu_fail(inst, text);
}

/* ---------------------------------------------------------------------------------
 * The instance and its state block: head, values, model data.
 * ------------------------------------------------------------------------------ */
size_t state_size(void) { return sizeof(StateHead) + MODEL.n_variables * sizeof(double) + MODEL.data_size; }

void instance_reset(Instance *inst) {
    memset(inst->state, 0, state_size());
    inst->state->magic = MODEL.state_magic;
    inst->state->mode = MODE_INSTANTIATED;
    memcpy(fmu_values(inst), MODEL.starts, MODEL.n_variables * sizeof(double));
}

Instance *instance_checked(void *c) {
    Instance *inst = (Instance *)c;
    return (inst != NULL && inst->magic == INSTANCE_MAGIC) ? inst : NULL;
}

Instance *instance_new(Instance *probe, Interface interface) {
    const char *name = probe->instance_name ? probe->instance_name : "";
    Instance *inst = (Instance *)calloc(1, sizeof *inst);
    if (inst != NULL) inst->state = (StateHead *)calloc(1, state_size());
    if (inst != NULL) inst->instance_name = (char *)malloc(strlen(name) + 1);
    if (inst == NULL || inst->state == NULL || inst->instance_name == NULL) {
        if (inst != NULL) {
            free(inst->state);
            free(inst);
        }
        fmu_fail(probe, "out of memory");
        return NULL;
    }
    strcpy(inst->instance_name, name);
    inst->magic = INSTANCE_MAGIC;
    inst->interface = interface;
    inst->sink = probe->sink;
    inst->host_logger = probe->host_logger;
    inst->environment = probe->environment;
    inst->logging_on = probe->logging_on;
    inst->categories = (1u << N_LOG_CATEGORIES) - 1u;
    instance_reset(inst);
    return inst;
}

void instance_free(Instance *inst) {
    if (inst == NULL) return;
    inst->magic = 0;
    free(inst->state);
    free(inst->instance_name);
    free(inst);
}

Status instance_set_categories(Instance *inst, int logging_on, size_t n, const char *const categories[],
                               const char *function) {
    unsigned mask = 0;
    size_t i, j;
    char text[256];
    if (n > 0 && categories == NULL) {
        snprintf(text, sizeof text, "%s: NULL argument", function);
        return fmu_fail(inst, text);
    }
    for (i = 0; i < n; i++) {
        for (j = 0; j < N_LOG_CATEGORIES; j++)
            if (categories[i] && strcmp(categories[i], LOG_CATEGORIES[j]) == 0) break;
        if (j == N_LOG_CATEGORIES) {
            snprintf(text, sizeof text, "unknown log category %.100s", categories[i] ? categories[i] : "(null)");
            return fmu_fail(inst, text);
        }
        mask |= 1u << j;
    }
    inst->logging_on = logging_on ? 1 : 0;
    inst->categories = n ? mask : (1u << N_LOG_CATEGORIES) - 1u;
    return STATUS_OK;
}

/* ---------------------------------------------------------------------------------
 * Values
 * ------------------------------------------------------------------------------ */
Status unknown_reference(Instance *inst, uint32_t vr, const char *type_name) {
    char text[128];
    snprintf(text, sizeof text, "no %s variable with value reference %u", type_name, (unsigned)vr);
    return fmu_fail(inst, text);
}

Status check_references(Instance *inst, const uint32_t vr[], size_t nvr, const void *value, VariableType type,
                        const char *type_name, const char *function) {
    char text[128];
    size_t i;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        snprintf(text, sizeof text, "%s: NULL argument", function);
        return fmu_fail(inst, text);
    }
    for (i = 0; i < nvr; i++)
        if (vr[i] >= MODEL.n_variables || MODEL.types[vr[i]] != type) return unknown_reference(inst, vr[i], type_name);
    return STATUS_OK;
}

Status before_get(Instance *inst) {
    unsigned mode = inst->state->mode;
    if ((mode == MODE_INSTANTIATED || mode == MODE_INITIALIZATION) && MODEL.outputs_before_run != NULL)
        return MODEL.outputs_before_run(inst);
    if ((mode == MODE_STEP || mode == MODE_TERMINATED) && MODEL.evaluate != NULL) return MODEL.evaluate(inst);
    if ((mode == MODE_EVENT || mode == MODE_CONTINUOUS) && MODEL.n_states > 0) {
        /* Model Exchange: the outputs follow the inputs set since the states were. */
        double x[64];
        size_t i;
        for (i = 0; i < MODEL.n_states && i < 64; i++) x[i] = fmu_values(inst)[MODEL.states[i]];
        return set_states(inst, x, MODEL.n_states, "getting values");
    }
    return STATUS_OK;
}

Status set_value(Instance *inst, uint32_t vr, double value) {
    char text[256];
    double *values = fmu_values(inst), old = values[vr];
    VariableKind kind = (VariableKind)MODEL.kinds[vr];
    const char *name = MODEL.names[vr];
    unsigned mode = inst->state->mode;
    int running = mode != MODE_INSTANTIATED && mode != MODE_INITIALIZATION;
    if (kind == KIND_OUTPUT || kind == KIND_CALCULATED) {
        snprintf(text, sizeof text, "%s is %s; it cannot be set", name,
                 kind == KIND_OUTPUT ? "an output" : "a calculated parameter");
        return fmu_fail(inst, text);
    }
    if (kind == KIND_FIXED && running) {
        snprintf(text, sizeof text, "%s is a fixed parameter: it can only be set before initialization ends", name);
        return fmu_fail(inst, text);
    }
    values[vr] = value;
    if (kind == KIND_TUNABLE && running && MODEL.parameter_changed != NULL) return MODEL.parameter_changed(inst, vr, old);
    return STATUS_OK;
}

/* ---------------------------------------------------------------------------------
 * The life cycle
 * ------------------------------------------------------------------------------ */
Status start_experiment(Instance *inst, double start_time) {
    inst->state->time = start_time;
    inst->state->grid.start = start_time;
    inst->state->grid.has_step = 0;
    return STATUS_OK;
}

Status exit_initialization(Instance *inst) {
    Status status = MODEL.exit_initialization(inst);
    if (status <= STATUS_WARNING)
        inst->state->mode = inst->interface == INTERFACE_MODEL_EXCHANGE ? MODE_EVENT : MODE_STEP;
    return status;
}

Status do_step(Instance *inst, double time, double step) {
    double snapped_time = time, snapped_step = step;
    Status status;
    if (!isfinite(time) || !isfinite(step) || step < 0.0) {  /* the shim's check for pythonfmu FMUs too */
        char text[256];
        snprintf(text, sizeof text, "the communication step from t = %.17g by %.17g s is refused: its time and "
                 "step size must be finite, the step size not negative", time, step);
        inst->state->mode = MODE_ERROR;
        return fmu_fail(inst, text);
    }
    grid_snap(&inst->state->grid, &snapped_time, &snapped_step);
    status = MODEL.do_step(inst, time, snapped_time, snapped_step);
    if (status <= STATUS_WARNING)
        inst->state->time = snapped_time + snapped_step;
    else
        inst->state->mode = MODE_ERROR;
    return status;
}

/* ---------------------------------------------------------------------------------
 * Model Exchange
 * ------------------------------------------------------------------------------ */
static Status model_failed(Instance *inst, const char *function, const char *why) {
    char text[MESSAGE_CAPACITY];
    snprintf(text, sizeof text, "%s at t = %s: %s", function, py_repr(inst->state->time).text, why);
    return fmu_fail(inst, text);
}

static Status wrong_count(Instance *inst, const char *function, size_t given) {
    char text[256];
    snprintf(text, sizeof text, "%s: %u values given, %s has %u continuous states", function, (unsigned)given,
             MODEL.identifier, (unsigned)MODEL.n_states);
    return fmu_fail(inst, text);
}

Status set_states(Instance *inst, const double *x, size_t nx, const char *function) {
    const char *why;
    if (nx != MODEL.n_states) return wrong_count(inst, function, nx);
    if (MODEL.n_states > 0 && x == NULL) return null_argument(inst, function);
    why = MODEL.set_states ? MODEL.set_states(inst, x) : NULL;
    return why ? model_failed(inst, function, why) : STATUS_OK;
}

Status get_states(Instance *inst, double *x, size_t nx, const char *function) {
    size_t i;
    Status status;
    if (nx != MODEL.n_states) return wrong_count(inst, function, nx);
    if (MODEL.n_states > 0 && x == NULL) return null_argument(inst, function);
    status = before_get(inst);
    if (status != STATUS_OK) return status;
    for (i = 0; i < MODEL.n_states; i++) x[i] = fmu_values(inst)[MODEL.states[i]];
    return STATUS_OK;
}

Status get_derivatives(Instance *inst, double *dx, size_t nx, const char *function) {
    const char *why;
    if (nx != MODEL.n_states) return wrong_count(inst, function, nx);
    if (MODEL.n_states > 0 && dx == NULL) return null_argument(inst, function);
    why = MODEL.get_derivatives ? MODEL.get_derivatives(inst, dx) : NULL;
    return why ? model_failed(inst, function, why) : STATUS_OK;
}

Status get_nominals(Instance *inst, double *nominals, size_t nx, const char *function) {
    size_t i;
    if (nx != MODEL.n_states) return wrong_count(inst, function, nx);
    if (nx > 0 && nominals == NULL) return null_argument(inst, function);
    for (i = 0; i < nx; i++) nominals[i] = MODEL.nominals[i];
    return STATUS_OK;
}

Status get_event_indicators(Instance *inst, size_t ni, const char *function) {
    char text[256];
    if (ni == 0) return STATUS_OK;
    snprintf(text, sizeof text, "%s: the model has no event indicators", function);
    return fmu_fail(inst, text);
}

/* ---------------------------------------------------------------------------------
 * FMU states
 * ------------------------------------------------------------------------------ */
#define SERIAL_HEADER 16 /* magic[8], version (uint32), payload size (uint32) */

int valid_state(const void *state) {
    const StateHead *s = (const StateHead *)state;
    return s != NULL && s->magic == MODEL.state_magic && s->mode >= MODE_INSTANTIATED && s->mode <= MODE_LAST &&
           (s->grid.has_step == 0 || s->grid.has_step == 1) &&
           (MODEL.valid_data == NULL ||
            MODEL.valid_data((const char *)(s + 1) + MODEL.n_variables * sizeof(double)));
}

static Status not_a_state(Instance *inst, const char *function) {
    char text[256];
    snprintf(text, sizeof text, "%s: not an FMU state of %s", function, MODEL.identifier);
    return fmu_fail(inst, text);
}

Status state_get(Instance *inst, void **state, const char *function) {
    StateHead *copy;
    char text[256];
    if (state == NULL) return null_argument(inst, function);
    copy = (StateHead *)*state;
    if (copy == NULL) {
        copy = (StateHead *)calloc(1, state_size());
        if (copy == NULL) {
            snprintf(text, sizeof text, "%s: out of memory", function);
            return fmu_fail(inst, text);
        }
    } else if (!valid_state(copy)) {
        return not_a_state(inst, function);
    }
    memcpy(copy, inst->state, state_size());
    *state = copy;
    return STATUS_OK;
}

Status state_set(Instance *inst, const void *state, const char *function) {
    if (!valid_state(state)) return not_a_state(inst, function);
    memcpy(inst->state, state, state_size());
    return STATUS_OK;
}

Status state_free(Instance *inst, void **state, const char *function) {
    StateHead *s;
    if (state == NULL || *state == NULL) return STATUS_OK;
    s = (StateHead *)*state;
    if (!valid_state(s)) return not_a_state(inst, function);
    s->magic = 0;
    free(s);
    *state = NULL;
    return STATUS_OK;
}

Status state_serialized_size(Instance *inst, const void *state, size_t *size, const char *function) {
    if (size == NULL) return null_argument(inst, function);
    if (!valid_state(state)) return not_a_state(inst, function);
    *size = SERIAL_HEADER + state_size();
    return STATUS_OK;
}

Status state_serialize(Instance *inst, const void *state, unsigned char *bytes, size_t size, const char *function) {
    uint32_t version = MODEL.state_version, payload = (uint32_t)state_size();
    char text[256];
    if (!valid_state(state)) return not_a_state(inst, function);
    if (bytes == NULL || size < SERIAL_HEADER + state_size()) {
        snprintf(text, sizeof text, "%s: buffer too small (see the serialized state's size)", function);
        return fmu_fail(inst, text);
    }
    memcpy(bytes, MODEL.serial_magic, sizeof MODEL.serial_magic);
    memcpy(bytes + 8, &version, sizeof version);
    memcpy(bytes + 12, &payload, sizeof payload);
    memcpy(bytes + SERIAL_HEADER, state, state_size());
    return STATUS_OK;
}

Status state_deserialize(Instance *inst, const unsigned char *bytes, size_t size, void **state,
                         const char *function) {
    char text[256];
    uint32_t version, payload;
    StateHead *incoming, *target;
    if (bytes == NULL || state == NULL) return null_argument(inst, function);
    snprintf(text, sizeof text, "%s: not a serialized FMU state of this %s binary", function, MODEL.identifier);
    if (size != SERIAL_HEADER + state_size() || memcmp(bytes, MODEL.serial_magic, 8) != 0)
        return fmu_fail(inst, text);
    memcpy(&version, bytes + 8, sizeof version);
    memcpy(&payload, bytes + 12, sizeof payload);
    if (version != MODEL.state_version || payload != state_size()) return fmu_fail(inst, text);
    incoming = (StateHead *)malloc(state_size());
    if (incoming == NULL) {
        snprintf(text, sizeof text, "%s: out of memory", function);
        return fmu_fail(inst, text);
    }
    memcpy(incoming, bytes + SERIAL_HEADER, state_size());
    if (!valid_state(incoming)) {
        free(incoming);
        return fmu_fail(inst, text);
    }
    target = (StateHead *)*state;
    if (target != NULL && !valid_state(target)) {
        free(incoming);
        return not_a_state(inst, function);
    }
    if (target != NULL) {
        memcpy(target, incoming, state_size());
        free(incoming);
    } else {
        target = incoming;
    }
    *state = target;
    return STATUS_OK;
}
