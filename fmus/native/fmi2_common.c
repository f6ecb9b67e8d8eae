/*
 * The FMI 2.0 co-simulation functions of the project's native FMUs, over the model
 * that the FMU's own file defines (const Model MODEL, see fmi2_common.h).
 */

#include "fmi2_common.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const MODE_NAMES[] = {"?", "instantiated", "initialization mode", "step mode", "terminated", "error"};

static const char *const LOG_CATEGORIES[] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll",
};
#define N_LOG_CATEGORIES (sizeof LOG_CATEGORIES / sizeof LOG_CATEGORIES[0])
#define INSTANCE_MAGIC 0x464d5532u /* "FMU2" */

/* ---------------------------------------------------------------------------------
 * Python's repr() of a float (shortest round-trip digits, Python's switch to
 * exponent notation), so that messages read exactly like the Python FMUs'.
 * ------------------------------------------------------------------------------ */
Repr py_repr(double x) {
    Repr r;
    char e[40], digits[20];
    int precision, n = 0, exponent, negative, i, pos = 0;
    const char *p;
    if (isnan(x)) {
        strcpy(r.text, "nan");
        return r;
    }
    if (isinf(x)) {
        strcpy(r.text, x > 0 ? "inf" : "-inf");
        return r;
    }
    if (x == 0.0) {
        strcpy(r.text, signbit(x) ? "-0.0" : "0.0");
        return r;
    }
    for (precision = 1; precision < 17; precision++) {
        snprintf(e, sizeof e, "%.*e", precision - 1, x);
        if (strtod(e, NULL) == x) break;
    }
    snprintf(e, sizeof e, "%.*e", precision - 1, x);
    /* e = [-]d[<point>ddd]e(+|-)XX; the decimal point depends on the locale */
    negative = e[0] == '-';
    for (p = e + negative; *p && *p != 'e' && *p != 'E'; p++)
        if (*p >= '0' && *p <= '9' && n < (int)sizeof digits - 1) digits[n++] = *p;
    digits[n] = '\0';
    exponent = *p ? (int)strtol(p + 1, NULL, 10) : 0;
    while (n > 1 && digits[n - 1] == '0') digits[--n] = '\0';
    if (negative) r.text[pos++] = '-';
    if (exponent >= -4 && exponent < 16) {
        if (exponent < 0) {
            r.text[pos++] = '0';
            r.text[pos++] = '.';
            for (i = 0; i < -exponent - 1; i++) r.text[pos++] = '0';
            for (i = 0; i < n; i++) r.text[pos++] = digits[i];
        } else {
            for (i = 0; i <= exponent; i++) r.text[pos++] = i < n ? digits[i] : '0';
            r.text[pos++] = '.';
            if (n > exponent + 1)
                for (i = exponent + 1; i < n; i++) r.text[pos++] = digits[i];
            else
                r.text[pos++] = '0';
        }
        r.text[pos] = '\0';
    } else {
        r.text[pos++] = digits[0];
        if (n > 1) {
            r.text[pos++] = '.';
            for (i = 1; i < n; i++) r.text[pos++] = digits[i];
        }
        snprintf(r.text + pos, sizeof r.text - (size_t)pos, "e%c%02d", exponent < 0 ? '-' : '+',
                 exponent < 0 ? -exponent : exponent);
    }
    return r;
}

/* CPython's float.__round__ without ndigits: to the nearest integer, ties to even. */
double py_round(double x) {
    double r = round(x);
    if (fabs(x - r) == 0.5) r = 2.0 * round(x / 2.0);
    return r;
}

/* ---------------------------------------------------------------------------------
 * Communication points as t0 + k h: CommunicationGrid of fmus/support.py.  A step
 * within 1e-12 of a 12-digit decimal is taken as that decimal (h0, from the first
 * step), a step within 1e-9 of h0 as h0, a time within 1e-9 s of t0 + k h0 as that
 * grid point; anything else is used as given.
 * ------------------------------------------------------------------------------ */
#define GRID_TOLERANCE 1e-9

void grid_snap(Grid *g, double *time, double *step) {
    double h0, quotient, k, point;
    if (!g->has_step) {
        char text[40];
        double decimal;
        snprintf(text, sizeof text, "%.12g", *step);
        decimal = strtod(text, NULL);
        h0 = fabs(decimal - *step) <= 1e-12 * fabs(*step) ? decimal : *step;
        /* Python takes no grid from a step that is not in (0, inf); neither does this. */
        if (!(isfinite(h0) && h0 > 0.0)) return;
        g->step = h0;
        g->has_step = 1;
    }
    h0 = g->step;
    if (fabs(*step - h0) <= 1e-9 * h0) *step = h0;
    quotient = (*time - g->start) / h0;
    if (!isfinite(quotient)) return; /* Python: round() raises; the time is used as given */
    k = py_round(quotient);
    point = g->start + k * h0;
    if (fabs(*time - point) <= GRID_TOLERANCE) *time = point;
}

