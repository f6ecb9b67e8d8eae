/* The physical limit of the design: two native FMUs driven through their FMI 2.0
 * functions by a hand-written C loop, Gauss-Seidel (controller, then plant) or Jacobi,
 * no master, no observers.
 *
 *   hand_loop STEPS H JACOBI CONTROLLER PLANT N VR_OUT_PLANT... VR_IN_CONTROLLER... Q1_OUT Q1_IN
 *             [CONTROLLER_INTEGER_VR VALUE]...
 *
 * CONTROLLER and PLANT are "binary.so,guid,resource-uri"; the N plant outputs (by
 * value reference) feed the N controller inputs, the controller's Q1 output feeds the
 * plant's Q1 input.  The trailing pairs are Integer start values of the controller
 * (e.g. response_delay = 1 for Jacobi), set before initialization.  Prints
 * "loop_seconds plant_first_output loop_cpu_seconds" on one line (wall clock and
 * process CPU time of the loop).
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2Component c;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)category;
    if (status > fmi2OK) fprintf(stderr, "[%s] %s\n", name, message);
}

static void *symbol(void *library, const char *name) {
    void *found = dlsym(library, name);
    if (!found) { fprintf(stderr, "missing %s\n", name); exit(2); }
    return found;
}

static void load(Fmu *fmu, char *spec, const char *instance, const fmi2CallbackFunctions *callbacks) {
    char *binary = strtok(spec, ","), *guid = strtok(NULL, ","), *resources = strtok(NULL, ",");
    void *library = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
    if (!library) { fprintf(stderr, "%s\n", dlerror()); exit(2); }
    fmu->instantiate = (fmi2InstantiateTYPE *)symbol(library, "fmi2Instantiate");
    fmu->setup = (fmi2SetupExperimentTYPE *)symbol(library, "fmi2SetupExperiment");
    fmu->enter = (fmi2EnterInitializationModeTYPE *)symbol(library, "fmi2EnterInitializationMode");
    fmu->exit_init = (fmi2ExitInitializationModeTYPE *)symbol(library, "fmi2ExitInitializationMode");
    fmu->set_real = (fmi2SetRealTYPE *)symbol(library, "fmi2SetReal");
    fmu->set_integer = (fmi2SetIntegerTYPE *)symbol(library, "fmi2SetInteger");
    fmu->get_real = (fmi2GetRealTYPE *)symbol(library, "fmi2GetReal");
    fmu->do_step = (fmi2DoStepTYPE *)symbol(library, "fmi2DoStep");
    fmu->terminate = (fmi2TerminateTYPE *)symbol(library, "fmi2Terminate");
    fmu->free_instance = (fmi2FreeInstanceTYPE *)symbol(library, "fmi2FreeInstance");
    fmu->c = fmu->instantiate(instance, fmi2CoSimulation, guid, resources, callbacks, fmi2False, fmi2False);
    if (!fmu->c) { fprintf(stderr, "%s: fmi2Instantiate failed\n", instance); exit(2); }
}

#define CHECK(call) do { if ((call) > fmi2Warning) { fprintf(stderr, "failed: %s\n", #call); return 1; } } while (0)

int main(int argc, char **argv) {
    if (argc < 7) { fprintf(stderr, "usage: see the source\n"); return 2; }
    long steps = atol(argv[1]);
    double h = atof(argv[2]);
    int jacobi = atoi(argv[3]);
    int n = atoi(argv[6]);
    int first_pair = 7 + 2 * n + 2;
    if (n < 1 || n > 64 || argc < first_pair || (argc - first_pair) % 2) {
        fprintf(stderr, "bad value reference lists\n");
        return 2;
    }
    fmi2ValueReference out_plant[64], in_controller[64], q1_out, q1_in;
    for (int i = 0; i < n; i++) {
        out_plant[i] = (fmi2ValueReference)atol(argv[7 + i]);
        in_controller[i] = (fmi2ValueReference)atol(argv[7 + n + i]);
    }
    q1_out = (fmi2ValueReference)atol(argv[7 + 2 * n]);
    q1_in = (fmi2ValueReference)atol(argv[8 + 2 * n]);
    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    Fmu controller, plant;
    load(&controller, argv[4], "controller", &callbacks);
    load(&plant, argv[5], "plant", &callbacks);
    for (int i = first_pair; i < argc; i += 2) {
        fmi2ValueReference vr = (fmi2ValueReference)atol(argv[i]);
        fmi2Integer value = (fmi2Integer)atol(argv[i + 1]);
        CHECK(controller.set_integer(controller.c, &vr, 1, &value));
    }
    double signals[64], q1 = 0.0;
    double stop = steps * h;
    Fmu *both[2] = {&controller, &plant};
    for (int i = 0; i < 2; i++) {
        CHECK(both[i]->setup(both[i]->c, fmi2False, 0.0, 0.0, fmi2True, stop));
        CHECK(both[i]->enter(both[i]->c));
    }
    /* Initial propagation: plant outputs -> controller, controller Q1 -> plant. */
    CHECK(plant.get_real(plant.c, out_plant, n, signals));
    CHECK(controller.set_real(controller.c, in_controller, n, signals));
    CHECK(controller.get_real(controller.c, &q1_out, 1, &q1));
    CHECK(plant.set_real(plant.c, &q1_in, 1, &q1));
    for (int i = 0; i < 2; i++) CHECK(both[i]->exit_init(both[i]->c));
    CHECK(plant.get_real(plant.c, out_plant, n, signals));
    CHECK(controller.get_real(controller.c, &q1_out, 1, &q1));
    struct timespec began, ended, cpu_began, cpu_ended;
    clock_gettime(CLOCK_MONOTONIC, &began);
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu_began);
    for (long k = 0; k < steps; k++) {
        double t = k * h;
        if (jacobi) {
            CHECK(controller.set_real(controller.c, in_controller, n, signals));
            CHECK(plant.set_real(plant.c, &q1_in, 1, &q1));
            CHECK(controller.do_step(controller.c, t, h, fmi2True));
            CHECK(plant.do_step(plant.c, t, h, fmi2True));
            CHECK(controller.get_real(controller.c, &q1_out, 1, &q1));
            CHECK(plant.get_real(plant.c, out_plant, n, signals));
        } else {
            CHECK(controller.set_real(controller.c, in_controller, n, signals));
            CHECK(controller.do_step(controller.c, t, h, fmi2True));
            CHECK(controller.get_real(controller.c, &q1_out, 1, &q1));
            CHECK(plant.set_real(plant.c, &q1_in, 1, &q1));
            CHECK(plant.do_step(plant.c, t, h, fmi2True));
            CHECK(plant.get_real(plant.c, out_plant, n, signals));
        }
    }
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu_ended);
    clock_gettime(CLOCK_MONOTONIC, &ended);
    double seconds = (ended.tv_sec - began.tv_sec) + 1e-9 * (ended.tv_nsec - began.tv_nsec);
    double cpu = (cpu_ended.tv_sec - cpu_began.tv_sec) + 1e-9 * (cpu_ended.tv_nsec - cpu_began.tv_nsec);
    printf("%.9f %.17g %.9f\n", seconds, signals[0], cpu);
    for (int i = 0; i < 2; i++) { both[i]->terminate(both[i]->c); both[i]->free_instance(both[i]->c); }
    return 0;
}
