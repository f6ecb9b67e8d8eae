/*
 * FMI 2.0 glue of the native FMUs: every function of fmi2Functions.h mapped onto the
 * neutral core (model.h, instance.c).  FMI2_CALLS below is the one table of the modes
 * each call is allowed in (FMI 2.0.4, sections 3.2.3 and 4.2.4: the state machines of
 * Model Exchange and co-simulation); every function checks it before anything else,
 * and a call in a mode the table forbids returns fmi2Error with one log line,
 * "<function> must not be called in <mode>", and leaves the mode as it was.
 * tests/fmu/test_native_modes.py drives every call in every mode against this table.
 */

#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#define FMU_GLUE
#include "model.h"

/* X(call, modes it is allowed in, interfaces it belongs to).  The error mode (after fmi2Error) allows what the
 * standard keeps for it: reading values for debugging, restoring a stored FMU state,
 * reset and free. */
#define FMI2_CALLS(X)                                                     \
    X(SetDebugLogging, ANY, ME | CS)                                    \
    X(FreeInstance, ANY, ME | CS)                                       \
    X(SetupExperiment, INS, ME | CS)                                    \
    X(EnterInitializationMode, INS, ME | CS)                            \
    X(ExitInitializationMode, INI, ME | CS)                             \
    X(Terminate, EVT | CTS | STP, ME | CS)                              \
    X(Reset, ANY, ME | CS)                                              \
    X(GetReal, INI | EVT | CTS | STP | TRM | ERR, ME | CS)              \
    X(GetInteger, INI | EVT | CTS | STP | TRM | ERR, ME | CS)           \
    X(GetBoolean, INI | EVT | CTS | STP | TRM | ERR, ME | CS)           \
    X(GetString, INI | EVT | CTS | STP | TRM | ERR, ME | CS)            \
    X(SetReal, INS | INI | EVT | CTS | STP, ME | CS)                    \
    X(SetInteger, INS | INI | EVT | STP, ME | CS)                       \
    X(SetBoolean, INS | INI | EVT | STP, ME | CS)                       \
    X(SetString, INS | INI | EVT | STP, ME | CS)                        \
    X(GetFMUstate, INS | INI | EVT | CTS | STP | TRM, ME | CS)          \
    X(SetFMUstate, ANY, ME | CS)                                        \
    X(FreeFMUstate, ANY, ME | CS)                                       \
    X(SerializedFMUstateSize, ANY, ME | CS)                             \
    X(SerializeFMUstate, ANY, ME | CS)                                  \
    X(DeSerializeFMUstate, ANY, ME | CS)                                \
    X(GetDirectionalDerivative, INI | EVT | CTS | STP | TRM, ME | CS)   \
    X(EnterEventMode, EVT | CTS, ME)                                    \
    X(NewDiscreteStates, EVT, ME)                                       \
    X(EnterContinuousTimeMode, EVT, ME)                                 \
    X(CompletedIntegratorStep, CTS, ME)                                 \
    X(SetTime, EVT | CTS, ME)                                           \
    X(SetContinuousStates, CTS, ME)                                     \
    X(GetDerivatives, EVT | CTS | TRM, ME)                              \
    X(GetEventIndicators, INI | EVT | CTS | TRM, ME)                    \
    X(GetContinuousStates, INI | EVT | CTS | TRM, ME)                   \
    X(GetNominalsOfContinuousStates, INS | EVT | CTS | TRM, ME)         \
    X(SetRealInputDerivatives, INS | INI | STP, CS)                     \
    X(GetRealOutputDerivatives, STP | TRM, CS)                          \
    X(DoStep, STP, CS)                                                  \
    X(CancelStep, NONE, CS)                                             \
    X(GetStatus, STP | TRM, CS)                                         \
    X(GetRealStatus, STP | TRM, CS)                                     \
    X(GetIntegerStatus, STP | TRM, CS)                                  \
    X(GetBooleanStatus, STP | TRM, CS)                                  \
    X(GetStringStatus, STP | TRM, CS)                                   

