/*
 * FMI 3.0 glue of the native FMUs: fmi3Functions.h over the neutral core (model.h),
 * for co-simulation (no event mode, no early return) and, for a model with continuous
 * states, Model Exchange (no event indicators).  FMI3_CALLS is the one table of the
 * modes each call is allowed in (FMI 3.0 sections 3.2, 4.2), checked first by every
 * call: a forbidden call returns fmi3Error with one log line and leaves the mode as it
 * was.  Features not offered (clocks, configuration, scheduled execution, adjoints,
 * dependencies) are allowed in no mode.  Value references are those of FMI 2.0; the
 * independent variable `time` has the next one (see fmus/toolkit/native_description.py).
 */

#include <stdio.h>
#include <string.h>

#include "fmi3Functions.h"
#define FMU_GLUE
#include "model.h"

#define GET (INS | INI | EVT | CTS | STP | TRM | ERR)
#define SET_CONTINUOUS (INS | INI | EVT | CTS | STP)
#define SET_DISCRETE (INS | INI | EVT | STP)

/* X(call, modes it is allowed in, interfaces it belongs to).  The error mode (after
 * fmi3Error) allows what FMI 3.0 section 2.2.3 keeps for it: reading values (for
 * debugging), restoring a stored FMU state, reset and free. */
#define FMI3_CALLS(X)                                                      \
    X(SetDebugLogging, ANY, ME | CS)                                       \
    X(FreeInstance, ANY, ME | CS)                                          \
    X(EnterInitializationMode, INS, ME | CS)                               \
    X(ExitInitializationMode, INI, ME | CS)                                \
    X(EnterEventMode, CTS, ME)                                             \
    X(Terminate, EVT | CTS | STP, ME | CS)                                 \
    X(Reset, ANY, ME | CS)                                                 \
    X(GetFloat32, GET, ME | CS)                                            \
    X(GetFloat64, GET, ME | CS)                                            \
    X(GetInt8, GET, ME | CS)                                               \
    X(GetUInt8, GET, ME | CS)                                              \
    X(GetInt16, GET, ME | CS)                                              \
    X(GetUInt16, GET, ME | CS)                                             \
    X(GetInt32, GET, ME | CS)                                              \
    X(GetUInt32, GET, ME | CS)                                             \
    X(GetInt64, GET, ME | CS)                                              \
    X(GetUInt64, GET, ME | CS)                                             \
    X(GetBoolean, GET, ME | CS)                                            \
    X(GetString, GET, ME | CS)                                             \
    X(GetBinary, GET, ME | CS)                                             \
    X(GetClock, NONE, ME | CS)                                             \
    X(SetFloat32, SET_CONTINUOUS, ME | CS)                                 \
    X(SetFloat64, SET_CONTINUOUS, ME | CS)                                 \
    X(SetInt8, SET_DISCRETE, ME | CS)                                      \
    X(SetUInt8, SET_DISCRETE, ME | CS)                                     \
    X(SetInt16, SET_DISCRETE, ME | CS)                                     \
    X(SetUInt16, SET_DISCRETE, ME | CS)                                    \
    X(SetInt32, SET_DISCRETE, ME | CS)                                     \
    X(SetUInt32, SET_DISCRETE, ME | CS)                                    \
    X(SetInt64, SET_DISCRETE, ME | CS)                                     \
    X(SetUInt64, SET_DISCRETE, ME | CS)                                    \
    X(SetBoolean, SET_DISCRETE, ME | CS)                                   \
    X(SetString, SET_DISCRETE, ME | CS)                                    \
    X(SetBinary, SET_DISCRETE, ME | CS)                                    \
    X(SetClock, NONE, ME | CS)                                             \
    X(GetNumberOfVariableDependencies, NONE, ME | CS)                      \
    X(GetVariableDependencies, NONE, ME | CS)                              \
    X(GetFMUState, INS | INI | EVT | CTS | STP | TRM, ME | CS)             \
    X(SetFMUState, ANY, ME | CS)                                           \
    X(FreeFMUState, ANY, ME | CS)                                          \
    X(SerializedFMUStateSize, ANY, ME | CS)                                \
    X(SerializeFMUState, ANY, ME | CS)                                     \
    X(DeserializeFMUState, ANY, ME | CS)                                   \
    X(GetDirectionalDerivative, INI | EVT | CTS | STP | TRM, ME | CS)      \
    X(GetAdjointDerivative, NONE, ME | CS)                                 \
    X(EnterConfigurationMode, NONE, ME | CS)                               \
    X(ExitConfigurationMode, NONE, ME | CS)                                \
    X(GetIntervalDecimal, NONE, ME | CS)                                   \
    X(GetIntervalFraction, NONE, ME | CS)                                  \
    X(GetShiftDecimal, NONE, ME | CS)                                      \
    X(GetShiftFraction, NONE, ME | CS)                                     \
    X(SetIntervalDecimal, NONE, ME | CS)                                   \
    X(SetIntervalFraction, NONE, ME | CS)                                  \
    X(SetShiftDecimal, NONE, ME | CS)                                      \
    X(SetShiftFraction, NONE, ME | CS)                                     \
    X(EvaluateDiscreteStates, NONE, ME | CS)                               \
    X(UpdateDiscreteStates, EVT, ME)                                       \
    X(EnterContinuousTimeMode, EVT, ME)                                    \
    X(CompletedIntegratorStep, CTS, ME)                                    \
    X(SetTime, EVT | CTS, ME)                                              \
    X(SetContinuousStates, CTS, ME)                                        \
    X(GetContinuousStateDerivatives, INI | EVT | CTS | TRM, ME)            \
    X(GetEventIndicators, INI | EVT | CTS | TRM, ME)                       \
    X(GetContinuousStates, INI | EVT | CTS | TRM, ME)                      \
    X(GetNominalsOfContinuousStates, INI | EVT | CTS | TRM, ME)            \
    X(GetNumberOfEventIndicators, ANY, ME)                                 \
    X(GetNumberOfContinuousStates, ANY, ME)                                \
    X(EnterStepMode, EVT, CS)                                              \
    X(GetOutputDerivatives, STP | TRM, CS)                                 \
    X(DoStep, STP, CS)                                                     \
    X(ActivateModelPartition, NONE, ME | CS)

