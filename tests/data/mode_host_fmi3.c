/*
 * Every FMI 3.0 call in every reachable mode, each in a child process of its own (a
 * crash is a result, not a dead test run): for tests/fmu/test_native_modes.py; the
 * command line and the loop are mode_host.h's.
 *
 * Error mode (co-simulation): an fmi3DoStep with every Float64 input NaN.  Every call
 * gets valid arguments (no values, FMU states of a second instance), so only the mode
 * decides whether it may succeed.
 */
#define _POSIX_C_SOURCE 200809L

#include "fmi3Functions.h"

#define FMI_PREFIX "fmi3"
#define TOKEN_NAME "TOKEN"
typedef fmi3ValueReference HostValueReference;
typedef fmi3Byte HostByte;
#include "mode_host.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    (void)status;
    (void)category;
    count_log(message);
}

static const char *const CALLS[] = {
    "SetDebugLogging", "FreeInstance", "EnterInitializationMode", "ExitInitializationMode", "EnterEventMode",
    "Terminate", "Reset", "GetFloat32", "GetFloat64", "GetInt8", "GetUInt8", "GetInt16", "GetUInt16", "GetInt32",
    "GetUInt32", "GetInt64", "GetUInt64", "GetBoolean", "GetString", "GetBinary", "GetClock", "SetFloat32",
    "SetFloat64", "SetInt8", "SetUInt8", "SetInt16", "SetUInt16", "SetInt32", "SetUInt32", "SetInt64", "SetUInt64",
    "SetBoolean", "SetString", "SetBinary", "SetClock", "GetNumberOfVariableDependencies",
    "GetVariableDependencies", "GetFMUState", "SetFMUState", "FreeFMUState", "SerializedFMUStateSize",
    "SerializeFMUState", "DeserializeFMUState", "GetDirectionalDerivative", "GetAdjointDerivative",
    "EnterConfigurationMode", "ExitConfigurationMode", "GetIntervalDecimal", "GetIntervalFraction",
    "GetShiftDecimal", "GetShiftFraction", "SetIntervalDecimal", "SetIntervalFraction", "SetShiftDecimal",
    "SetShiftFraction", "EvaluateDiscreteStates", "UpdateDiscreteStates", "EnterContinuousTimeMode",
    "CompletedIntegratorStep", "SetTime", "SetContinuousStates", "GetContinuousStateDerivatives",
    "GetEventIndicators", "GetContinuousStates", "GetNominalsOfContinuousStates", "GetNumberOfEventIndicators",
    "GetNumberOfContinuousStates", "EnterStepMode", "GetOutputDerivatives", "DoStep", "ActivateModelPartition",
};
#define N_CALLS (sizeof CALLS / sizeof CALLS[0])

static fmi3FMUState other_state;

#define F(name) ((fmi3##name##TYPE *)symbol(#name))

static fmi3Instance instantiate(const char *name) {
    fmi3Instance c = model_exchange
                         ? F(InstantiateModelExchange)(name, token, "/tmp", fmi3False, fmi3True, NULL, logger)
                         : F(InstantiateCoSimulation)(name, token, "/tmp", fmi3False, fmi3True, fmi3False, fmi3False,
                                                      NULL, 0, NULL, logger, NULL);
    if (c == NULL) {
        fprintf(stderr, "instantiation failed: %s\n", first_log);
        exit(2);
    }
    return c;
}

static fmi3Instance reach(const char *mode) {
    fmi3Instance c = instantiate("probe");
    double nan[64];
    fmi3Boolean a, b, e;
    fmi3Float64 last;
    size_t i;
    int ok = 1;
    if (strcmp(mode, "instantiated") == 0) return c;
    ok = ok && F(EnterInitializationMode)(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) == fmi3OK;
    if (strcmp(mode, "initialization") != 0) ok = ok && F(ExitInitializationMode)(c) == fmi3OK;
    if (strcmp(mode, "continuous") == 0) ok = ok && F(EnterContinuousTimeMode)(c) == fmi3OK;
    if (strcmp(mode, "terminated") == 0) ok = ok && F(Terminate)(c) == fmi3OK;
    if (strcmp(mode, "error") == 0) {
        for (i = 0; i < n_inputs; i++) nan[i] = 0.0 / 0.0;
        ok = ok && F(SetFloat64)(c, inputs, n_inputs, nan, n_inputs) == fmi3OK;
        ok = ok && F(DoStep)(c, 0.0, 0.001, fmi3True, &a, &b, &e, &last) == fmi3Error;
    }
    if (!ok) {
        fprintf(stderr, "cannot reach %s: %s\n", mode, first_log);
        exit(2);
    }
    return c;
}