/* ---------------------------------------------------------------------------------
 * Logging
 * ------------------------------------------------------------------------------ */
/* The logger gets a printf format: double every '%' of the ready-made message. */
static void log_message(const Instance *inst, fmi2Status status, const char *category, const char *message) {
    char escaped[2 * (MESSAGE_CAPACITY + 256)];
    size_t i, n = 0;
    if (inst == NULL || inst->logger == NULL) return;
    for (i = 0; message[i] && n + 2 < sizeof escaped; i++) {
        if (message[i] == '%') escaped[n++] = '%';
        escaped[n++] = message[i];
    }
    escaped[n] = '\0';
    inst->logger(inst->environment, inst->instance_name, status, category, escaped);
}

/* Errors and warnings are always logged, as "<instance>: <message>" (like the
 * Python slaves). */
fmi2Status fmu_fail(Instance *inst, const char *message) {
    char text[MESSAGE_CAPACITY + 256];
    snprintf(text, sizeof text, "%s: %s", inst->instance_name, message);
    log_message(inst, fmi2Error, "logStatusError", text);
    return fmi2Error;
}

void fmu_warn(Instance *inst, const char *message) {
    char text[MESSAGE_CAPACITY + 256];
    snprintf(text, sizeof text, "%s: %s", inst->instance_name, message);
    log_message(inst, fmi2Warning, "logStatusWarning", text);
}

static fmi2Status fail_in_mode(Instance *inst, const char *function) {
    char text[256];
    snprintf(text, sizeof text, "%s must not be called in %s", function, MODE_NAMES[inst->state->mode]);
    return fmu_fail(inst, text);
}

/* ---------------------------------------------------------------------------------
 * The instance and its state block: head, values, model data.
 * ------------------------------------------------------------------------------ */
static size_t state_size(void) { return sizeof(StateHead) + MODEL.n_variables * sizeof(double) + MODEL.data_size; }

static void reset_state(Instance *inst) {
    memset(inst->state, 0, state_size());
    inst->state->magic = MODEL.state_magic;
    inst->state->mode = MODE_INSTANTIATED;
    memcpy(fmu_values(inst), MODEL.starts, MODEL.n_variables * sizeof(double));
}

static Instance *checked(fmi2Component c) {
    Instance *inst = (Instance *)c;
    return (inst != NULL && inst->magic == INSTANCE_MAGIC) ? inst : NULL;
}

#define INSTANCE_OR_ERROR(c)                 \
    Instance *inst = checked(c);             \
    if (inst == NULL) return fmi2Error