CALL_TABLE(FMI3_CALLS);

/* Every function with an instance starts with BEGIN: model.h's BEGIN_CALL checks the table. */
#define BEGIN(name) BEGIN_CALL(fmi3, instance, name)

static void fmi3_sink(const Instance *inst, Status status, const char *category, const char *message) {
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)inst->host_logger;
    if (logger != NULL) logger(inst->environment, (fmi3Status)status, category, message);
}

#define TIME_REFERENCE ((fmi3ValueReference)MODEL.n_variables)

/* ---------------------------------------------------------------------------------
 * Common functions
 * ------------------------------------------------------------------------------ */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    BEGIN(SetDebugLogging);
    return (fmi3Status)instance_set_categories(inst, loggingOn, nCategories, categories, "fmi3SetDebugLogging");
}

static fmi3Instance instantiate(fmi3String instanceName, fmi3String token, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment environment, fmi3LogMessageCallback logMessage,
                                Interface interface, const char *refusal) {
    Instance probe;
    char text[256];
    memset(&probe, 0, sizeof probe);
    probe.instance_name = (char *)(instanceName ? instanceName : "");
    probe.sink = fmi3_sink;
    probe.host_logger = (void (*)(void))logMessage;
    probe.environment = environment;
    probe.logging_on = loggingOn ? 1 : 0;
    if (refusal != NULL) {
        fmu_fail(&probe, refusal);
        return NULL;
    }
    if (MODEL.guid[0] != '\0' && (token == NULL || strcmp(token, MODEL.guid) != 0)) {
        snprintf(text, sizeof text, "wrong instantiation token: this binary belongs to %s %s", MODEL.identifier,
                 MODEL.guid);
        fmu_fail(&probe, text);
        return NULL;
    }
    return instance_new(&probe, interface);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath;
    (void)visible;
    return instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage,
                       INTERFACE_MODEL_EXCHANGE,
                       MODEL.n_states > 0 ? NULL : "this FMU is for co-simulation only (no continuous states)");
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* a step never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    return instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage,
                       INTERFACE_COSIMULATION,
                       eventModeUsed ? "eventModeUsed: this FMU has no event mode (hasEventMode = false)"
                       : nRequiredIntermediateVariables ? "this FMU provides no intermediate update"
                                                        : NULL);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)resourcePath;
    (void)visible;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    return instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage,
                       INTERFACE_COSIMULATION, "this FMU offers no scheduled execution");
}