static int call(fmi3Instance c, const char *name) {
    double x[64] = {0}, real = 0.0;
    fmi3FMUState state = NULL;
    fmi3Boolean a, b, d, e, f;
    fmi3UInt64 u = 0;
    size_t size = 0;
#define IS(n) (strcmp(name, n) == 0)
#define NONE_GET(T) if (IS("Get" #T)) return F(Get##T)(c, NULL, 0, NULL, 0)
#define NONE_SET(T) if (IS("Set" #T)) return F(Set##T)(c, NULL, 0, NULL, 0)
    if (IS("SetDebugLogging")) return F(SetDebugLogging)(c, fmi3True, 0, NULL);
    if (IS("FreeInstance")) return F(FreeInstance)(c), fmi3OK;
    if (IS("EnterInitializationMode")) return F(EnterInitializationMode)(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    if (IS("ExitInitializationMode")) return F(ExitInitializationMode)(c);
    if (IS("EnterEventMode")) return F(EnterEventMode)(c);
    if (IS("Terminate")) return F(Terminate)(c);
    if (IS("Reset")) return F(Reset)(c);
    NONE_GET(Float32); NONE_GET(Float64); NONE_GET(Int8); NONE_GET(UInt8); NONE_GET(Int16); NONE_GET(UInt16);
    NONE_GET(Int32); NONE_GET(UInt32); NONE_GET(Int64); NONE_GET(UInt64); NONE_GET(Boolean); NONE_GET(String);
    NONE_SET(Float32); NONE_SET(Float64); NONE_SET(Int8); NONE_SET(UInt8); NONE_SET(Int16); NONE_SET(UInt16);
    NONE_SET(Int32); NONE_SET(UInt32); NONE_SET(Int64); NONE_SET(UInt64); NONE_SET(Boolean); NONE_SET(String);
    if (IS("GetBinary")) return F(GetBinary)(c, NULL, 0, NULL, NULL, 0);
    if (IS("SetBinary")) return F(SetBinary)(c, NULL, 0, NULL, NULL, 0);
    if (IS("GetClock")) return F(GetClock)(c, NULL, 0, NULL);
    if (IS("SetClock")) return F(SetClock)(c, NULL, 0, NULL);
    if (IS("GetNumberOfVariableDependencies")) return F(GetNumberOfVariableDependencies)(c, 0, &size);
    if (IS("GetVariableDependencies")) return F(GetVariableDependencies)(c, 0, NULL, NULL, NULL, NULL, 0);
    if (IS("GetFMUState")) return F(GetFMUState)(c, &state);
    if (IS("SetFMUState")) return F(SetFMUState)(c, other_state);
    if (IS("FreeFMUState")) return F(FreeFMUState)(c, &state);
    if (IS("SerializedFMUStateSize")) return F(SerializedFMUStateSize)(c, other_state, &size);
    if (IS("SerializeFMUState")) return F(SerializeFMUState)(c, other_state, serialized, serialized_size);
    if (IS("DeserializeFMUState")) return F(DeserializeFMUState)(c, serialized, serialized_size, &state);
    if (IS("GetDirectionalDerivative")) return F(GetDirectionalDerivative)(c, NULL, 0, NULL, 0, NULL, 0, NULL, 0);
    if (IS("GetAdjointDerivative")) return F(GetAdjointDerivative)(c, NULL, 0, NULL, 0, NULL, 0, NULL, 0);
    if (IS("EnterConfigurationMode")) return F(EnterConfigurationMode)(c);
    if (IS("ExitConfigurationMode")) return F(ExitConfigurationMode)(c);
    if (IS("GetIntervalDecimal")) return F(GetIntervalDecimal)(c, NULL, 0, NULL, NULL);
    if (IS("GetIntervalFraction")) return F(GetIntervalFraction)(c, NULL, 0, NULL, NULL, NULL);
    if (IS("GetShiftDecimal")) return F(GetShiftDecimal)(c, NULL, 0, NULL);
    if (IS("GetShiftFraction")) return F(GetShiftFraction)(c, NULL, 0, NULL, NULL);
    if (IS("SetIntervalDecimal")) return F(SetIntervalDecimal)(c, NULL, 0, NULL);
    if (IS("SetIntervalFraction")) return F(SetIntervalFraction)(c, NULL, 0, &u, &u);
    if (IS("SetShiftDecimal")) return F(SetShiftDecimal)(c, NULL, 0, NULL);
    if (IS("SetShiftFraction")) return F(SetShiftFraction)(c, NULL, 0, &u, &u);
    if (IS("EvaluateDiscreteStates")) return F(EvaluateDiscreteStates)(c);
    if (IS("UpdateDiscreteStates")) return F(UpdateDiscreteStates)(c, &a, &b, &d, &e, &f, &real);
    if (IS("EnterContinuousTimeMode")) return F(EnterContinuousTimeMode)(c);
    if (IS("CompletedIntegratorStep")) return F(CompletedIntegratorStep)(c, fmi3True, &a, &b);
    if (IS("SetTime")) return F(SetTime)(c, 0.0);
    if (IS("SetContinuousStates")) return F(SetContinuousStates)(c, x, n_states);
    if (IS("GetContinuousStateDerivatives")) return F(GetContinuousStateDerivatives)(c, x, n_states);
    if (IS("GetEventIndicators")) return F(GetEventIndicators)(c, NULL, 0);
    if (IS("GetContinuousStates")) return F(GetContinuousStates)(c, x, n_states);
    if (IS("GetNominalsOfContinuousStates")) return F(GetNominalsOfContinuousStates)(c, x, n_states);
    if (IS("GetNumberOfEventIndicators")) return F(GetNumberOfEventIndicators)(c, &size);
    if (IS("GetNumberOfContinuousStates")) return F(GetNumberOfContinuousStates)(c, &size);
    if (IS("EnterStepMode")) return F(EnterStepMode)(c);
    if (IS("GetOutputDerivatives")) return F(GetOutputDerivatives)(c, NULL, 0, NULL, NULL, 0);
    if (IS("DoStep")) return F(DoStep)(c, 0.0, 0.001, fmi3True, &a, &b, &d, &real);
    if (IS("ActivateModelPartition")) return F(ActivateModelPartition)(c, 0, 0.0);
#undef IS
    fprintf(stderr, "unknown call %s\n", name);
    exit(2);
}

static int keep_state_of(fmi3Instance other) {
    return F(GetFMUState)(other, &other_state) == fmi3OK &&
           F(SerializedFMUStateSize)(other, other_state, &serialized_size) == fmi3OK &&
           serialized_size <= sizeof serialized &&
           F(SerializeFMUState)(other, other_state, serialized, serialized_size) == fmi3OK;
}

int main(int argc, char **argv) { return run_host(argc, argv, CALLS, N_CALLS); }