/* ---------------------------------------------------------------------------------
 * FMI 2.0: common functions
 * ------------------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    unsigned mask = 0;
    size_t i, j;
    char text[256];
    INSTANCE_OR_ERROR(c);
    if (nCategories > 0 && categories == NULL) return fmu_fail(inst, "fmi2SetDebugLogging: NULL argument");
    for (i = 0; i < nCategories; i++) {
        for (j = 0; j < N_LOG_CATEGORIES; j++)
            if (categories[i] && strcmp(categories[i], LOG_CATEGORIES[j]) == 0) break;
        if (j == N_LOG_CATEGORIES) {
            snprintf(text, sizeof text, "unknown log category %.100s", categories[i] ? categories[i] : "(null)");
            return fmu_fail(inst, text);
        }
        mask |= 1u << j;
    }
    inst->logging_on = loggingOn ? 1 : 0;
    inst->categories = nCategories ? mask : (1u << N_LOG_CATEGORIES) - 1u;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance probe, *inst;
    char text[256];
    const char *name = instanceName ? instanceName : "";
    (void)fmuResourceLocation;
    (void)visible;
    memset(&probe, 0, sizeof probe);
    probe.instance_name = (char *)name;
    if (functions != NULL) {
        probe.logger = functions->logger;
        probe.environment = functions->componentEnvironment;
    }
    if (fmuType != fmi2CoSimulation) {
        snprintf(text, sizeof text, "%s is a co-simulation FMU only", MODEL.identifier);
        fmu_fail(&probe, text);
        return NULL;
    }
    if (MODEL.guid[0] != '\0' && (fmuGUID == NULL || strcmp(fmuGUID, MODEL.guid) != 0)) {
        snprintf(text, sizeof text, "wrong GUID: this binary belongs to %s %s", MODEL.identifier, MODEL.guid);
        fmu_fail(&probe, text);
        return NULL;
    }
    inst = (Instance *)calloc(1, sizeof *inst);
    if (inst != NULL) inst->state = (StateHead *)calloc(1, state_size());
    if (inst != NULL) inst->instance_name = (char *)malloc(strlen(name) + 1);
    if (inst == NULL || inst->state == NULL || inst->instance_name == NULL) {
        if (inst != NULL) {
            free(inst->state);
            free(inst);
        }
        fmu_fail(&probe, "out of memory");
        return NULL;
    }
    strcpy(inst->instance_name, name);
    inst->magic = INSTANCE_MAGIC;
    inst->logger = probe.logger;
    inst->environment = probe.environment;
    inst->logging_on = loggingOn ? 1 : 0;
    inst->categories = (1u << N_LOG_CATEGORIES) - 1u;
    reset_state(inst);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = checked(c);
    if (inst == NULL) return;
    inst->magic = 0;
    free(inst->state);
    free(inst->instance_name);
    free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    INSTANCE_OR_ERROR(c);
    (void)toleranceDefined; /* tolerances, if any, are parameters of the model */
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (inst->state->mode != MODE_INSTANTIATED) return fail_in_mode(inst, "fmi2SetupExperiment");
    inst->state->time = startTime;
    inst->state->grid.start = startTime;
    inst->state->grid.has_step = 0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    INSTANCE_OR_ERROR(c);
    if (inst->state->mode != MODE_INSTANTIATED) return fail_in_mode(inst, "fmi2EnterInitializationMode");
    inst->state->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    fmi2Status status;
    INSTANCE_OR_ERROR(c);
    if (inst->state->mode != MODE_INITIALIZATION) return fail_in_mode(inst, "fmi2ExitInitializationMode");
    status = MODEL.exit_initialization(inst);
    if (status == fmi2OK || status == fmi2Warning) inst->state->mode = MODE_STEP;
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    INSTANCE_OR_ERROR(c);
    if (inst->state->mode != MODE_INITIALIZATION && inst->state->mode != MODE_STEP &&
        inst->state->mode != MODE_ERROR)
        return fail_in_mode(inst, "fmi2Terminate");
    inst->state->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    INSTANCE_OR_ERROR(c);
    reset_state(inst);
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------
 * Getting and setting values
 * ------------------------------------------------------------------------------ */
static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean"};

static fmi2Status unknown_reference(Instance *inst, fmi2ValueReference vr, const char *type) {
    char text[128];
    snprintf(text, sizeof text, "no %s variable with value reference %u", type, (unsigned)vr);
    return fmu_fail(inst, text);
}

/* Checks common to every getter; fmi2OK if vr[] all name variables of this type. */
static fmi2Status check_references(Instance *inst, const fmi2ValueReference vr[], size_t nvr, const void *value,
                                   VariableType type, const char *function) {
    char text[128];
    size_t i;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        snprintf(text, sizeof text, "%s: NULL argument", function);
        return fmu_fail(inst, text);
    }
    for (i = 0; i < nvr; i++)
        if (vr[i] >= MODEL.n_variables || MODEL.types[vr[i]] != type)
            return unknown_reference(inst, vr[i], TYPE_NAMES[type]);
    return fmi2OK;
}

