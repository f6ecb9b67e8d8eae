/*
 * Every FMI 2.0 call in every reachable mode, each in a child process of its own
 * (so that a crash is a result, not a dead test run): for tests/fmu/test_native_modes.py;
 * the command line and the loop are mode_host.h's.
 *
 * The mode is reached with the standard's calls; error mode (co-simulation) by an
 * fmi2DoStep with every Real input NaN.  Every call gets valid arguments (no values:
 * nvr = 0; FMU states of a second instance), so only the mode decides whether it may
 * succeed.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdarg.h>

#include "fmi2Functions.h"

#define FMI_PREFIX "fmi2"
#define TOKEN_NAME "GUID"
typedef fmi2ValueReference HostValueReference;
typedef fmi2Byte HostByte;
#include "mode_host.h"

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char text[sizeof first_log];
    va_list args;
    (void)env;
    (void)instance;
    (void)status;
    (void)category;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    count_log(text);
}

static const char *const CALLS[] = {
    "SetDebugLogging", "FreeInstance", "SetupExperiment", "EnterInitializationMode", "ExitInitializationMode",
    "Terminate", "Reset", "GetReal", "GetInteger", "GetBoolean", "GetString", "SetReal", "SetInteger",
    "SetBoolean", "SetString", "GetFMUstate", "SetFMUstate", "FreeFMUstate", "SerializedFMUstateSize",
    "SerializeFMUstate", "DeSerializeFMUstate", "GetDirectionalDerivative", "EnterEventMode",
    "NewDiscreteStates", "EnterContinuousTimeMode", "CompletedIntegratorStep", "SetTime", "SetContinuousStates",
    "GetDerivatives", "GetEventIndicators", "GetContinuousStates", "GetNominalsOfContinuousStates",
    "SetRealInputDerivatives", "GetRealOutputDerivatives", "DoStep", "CancelStep", "GetStatus", "GetRealStatus",
    "GetIntegerStatus", "GetBooleanStatus", "GetStringStatus",
};
#define N_CALLS (sizeof CALLS / sizeof CALLS[0])

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
static fmi2FMUstate other_state;

#define F(name) ((fmi2##name##TYPE *)symbol(#name))

static fmi2Component instantiate(const char *name) {
    fmi2Type type = model_exchange ? fmi2ModelExchange : fmi2CoSimulation;
    fmi2Component c = F(Instantiate)(name, type, token, "file:///tmp", &callbacks, fmi2False, fmi2True);
    if (c == NULL) {
        fprintf(stderr, "fmi2Instantiate failed: %s\n", first_log);
        exit(2);
    }
    return c;
}

static fmi2Component reach(const char *mode) {
    fmi2Component c = instantiate("probe");
    double nan[64];
    size_t i;
    int ok = 1;
    if (strcmp(mode, "instantiated") == 0) return c;
    ok = ok && F(SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK;
    ok = ok && F(EnterInitializationMode)(c) == fmi2OK;
    if (strcmp(mode, "initialization") != 0) ok = ok && F(ExitInitializationMode)(c) == fmi2OK;
    if (strcmp(mode, "continuous") == 0) ok = ok && F(EnterContinuousTimeMode)(c) == fmi2OK;
    if (strcmp(mode, "terminated") == 0) ok = ok && F(Terminate)(c) == fmi2OK;
    if (strcmp(mode, "error") == 0) {
        for (i = 0; i < n_inputs; i++) nan[i] = 0.0 / 0.0;
        ok = ok && F(SetReal)(c, inputs, n_inputs, nan) == fmi2OK;
        ok = ok && F(DoStep)(c, 0.0, 0.001, fmi2True) == fmi2Error;
    }
    if (!ok) {
        fprintf(stderr, "cannot reach %s: %s\n", mode, first_log);
        exit(2);
    }
    return c;
}

static int call(fmi2Component c, const char *name) {
    double x[64] = {0}, real = 0.0;
    fmi2FMUstate state = NULL;
    fmi2EventInfo info;
    fmi2Boolean a, b;
    fmi2Status st;
    fmi2Integer integer;
    fmi2String string;
    size_t size;
#define IS(n) (strcmp(name, n) == 0)
    if (IS("SetDebugLogging")) return F(SetDebugLogging)(c, fmi2True, 0, NULL);
    if (IS("FreeInstance")) return F(FreeInstance)(c), fmi2OK;
    if (IS("SetupExperiment")) return F(SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    if (IS("EnterInitializationMode")) return F(EnterInitializationMode)(c);
    if (IS("ExitInitializationMode")) return F(ExitInitializationMode)(c);
    if (IS("Terminate")) return F(Terminate)(c);
    if (IS("Reset")) return F(Reset)(c);
    if (IS("GetReal")) return F(GetReal)(c, NULL, 0, NULL);
    if (IS("GetInteger")) return F(GetInteger)(c, NULL, 0, NULL);
    if (IS("GetBoolean")) return F(GetBoolean)(c, NULL, 0, NULL);
    if (IS("GetString")) return F(GetString)(c, NULL, 0, NULL);
    if (IS("SetReal")) return F(SetReal)(c, NULL, 0, NULL);
    if (IS("SetInteger")) return F(SetInteger)(c, NULL, 0, NULL);
    if (IS("SetBoolean")) return F(SetBoolean)(c, NULL, 0, NULL);
    if (IS("SetString")) return F(SetString)(c, NULL, 0, NULL);
    if (IS("GetFMUstate")) return F(GetFMUstate)(c, &state);
    if (IS("SetFMUstate")) return F(SetFMUstate)(c, other_state);
    if (IS("FreeFMUstate")) return F(FreeFMUstate)(c, &state);
    if (IS("SerializedFMUstateSize")) return F(SerializedFMUstateSize)(c, other_state, &size);
    if (IS("SerializeFMUstate")) return F(SerializeFMUstate)(c, other_state, serialized, serialized_size);
    if (IS("DeSerializeFMUstate")) return F(DeSerializeFMUstate)(c, serialized, serialized_size, &state);
    if (IS("GetDirectionalDerivative")) return F(GetDirectionalDerivative)(c, NULL, 0, NULL, 0, NULL, NULL);
    if (IS("EnterEventMode")) return F(EnterEventMode)(c);
    if (IS("NewDiscreteStates")) return F(NewDiscreteStates)(c, &info);
    if (IS("EnterContinuousTimeMode")) return F(EnterContinuousTimeMode)(c);
    if (IS("CompletedIntegratorStep")) return F(CompletedIntegratorStep)(c, fmi2True, &a, &b);
    if (IS("SetTime")) return F(SetTime)(c, 0.0);
    if (IS("SetContinuousStates")) return F(SetContinuousStates)(c, x, n_states);
    if (IS("GetDerivatives")) return F(GetDerivatives)(c, x, n_states);
    if (IS("GetEventIndicators")) return F(GetEventIndicators)(c, NULL, 0);
    if (IS("GetContinuousStates")) return F(GetContinuousStates)(c, x, n_states);
    if (IS("GetNominalsOfContinuousStates")) return F(GetNominalsOfContinuousStates)(c, x, n_states);
    if (IS("SetRealInputDerivatives")) return F(SetRealInputDerivatives)(c, NULL, 0, NULL, NULL);
    if (IS("GetRealOutputDerivatives")) return F(GetRealOutputDerivatives)(c, NULL, 0, NULL, NULL);
    if (IS("DoStep")) return F(DoStep)(c, 0.0, 0.001, fmi2True);
    if (IS("CancelStep")) return F(CancelStep)(c);
    if (IS("GetStatus")) return F(GetStatus)(c, fmi2DoStepStatus, &st);
    if (IS("GetRealStatus")) return F(GetRealStatus)(c, fmi2LastSuccessfulTime, &real);
    if (IS("GetIntegerStatus")) return F(GetIntegerStatus)(c, fmi2DoStepStatus, &integer);
    if (IS("GetBooleanStatus")) return F(GetBooleanStatus)(c, fmi2Terminated, &a);
    if (IS("GetStringStatus")) return F(GetStringStatus)(c, fmi2PendingStatus, &string);
#undef IS
    fprintf(stderr, "unknown call %s\n", name);
    exit(2);
}

static int keep_state_of(fmi2Component other) {
    return F(GetFMUstate)(other, &other_state) == fmi2OK &&
           F(SerializedFMUstateSize)(other, other_state, &serialized_size) == fmi2OK &&
           serialized_size <= sizeof serialized &&
           F(SerializeFMUstate)(other, other_state, serialized, serialized_size) == fmi2OK;
}

int main(int argc, char **argv) { return run_host(argc, argv, CALLS, N_CALLS); }