void fmi3FreeInstance(fmi3Instance instance) { instance_free(instance_checked(instance)); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    BEGIN(EnterInitializationMode);
    (void)toleranceDefined; /* tolerances, if any, are parameters of the model */
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    start_experiment(inst, startTime);
    inst->state->mode = MODE_INITIALIZATION;
    return fmi3OK;
}

MODE_CALLS(fmi3, fmi3Instance, instance)

/* -- values: Float64, Int32, Boolean; no variable of the other types ----------- */
static Status value_count(Instance *inst, size_t nvr, size_t nValues, const char *function) {
    char text[256];
    if (nValues == nvr) return STATUS_OK;
    snprintf(text, sizeof text, "%s: %u values for %u value references (every variable is a scalar)", function,
             (unsigned)nValues, (unsigned)nvr);
    return fmu_fail(inst, text);
}

/* Float64: the model's Reals, and the time at TIME_REFERENCE. */
fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues) {
    Status status;
    size_t i;
    BEGIN(GetFloat64);
    status = value_count(inst, nvr, nValues, "fmi3GetFloat64");
    if (status == STATUS_OK) status = before_get(inst);
    if (status != STATUS_OK) return (fmi3Status)status;
    if (nvr > 0 && (vr == NULL || values == NULL)) return (fmi3Status)fmu_fail(inst, "fmi3GetFloat64: NULL argument");
    for (i = 0; i < nvr; i++) {
        if (vr[i] == TIME_REFERENCE) {
            values[i] = inst->state->time;
            continue;
        }
        status = check_references(inst, vr + i, 1, values, TYPE_REAL, "Float64", "fmi3GetFloat64");
        if (status != STATUS_OK) return (fmi3Status)status;
        values[i] = fmu_values(inst)[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Status status;
    size_t i;
    BEGIN(SetFloat64);
    status = value_count(inst, nvr, nValues, "fmi3SetFloat64");
    for (i = 0; status == STATUS_OK && i < nvr; i++)
        if (vr != NULL && vr[i] == TIME_REFERENCE)
            status = fmu_fail(inst, "time is the independent variable; it cannot be set");
    if (status == STATUS_OK) status = check_references(inst, vr, nvr, values, TYPE_REAL, "Float64", "fmi3SetFloat64");
    for (i = 0; status == STATUS_OK && i < nvr; i++) status = set_value(inst, vr[i], values[i]);
    return (fmi3Status)status;
}

#define GETTER(name, ctype, vtype, type_name, convert)                                                         \
    fmi3Status fmi3##name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, ctype values[],    \
                          size_t nValues) {                                                                    \
        Status status;                                                                                         \
        size_t i;                                                                                              \
        BEGIN(name);                                                                                           \
        status = value_count(inst, nvr, nValues, "fmi3" #name);                                                \
        if (status == STATUS_OK) status = before_get(inst);                                                    \
        if (status == STATUS_OK) status = check_references(inst, vr, nvr, values, vtype, type_name, "fmi3" #name); \
        if (status != STATUS_OK) return (fmi3Status)status;                                                    \
        for (i = 0; i < nvr; i++) values[i] = convert(fmu_values(inst)[vr[i]]);                               \
        return fmi3OK;                                                                                         \
    }

#define SETTER(name, ctype, vtype, type_name, convert)                                                          \
    fmi3Status fmi3##name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const ctype values[], \
                          size_t nValues) {                                                                     \
        Status status;                                                                                          \
        size_t i;                                                                                               \
        BEGIN(name);                                                                                            \
        status = value_count(inst, nvr, nValues, "fmi3" #name);                                                 \
        if (status == STATUS_OK) status = check_references(inst, vr, nvr, values, vtype, type_name, "fmi3" #name); \
        for (i = 0; status == STATUS_OK && i < nvr; i++) status = set_value(inst, vr[i], convert(values[i]));  \
        return (fmi3Status)status;                                                                              \
    }

#define AS_INT32(v) ((fmi3Int32)(v))
#define AS_BOOLEAN(v) ((v) != 0.0)
#define FROM_INT32(v) ((double)(v))
#define FROM_BOOLEAN(v) ((v) ? 1.0 : 0.0)

GETTER(GetInt32, fmi3Int32, TYPE_INTEGER, "Int32", AS_INT32)
GETTER(GetBoolean, fmi3Boolean, TYPE_BOOLEAN, "Boolean", AS_BOOLEAN)
SETTER(SetInt32, fmi3Int32, TYPE_INTEGER, "Int32", FROM_INT32)
SETTER(SetBoolean, fmi3Boolean, TYPE_BOOLEAN, "Boolean", FROM_BOOLEAN)

/* A type of which the model has no variable. */
#define NO_VARIABLES(name, ctype, type_name)                                                                  \
    fmi3Status fmi3##name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, ctype values[],   \
                          size_t nValues) {                                                                   \
        BEGIN(name);                                                                                          \
        (void)values;                                                                                         \
        (void)nValues;                                                                                        \
        if (nvr == 0) return fmi3OK;                                                                          \
        return (fmi3Status)unknown_reference(inst, vr ? vr[0] : 0, type_name);                                \
    }

NO_VARIABLES(GetFloat32, fmi3Float32, "Float32")
NO_VARIABLES(GetInt8, fmi3Int8, "Int8")
NO_VARIABLES(GetUInt8, fmi3UInt8, "UInt8")
NO_VARIABLES(GetInt16, fmi3Int16, "Int16")
NO_VARIABLES(GetUInt16, fmi3UInt16, "UInt16")
NO_VARIABLES(GetUInt32, fmi3UInt32, "UInt32")
NO_VARIABLES(GetInt64, fmi3Int64, "Int64")
NO_VARIABLES(GetUInt64, fmi3UInt64, "UInt64")
NO_VARIABLES(GetString, fmi3String, "String")
NO_VARIABLES(SetFloat32, const fmi3Float32, "Float32")
NO_VARIABLES(SetInt8, const fmi3Int8, "Int8")
NO_VARIABLES(SetUInt8, const fmi3UInt8, "UInt8")
NO_VARIABLES(SetInt16, const fmi3Int16, "Int16")
NO_VARIABLES(SetUInt16, const fmi3UInt16, "UInt16")
NO_VARIABLES(SetUInt32, const fmi3UInt32, "UInt32")
NO_VARIABLES(SetInt64, const fmi3Int64, "Int64")
NO_VARIABLES(SetUInt64, const fmi3UInt64, "UInt64")
NO_VARIABLES(SetString, const fmi3String, "String")

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    BEGIN(GetBinary);
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return nvr == 0 ? fmi3OK : (fmi3Status)unknown_reference(inst, vr ? vr[0] : 0, "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    BEGIN(SetBinary);
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return nvr == 0 ? fmi3OK : (fmi3Status)unknown_reference(inst, vr ? vr[0] : 0, "Binary");
}

/* ---------------------------------------------------------------------------------
 * FMU states
 * ------------------------------------------------------------------------------ */
FMU_STATE_CALLS(fmi3, fmi3Instance, instance, fmi3FMUState, GetFMUState, SetFMUState, FreeFMUState,
                SerializedFMUStateSize, SerializeFMUState, DeserializeFMUState)

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    BEGIN(GetDirectionalDerivative);
    (void)unknowns, (void)knowns, (void)seed, (void)nSeed, (void)sensitivity, (void)nSensitivity;
    if (nUnknowns == 0 || nKnowns == 0) return fmi3OK; /* nothing asked */
    return (fmi3Status)fmu_fail(inst, "fmi3GetDirectionalDerivative is not provided");
}

/* -- what these FMUs do not offer: the table allows these calls in no mode ------- */
/* (Their parameters are unused: the glue rejects each call before it reads any.) */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#define UNOFFERED(name, parameters)                               \
    fmi3Status fmi3##name(fmi3Instance instance parameters) {     \
        BEGIN(name);                                              \
        return fmi3Error; /* (never reached: no mode allows it) */ \
    }
#define P(...) , __VA_ARGS__
#define VRS const fmi3ValueReference vr[], size_t nvr

UNOFFERED(GetClock, P(VRS, fmi3Clock values[]))
UNOFFERED(SetClock, P(VRS, const fmi3Clock values[]))
UNOFFERED(GetNumberOfVariableDependencies, P(fmi3ValueReference vr, size_t *n))
UNOFFERED(GetVariableDependencies,
          P(fmi3ValueReference dependent, size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
            size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t nDependencies))
UNOFFERED(GetAdjointDerivative,
          P(const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
            const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity))
UNOFFERED(EnterConfigurationMode, )
UNOFFERED(ExitConfigurationMode, )
UNOFFERED(GetIntervalDecimal, P(VRS, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]))
UNOFFERED(GetIntervalFraction,
          P(VRS, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]))