static fmi2Status get_values(Instance *inst, const fmi2ValueReference vr[], size_t nvr, void *value,
                             VariableType type, const char *function) {
    const double *values = fmu_values(inst);
    fmi2Status status = check_references(inst, vr, nvr, value, type, function);
    size_t i;
    if (status != fmi2OK) return status;
    for (i = 0; i < nvr; i++) {
        double v = values[vr[i]];
        if (type == TYPE_REAL)
            ((fmi2Real *)value)[i] = v;
        else if (type == TYPE_INTEGER)
            ((fmi2Integer *)value)[i] = (fmi2Integer)v;
        else
            ((fmi2Boolean *)value)[i] = v != 0.0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    INSTANCE_OR_ERROR(c);
    if ((inst->state->mode == MODE_INSTANTIATED || inst->state->mode == MODE_INITIALIZATION) &&
        MODEL.preview != NULL) {
        fmi2Status status = MODEL.preview(inst);
        if (status != fmi2OK) return status;
    }
    return get_values(inst, vr, nvr, value, TYPE_REAL, "fmi2GetReal");
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    INSTANCE_OR_ERROR(c);
    return get_values(inst, vr, nvr, value, TYPE_INTEGER, "fmi2GetInteger");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    INSTANCE_OR_ERROR(c);
    return get_values(inst, vr, nvr, value, TYPE_BOOLEAN, "fmi2GetBoolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    INSTANCE_OR_ERROR(c);
    (void)value;
    if (nvr == 0) return fmi2OK;
    return unknown_reference(inst, vr ? vr[0] : 0, "String");
}

/* Store value[i] (as a double) after the checks of causality, variability and mode;
 * a tunable parameter set in step mode goes through the model's retune hook. */
static fmi2Status set_values(Instance *inst, const fmi2ValueReference vr[], size_t nvr, const void *value,
                             VariableType type, const char *function) {
    char text[256];
    double *values = fmu_values(inst);
    size_t i;
    int mode = (int)inst->state->mode;
    fmi2Status status = check_references(inst, vr, nvr, value, type, function);
    if (status != fmi2OK) return status;
    if (mode != MODE_INSTANTIATED && mode != MODE_INITIALIZATION && mode != MODE_STEP)
        return fail_in_mode(inst, function);
    for (i = 0; i < nvr; i++) {
        VariableKind kind = (VariableKind)MODEL.kinds[vr[i]];
        const char *name = MODEL.names[vr[i]];
        double old = values[vr[i]];
        if (kind == KIND_OUTPUT || kind == KIND_CALCULATED) {
            snprintf(text, sizeof text, "%s is %s; it cannot be set", name,
                     kind == KIND_OUTPUT ? "an output" : "a calculated parameter");
            return fmu_fail(inst, text);
        }
        if (kind == KIND_FIXED && mode == MODE_STEP) {
            snprintf(text, sizeof text, "%s is a fixed parameter: it can only be set before initialization ends", name);
            return fmu_fail(inst, text);
        }
        if (type == TYPE_REAL)
            values[vr[i]] = ((const fmi2Real *)value)[i];
        else if (type == TYPE_INTEGER)
            values[vr[i]] = (double)((const fmi2Integer *)value)[i];
        else
            values[vr[i]] = ((const fmi2Boolean *)value)[i] ? 1.0 : 0.0;
        if (kind == KIND_TUNABLE && mode == MODE_STEP && MODEL.retune != NULL) {
            status = MODEL.retune(inst, vr[i], old);
            if (status != fmi2OK) return status;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    INSTANCE_OR_ERROR(c);
    return set_values(inst, vr, nvr, value, TYPE_REAL, "fmi2SetReal");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    INSTANCE_OR_ERROR(c);
    return set_values(inst, vr, nvr, value, TYPE_INTEGER, "fmi2SetInteger");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    INSTANCE_OR_ERROR(c);
    return set_values(inst, vr, nvr, value, TYPE_BOOLEAN, "fmi2SetBoolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    INSTANCE_OR_ERROR(c);
    (void)value;
    if (nvr == 0) return fmi2OK;
    return unknown_reference(inst, vr ? vr[0] : 0, "String");
}

/* ---------------------------------------------------------------------------------
 * FMU state: a heap copy of the state block; serialized as a header and its bytes.
 * ------------------------------------------------------------------------------ */
#define SERIAL_HEADER 16 /* magic[8], version (uint32), payload size (uint32) */

static int valid_state(const StateHead *s) {
    return s != NULL && s->magic == MODEL.state_magic && s->mode >= MODE_INSTANTIATED && s->mode <= MODE_ERROR &&
           (s->grid.has_step == 0 || s->grid.has_step == 1) &&
           (MODEL.valid_data == NULL ||
            MODEL.valid_data((const char *)(s + 1) + MODEL.n_variables * sizeof(double)));
}

static fmi2Status not_a_state(Instance *inst, const char *function) {
    char text[256];
    snprintf(text, sizeof text, "%s: not an FMU state of %s", function, MODEL.identifier);
    return fmu_fail(inst, text);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    StateHead *copy;
    INSTANCE_OR_ERROR(c);
    if (FMUstate == NULL) return fmu_fail(inst, "fmi2GetFMUstate: NULL argument");
    if (inst->state->mode == MODE_ERROR) return fail_in_mode(inst, "fmi2GetFMUstate");
    copy = (StateHead *)*FMUstate;
    if (copy == NULL) {
        copy = (StateHead *)calloc(1, state_size());
        if (copy == NULL) return fmu_fail(inst, "fmi2GetFMUstate: out of memory");
    } else if (!valid_state(copy)) {
        return not_a_state(inst, "fmi2GetFMUstate");
    }
    memcpy(copy, inst->state, state_size());
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    INSTANCE_OR_ERROR(c);
    if (!valid_state((const StateHead *)FMUstate)) return not_a_state(inst, "fmi2SetFMUstate");
    memcpy(inst->state, FMUstate, state_size());
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    StateHead *s;
    INSTANCE_OR_ERROR(c);
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    s = (StateHead *)*FMUstate;
    if (!valid_state(s)) return not_a_state(inst, "fmi2FreeFMUstate");
    s->magic = 0;
    free(s);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    INSTANCE_OR_ERROR(c);
    if (size == NULL) return fmu_fail(inst, "fmi2SerializedFMUstateSize: NULL argument");
    if (!valid_state((const StateHead *)FMUstate)) return not_a_state(inst, "fmi2SerializedFMUstateSize");
    *size = SERIAL_HEADER + state_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    uint32_t version = MODEL.state_version, payload = (uint32_t)state_size();
    INSTANCE_OR_ERROR(c);
    if (!valid_state((const StateHead *)FMUstate)) return not_a_state(inst, "fmi2SerializeFMUstate");
    if (serializedState == NULL || size < SERIAL_HEADER + state_size())
        return fmu_fail(inst, "fmi2SerializeFMUstate: buffer too small (see fmi2SerializedFMUstateSize)");
    memcpy(serializedState, MODEL.serial_magic, sizeof MODEL.serial_magic);
    memcpy(serializedState + 8, &version, sizeof version);
    memcpy(serializedState + 12, &payload, sizeof payload);
    memcpy(serializedState + SERIAL_HEADER, FMUstate, state_size());
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    char text[256];
    uint32_t version, payload;
    StateHead *incoming, *target;
    INSTANCE_OR_ERROR(c);
    if (serializedState == NULL || FMUstate == NULL) return fmu_fail(inst, "fmi2DeSerializeFMUstate: NULL argument");
    snprintf(text, sizeof text, "fmi2DeSerializeFMUstate: not a serialized FMU state of this %s binary",
             MODEL.identifier);
    if (size != SERIAL_HEADER + state_size() || memcmp(serializedState, MODEL.serial_magic, 8) != 0)
        return fmu_fail(inst, text);
    memcpy(&version, serializedState + 8, sizeof version);
    memcpy(&payload, serializedState + 12, sizeof payload);
    if (version != MODEL.state_version || payload != state_size()) return fmu_fail(inst, text);
    incoming = (StateHead *)malloc(state_size());
    if (incoming == NULL) return fmu_fail(inst, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(incoming, serializedState + SERIAL_HEADER, state_size());
    if (!valid_state(incoming)) {
        free(incoming);
        return fmu_fail(inst, text);
    }
    target = (StateHead *)*FMUstate;
    if (target != NULL && !valid_state(target)) {
        free(incoming);
        return not_a_state(inst, "fmi2DeSerializeFMUstate");
    }
    if (target != NULL) {
        memcpy(target, incoming, state_size());
        free(incoming);
    } else {
        target = incoming;
    }
    *FMUstate = target;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    INSTANCE_OR_ERROR(c);
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return fmu_fail(inst, "fmi2GetDirectionalDerivative is not provided");
}

/* ---------------------------------------------------------------------------------
 * FMI 2.0: co-simulation
 * ------------------------------------------------------------------------------ */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    INSTANCE_OR_ERROR(c);
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fmu_fail(inst, "fmi2SetRealInputDerivatives: inputs cannot be interpolated");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    INSTANCE_OR_ERROR(c);
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fmu_fail(inst, "fmi2GetRealOutputDerivatives: no output derivatives are provided");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    double time = currentCommunicationPoint, step = communicationStepSize;
    fmi2Status status;
    INSTANCE_OR_ERROR(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst->state->mode != MODE_STEP) return fail_in_mode(inst, "fmi2DoStep");
    grid_snap(&inst->state->grid, &time, &step);
    status = MODEL.do_step(inst, currentCommunicationPoint, time, step);
    if (status == fmi2OK || status == fmi2Warning)
        inst->state->time = time + step;
    else
        inst->state->mode = MODE_ERROR;
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    INSTANCE_OR_ERROR(c);
    return fmu_fail(inst, "fmi2CancelStep: fmi2DoStep never returns fmi2Pending");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    INSTANCE_OR_ERROR(c);
    (void)s;
    (void)value;
    return fmi2Discard; /* no asynchronous steps: no status to report */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE_OR_ERROR(c);
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = inst->state->time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    INSTANCE_OR_ERROR(c);
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE_OR_ERROR(c);
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False; /* the models never ask to end the simulation */
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    INSTANCE_OR_ERROR(c);
    (void)s;
    (void)value;
    return fmi2Discard;
}
