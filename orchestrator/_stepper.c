/* The stepping kernel of orchestrator.master.Execution: many fixed communication
 * steps of FMI 2.0 and FMI 3.0 co-simulation slaves in one call (orchestrator/stepper.py builds
 * the tables and compiles this file; the Python loop in master.py is the reference).
 *
 * A step moves values exactly as the Python loop does.  All outputs of all slaves
 * live in one double array, `values`.  Each slave has a list of set calls (its
 * inputs) and a list of get calls (its outputs), each one fmi2Set/Get{Real,Integer,
 * Boolean} over a few value references.  A set call takes its values from `values`
 * by an index array (Integer/Boolean rounded as numpy's rint does) or, for Reals that
 * are one run of `values`, straight from there; a get call writes Reals straight
 * into `values` or scatters into it by an index array (ints become doubles).
 *
 * Gauss-Seidel: per slave in order, set, doStep(t_k, h), get.  Jacobi: all set, all
 * doStep, all get, then each direct-feedthrough slave (System.feedthrough, in system
 * order) set and get again, without a step.  t_k = t0 + k * h.  A status above fmi2Warning stops at once and
 * says which slave, which call and what status.
 *
 * An FMI 3.0 slave (Slave.fmi3) takes fmi3Set/GetFloat64, Int32 (an int like
 * fmi2Integer) and Boolean (a C bool: its own buffer kind), each with nValues = count,
 * and fmi3DoStep.  Its eventHandlingNeeded or earlyReturn stops at once like a failed
 * status; its terminateSimulation lets the step finish for every slave, then stops. */

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

enum { KIND_INT = 0, KIND_REAL = 1, KIND_BOOL = 2 };  /* Call.kind */
enum { CALL_DO_STEP = -1, CALL_TERMINATE = -2, CALL_EVENT = -3, CALL_EARLY = -4 };  /* Failure.call */

typedef struct {
    union {  /* fmi2Boolean is an int like fmi2Integer: Boolean calls are int calls */
        fmi2SetRealTYPE *set_real;
        fmi2SetIntegerTYPE *set_int;
        fmi2GetRealTYPE *get_real;
        fmi2GetIntegerTYPE *get_int;
        fmi3SetFloat64TYPE *set_f64;
        fmi3SetInt32TYPE *set_i32;
        fmi3SetBooleanTYPE *set_bool;
        fmi3GetFloat64TYPE *get_f64;
        fmi3GetInt32TYPE *get_i32;
        fmi3GetBooleanTYPE *get_bool;
    } function;
    int kind;                        /* KIND_REAL: doubles, KIND_INT: ints, KIND_BOOL: C bools (FMI 3.0) */
    size_t count;
    const fmi2ValueReference *vrs;
    const ptrdiff_t *index;          /* positions in `values`, or NULL: `buffer` is in `values` */
    void *buffer;                    /* count doubles, ints or bools */
} Call;

typedef struct {
    void *component;
    union {
        fmi2DoStepTYPE *fmi2;
        fmi3DoStepTYPE *fmi3;
    } do_step;
    size_t n_sets, n_gets;
    const Call *sets, *gets;
    int fmi3;                        /* 1: FMI 3.0 calls */
} Slave;

typedef struct {
    size_t n_slaves;
    const Slave *slaves;
    int jacobi;
    double t0, h;
    double *values;
    size_t n_values;
    size_t n_feedthrough;            /* Jacobi only: slaves set and read again after the gets */
    const int *feedthrough;
} System;

typedef struct {
    int slave;   /* index in System.slaves, -1: none */
    int call;    /* CALL_*: the step (its status or flag); 0 .. n_sets - 1: a set call; n_sets + j: get call j */
    int status;
} Failure;

static int fail(Failure *failure, int slave, int call, fmi2Status status)
{
    failure->slave = slave;
    failure->call = call;
    failure->status = (int)status;
    return 0;
}

/* The set call's values into its buffer (unless Reals straight from `values`), as the
 * Python loop has them: Reals as they are, ints as numpy's rint, bools as rint != 0. */
static void gather(const System *sys, const Call *c)
{
    if (c->kind == KIND_REAL) {
        fmi2Real *buffer = c->buffer;
        if (c->index != NULL)
            for (size_t i = 0; i < c->count; i++)
                buffer[i] = sys->values[c->index[i]];
    } else if (c->kind == KIND_INT) {
        fmi2Integer *buffer = c->buffer;
        for (size_t i = 0; i < c->count; i++)
            buffer[i] = (fmi2Integer)rint(sys->values[c->index[i]]);
    } else {
        fmi3Boolean *buffer = c->buffer;
        for (size_t i = 0; i < c->count; i++)
            buffer[i] = rint(sys->values[c->index[i]]) != 0.0;
    }
}