UNOFFERED(GetShiftDecimal, P(VRS, fmi3Float64 shifts[]))
UNOFFERED(GetShiftFraction, P(VRS, fmi3UInt64 counters[], fmi3UInt64 resolutions[]))
UNOFFERED(SetIntervalDecimal, P(VRS, const fmi3Float64 intervals[]))
UNOFFERED(SetIntervalFraction, P(VRS, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]))
UNOFFERED(SetShiftDecimal, P(VRS, const fmi3Float64 shifts[]))
UNOFFERED(SetShiftFraction, P(VRS, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]))
UNOFFERED(EvaluateDiscreteStates, )
UNOFFERED(ActivateModelPartition, P(fmi3ValueReference clockReference, fmi3Float64 activationTime))
#pragma GCC diagnostic pop

/* ---------------------------------------------------------------------------------
 * Model Exchange (a model with continuous states; no event indicators, no events)
 * ------------------------------------------------------------------------------ */
MODEL_EXCHANGE_CALLS(fmi3, fmi3Instance, instance, fmi3Float64)

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    BEGIN(UpdateDiscreteStates);
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged ||
        !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime)
        return (fmi3Status)null_argument(inst, "fmi3UpdateDiscreteStates");
    *discreteStatesNeedUpdate = *terminateSimulation = *nominalsOfContinuousStatesChanged = false;
    *valuesOfContinuousStatesChanged = *nextEventTimeDefined = false;
    *nextEventTime = 0.0;
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nx) {
    Status status;
    BEGIN(GetContinuousStateDerivatives);
    /* Initialization mode: the derivatives at the start (a wrong count: get_derivatives says so). */
    status = nx == MODEL.n_states ? before_get(inst) : STATUS_OK;
    if (status != STATUS_OK) return (fmi3Status)status;
    return (fmi3Status)get_derivatives(inst, derivatives, nx, "fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    BEGIN(GetNumberOfEventIndicators);
    if (nEventIndicators == NULL) return (fmi3Status)null_argument(inst, "fmi3GetNumberOfEventIndicators");
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    BEGIN(GetNumberOfContinuousStates);
    if (nContinuousStates == NULL) return (fmi3Status)null_argument(inst, "fmi3GetNumberOfContinuousStates");
    *nContinuousStates = MODEL.n_states;
    return fmi3OK;
}

/* ---------------------------------------------------------------------------------
 * Co-simulation
 * ------------------------------------------------------------------------------ */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    BEGIN(EnterStepMode);
    inst->state->mode = MODE_STEP; /* (never reached: no event mode) */
    return fmi3OK;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    BEGIN(GetOutputDerivatives);
    (void)vr, (void)orders, (void)values, (void)nValues;
    if (nvr == 0) return fmi3OK;
    return (fmi3Status)fmu_fail(inst, "fmi3GetOutputDerivatives: no output derivatives are provided");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    Status status;
    BEGIN(DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return (fmi3Status)null_argument(inst, "fmi3DoStep");
    status = do_step(inst, currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = false;
    *lastSuccessfulTime = inst->state->time;
    return (fmi3Status)status;
}
