/*
 * A minimal native FMI 2.0 co-simulation host for the tests: no Python anywhere.
 *
 *   native_host LIBRARY GUID RESOURCE_URI STEPS STEP_SIZE [VR=VALUE ...] [VR ...]
 *
 * dlopen()s LIBRARY, instantiates it (logging through its own logger, printed as
 * "log <status> <message>"), sets each VR=VALUE (Real) before initialization, steps
 * STEPS times from 0, prints "<vr> <value>" (%.17g) for each bare VR after the last
 * step, then terminates and frees.  Exit 0 on success, 3 if fmi2Instantiate returned
 * NULL (after printing "step <status>" of an fmi2DoStep on the NULL instance and
 * freeing it, as a careless host might), 4 if another call failed, 2 for bad
 * arguments or a library that cannot load.  The instance is named "instance", or
 * $NATIVE_HOST_INSTANCE; logging is on if $NATIVE_HOST_LOGGING is set.  Log lines are "log <status> <category> <message>", the
 * message formatted with the logger's varargs as FMI 2.0 asks of a host (a NULL
 * category prints as "NULL").
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list args;
    (void)env;
    (void)instance;
    printf("log %d %s ", (int)status, category == NULL ? "NULL" : category);
    va_start(args, message);
    vprintf(message, args);
    va_end(args);
    printf("\n");
    fflush(stdout);
}

#define LOAD(name)                                                                          \
    fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(library, "fmi2" #name);              \
    if (name == NULL) {                                                                     \
        fprintf(stderr, "no fmi2" #name "\n");                                              \
        return 2;                                                                           \
    }

#define CHECK(call)                                                                         \
    if ((status = (call)) > fmi2Warning) {                                                  \
        printf("failed %s %d\n", #call, (int)status);                                       \
        return 4;                                                                           \
    }

int main(int argc, char **argv)
{
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Status status;
    void *library;
    int steps;
    double step;

    if (argc < 6) {
        fprintf(stderr, "usage: native_host LIBRARY GUID RESOURCE_URI STEPS STEP_SIZE [VR=VALUE ...] [VR ...]\n");
        return 2;
    }
    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    steps = atoi(argv[4]);
    step = atof(argv[5]);
    {
        LOAD(GetVersion)
        LOAD(GetTypesPlatform)
        LOAD(Instantiate)
        LOAD(SetupExperiment)
        LOAD(EnterInitializationMode)
        LOAD(ExitInitializationMode)
        LOAD(SetReal)
        LOAD(GetReal)
        LOAD(DoStep)
        LOAD(Terminate)
        LOAD(FreeInstance)
        fmi2Component c;
        const char *name = getenv("NATIVE_HOST_INSTANCE");

        printf("version %s %s\n", GetVersion(), GetTypesPlatform());
        c = Instantiate(name != NULL ? name : "instance", fmi2CoSimulation, argv[2], argv[3], &callbacks, fmi2False,
                        getenv("NATIVE_HOST_LOGGING") != NULL ? fmi2True : fmi2False);
        if (c == NULL) {
            /* What a careless host might do next must not crash either. */
            printf("instantiate NULL\n");
            printf("step %d\n", (int)DoStep(NULL, 0.0, step, fmi2True));
            FreeInstance(NULL);
            return 3;
        }
        CHECK(SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0))
        for (int i = 6; i < argc; i++) {
            char *equals = strchr(argv[i], '=');
            if (equals != NULL) {
                fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
                fmi2Real value = atof(equals + 1);
                CHECK(SetReal(c, &vr, 1, &value))
            }
        }
        CHECK(EnterInitializationMode(c))
        CHECK(ExitInitializationMode(c))
        for (int k = 0; k < steps; k++)
            CHECK(DoStep(c, k * step, step, fmi2True))
        for (int i = 6; i < argc; i++) {
            if (strchr(argv[i], '=') == NULL) {
                fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
                fmi2Real value;
                CHECK(GetReal(c, &vr, 1, &value))
                printf("%u %.17g\n", (unsigned)vr, value);
            }
        }
        CHECK(Terminate(c))
        FreeInstance(c);
    }
    printf("done\n");
    return 0;
}