CALL_TABLE(FMI2_CALLS);

/* Every function with an instance starts with BEGIN: model.h's BEGIN_CALL checks the table. */
#define BEGIN(name) BEGIN_CALL(fmi2, c, name)

/* The logger gets a printf format: double every '%' of the ready-made message. */
static void fmi2_sink(const Instance *inst, Status status, const char *category, const char *message) {
    char escaped[2 * (MESSAGE_CAPACITY + 256)];
    size_t i, n = 0;
    fmi2CallbackLogger logger = (fmi2CallbackLogger)inst->host_logger;
    if (logger == NULL) return;
    for (i = 0; message[i] && n + 2 < sizeof escaped; i++) {
        if (message[i] == '%') escaped[n++] = '%';
        escaped[n++] = message[i];
    }
    escaped[n] = '\0';
    logger(inst->environment, inst->instance_name, (fmi2Status)status, category, escaped);
}

/* ---------------------------------------------------------------------------------
 * Common functions
 * ------------------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN(SetDebugLogging);
    return (fmi2Status)instance_set_categories(inst, loggingOn, nCategories, categories, "fmi2SetDebugLogging");
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance probe;
    char text[256];
    (void)fmuResourceLocation;
    (void)visible;
    memset(&probe, 0, sizeof probe);
    probe.instance_name = (char *)(instanceName ? instanceName : "");
    probe.sink = fmi2_sink;
    probe.logging_on = loggingOn ? 1 : 0;
    if (functions != NULL) {
        probe.host_logger = (void (*)(void))functions->logger;
        probe.environment = functions->componentEnvironment;
    }
    if (fmuType != fmi2CoSimulation && !(fmuType == fmi2ModelExchange && MODEL.n_states > 0)) {
        snprintf(text, sizeof text, "%s is a co-simulation FMU only", MODEL.identifier);
        fmu_fail(&probe, text);
        return NULL;
    }
    if (MODEL.guid[0] != '\0' && (fmuGUID == NULL || strcmp(fmuGUID, MODEL.guid) != 0)) {
        snprintf(text, sizeof text, "wrong GUID: this binary belongs to %s %s", MODEL.identifier, MODEL.guid);
        fmu_fail(&probe, text);
        return NULL;
    }
    return instance_new(&probe, fmuType == fmi2ModelExchange ? INTERFACE_MODEL_EXCHANGE : INTERFACE_COSIMULATION);
}

void fmi2FreeInstance(fmi2Component c) { instance_free(instance_checked(c)); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN(SetupExperiment);
    (void)toleranceDefined; /* tolerances, if any, are parameters of the model */
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    return (fmi2Status)start_experiment(inst, startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN(EnterInitializationMode);
    inst->state->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

MODE_CALLS(fmi2, fmi2Component, c)

/* ---------------------------------------------------------------------------------
 * Getting and setting values
 * ------------------------------------------------------------------------------ */
#define GETTER(name, ctype, vtype, type_name, convert)                                                \
    fmi2Status fmi2##name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, ctype value[]) { \
        Status status;                                                                                \
        size_t i;                                                                                     \
        const double *values;                                                                         \
        BEGIN(name);                                                                                  \
        status = before_get(inst);                                                                    \
        if (status == STATUS_OK)                                                                      \
            status = check_references(inst, vr, nvr, value, vtype, type_name, "fmi2" #name);          \
        if (status != STATUS_OK) return (fmi2Status)status;                                           \
        values = fmu_values(inst);                                                                    \
        for (i = 0; i < nvr; i++) value[i] = convert(values[vr[i]]);                                  \
        return fmi2OK;                                                                                \
    }

#define SETTER(name, ctype, vtype, type_name, convert)                                                      \
    fmi2Status fmi2##name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const ctype value[]) { \
        Status status;                                                                                      \
        size_t i;                                                                                           \
        BEGIN(name);                                                                                        \
        status = check_references(inst, vr, nvr, value, vtype, type_name, "fmi2" #name);                    \
        for (i = 0; status == STATUS_OK && i < nvr; i++) status = set_value(inst, vr[i], convert(value[i])); \
        return (fmi2Status)status;                                                                          \
    }

#define AS_REAL(v) (v)
#define AS_INTEGER(v) ((fmi2Integer)(v))
#define AS_BOOLEAN(v) ((v) != 0.0 ? fmi2True : fmi2False)
#define FROM_INTEGER(v) ((double)(v))
#define FROM_BOOLEAN(v) ((v) ? 1.0 : 0.0)

GETTER(GetReal, fmi2Real, TYPE_REAL, "Real", AS_REAL)
GETTER(GetInteger, fmi2Integer, TYPE_INTEGER, "Integer", AS_INTEGER)
GETTER(GetBoolean, fmi2Boolean, TYPE_BOOLEAN, "Boolean", AS_BOOLEAN)
SETTER(SetReal, fmi2Real, TYPE_REAL, "Real", AS_REAL)
SETTER(SetInteger, fmi2Integer, TYPE_INTEGER, "Integer", FROM_INTEGER)
SETTER(SetBoolean, fmi2Boolean, TYPE_BOOLEAN, "Boolean", FROM_BOOLEAN)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    BEGIN(GetString);
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)unknown_reference(inst, vr ? vr[0] : 0, "String");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    BEGIN(SetString);
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)unknown_reference(inst, vr ? vr[0] : 0, "String");
}