static int set_inputs(const System *sys, int s, Failure *failure)
{
    const Slave *slave = &sys->slaves[s];
    for (size_t j = 0; j < slave->n_sets; j++) {
        const Call *c = &slave->sets[j];
        int status;
        gather(sys, c);
        if (slave->fmi3)
            status = c->kind == KIND_REAL ? c->function.set_f64(slave->component, c->vrs, c->count, c->buffer, c->count)
                   : c->kind == KIND_INT  ? c->function.set_i32(slave->component, c->vrs, c->count, c->buffer, c->count)
                                          : c->function.set_bool(slave->component, c->vrs, c->count, c->buffer, c->count);
        else
            status = c->kind == KIND_REAL ? c->function.set_real(slave->component, c->vrs, c->count, c->buffer)
                                          : c->function.set_int(slave->component, c->vrs, c->count, c->buffer);
        if (status > fmi2Warning)
            return fail(failure, s, (int)j, status);
    }
    return 1;
}

static int do_step(const System *sys, int s, double t, Failure *failure)
{
    const Slave *slave = &sys->slaves[s];
    if (!slave->fmi3) {
        fmi2Status status = slave->do_step.fmi2(slave->component, t, sys->h, fmi2True);
        return status > fmi2Warning ? fail(failure, s, CALL_DO_STEP, status) : 1;
    }
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 last = t + sys->h;
    fmi3Status status = slave->do_step.fmi3(slave->component, t, sys->h, fmi3True, &event, &terminate, &early, &last);
    if (status > fmi3Warning)
        return fail(failure, s, CALL_DO_STEP, status);
    if (event)
        return fail(failure, s, CALL_EVENT, status);
    if (early)
        return fail(failure, s, CALL_EARLY, status);
    if (terminate && failure->slave < 0)  /* the step goes on; the run stops after it */
        fail(failure, s, CALL_TERMINATE, status);
    return 1;
}

static int get_outputs(const System *sys, int s, Failure *failure)
{
    const Slave *slave = &sys->slaves[s];
    for (size_t j = 0; j < slave->n_gets; j++) {
        const Call *c = &slave->gets[j];
        int status;
        if (slave->fmi3)
            status = c->kind == KIND_REAL ? c->function.get_f64(slave->component, c->vrs, c->count, c->buffer, c->count)
                   : c->kind == KIND_INT  ? c->function.get_i32(slave->component, c->vrs, c->count, c->buffer, c->count)
                                          : c->function.get_bool(slave->component, c->vrs, c->count, c->buffer, c->count);
        else
            status = c->kind == KIND_REAL ? c->function.get_real(slave->component, c->vrs, c->count, c->buffer)
                                          : c->function.get_int(slave->component, c->vrs, c->count, c->buffer);
        if (status > fmi2Warning)
            return fail(failure, s, (int)(slave->n_sets + j), status);
        if (c->index != NULL) {
            for (size_t i = 0; i < c->count; i++)
                sys->values[c->index[i]] = c->kind == KIND_REAL ? ((const fmi2Real *)c->buffer)[i]
                                         : c->kind == KIND_INT  ? (double)((const fmi2Integer *)c->buffer)[i]
                                                                : (((const fmi3Boolean *)c->buffer)[i] ? 1.0 : 0.0);
        }
    }
    return 1;
}

static int step(const System *sys, double t, Failure *failure)
{
    int n = (int)sys->n_slaves;
    if (sys->jacobi) {
        for (int s = 0; s < n; s++)
            if (!set_inputs(sys, s, failure)) return 0;
        for (int s = 0; s < n; s++)
            if (!do_step(sys, s, t, failure)) return 0;
        for (int s = 0; s < n; s++)
            if (!get_outputs(sys, s, failure)) return 0;
        for (size_t f = 0; f < sys->n_feedthrough; f++)
            if (!set_inputs(sys, sys->feedthrough[f], failure) || !get_outputs(sys, sys->feedthrough[f], failure))
                return 0;
    } else {
        for (int s = 0; s < n; s++)
            if (!set_inputs(sys, s, failure) || !do_step(sys, s, t, failure) || !get_outputs(sys, s, failure))
                return 0;
    }
    return 1;
}

/* Steps k = first .. first + count - 1.  After each step the value array is copied to
 * the next row of `rows` (count x n_values doubles) unless rows is NULL.  Returns the
 * number of steps finished; fewer than count after a failure, described in *failure
 * (failure->slave is -1 when there is none); a terminateSimulation ends the run after
 * its step, which counts as finished. */
long long cosim_run_steps(const System *sys, long long first, long long count, double *rows, Failure *failure)
{
    failure->slave = -1;
    for (long long n = 0; n < count; n++) {
        double t = sys->t0 + (double)(first + n) * sys->h;
        if (!step(sys, t, failure))
            return n;
        if (rows != NULL)
            memcpy(rows + n * (long long)sys->n_values, sys->values, sys->n_values * sizeof(double));
        if (failure->slave >= 0)
            return n + 1;
    }
    return count;
}