/* ---------------------------------------------------------------------------------
 * FMU states
 * ------------------------------------------------------------------------------ */
FMU_STATE_CALLS(fmi2, fmi2Component, c, fmi2FMUstate, GetFMUstate, SetFMUstate, FreeFMUstate, SerializedFMUstateSize,
                SerializeFMUstate, DeSerializeFMUstate)

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    BEGIN(GetDirectionalDerivative);
    (void)vUnknown_ref;
    (void)vKnown_ref;
    (void)dvKnown;
    (void)dvUnknown;
    if (nUnknown == 0 || nKnown == 0) return fmi2OK; /* nothing asked */
    return (fmi2Status)fmu_fail(inst, "fmi2GetDirectionalDerivative is not provided");
}

/* ---------------------------------------------------------------------------------
 * Model Exchange (a model with continuous states; no event indicators, no events)
 * ------------------------------------------------------------------------------ */
MODEL_EXCHANGE_CALLS(fmi2, fmi2Component, c, fmi2Real)

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    BEGIN(NewDiscreteStates);
    if (eventInfo == NULL) return (fmi2Status)null_argument(inst, "fmi2NewDiscreteStates");
    memset(eventInfo, 0, sizeof *eventInfo); /* no events, no time events, nothing changed */
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    BEGIN(GetDerivatives);
    return (fmi2Status)get_derivatives(inst, derivatives, nx, "fmi2GetDerivatives");
}

/* ---------------------------------------------------------------------------------
 * Co-simulation
 * ------------------------------------------------------------------------------ */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    BEGIN(SetRealInputDerivatives);
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)fmu_fail(inst, "fmi2SetRealInputDerivatives: inputs cannot be interpolated");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    BEGIN(GetRealOutputDerivatives);
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)fmu_fail(inst, "fmi2GetRealOutputDerivatives: no output derivatives are provided");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    BEGIN(DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)do_step(inst, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    BEGIN(CancelStep);
    return fmi2Error; /* (never reached: the table allows no mode) */
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN(GetStatus);
    (void)s;
    (void)value;
    return fmi2Discard; /* no asynchronous steps: no status to report */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN(GetRealStatus);
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = inst->state->time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    BEGIN(GetIntegerStatus);
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN(GetBooleanStatus);
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False; /* the models never ask to end the simulation */
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    BEGIN(GetStringStatus);
    (void)s;
    (void)value;
    return fmi2Discard;
}
