/* Probe: a small co-simulation test FMU, built as FMI 3.0 (default) or FMI 2.0
 * (-DPROBE_FMI2) from this one source, so the two versions compute the same numbers.
 * tests/fmi3_fmus.py writes the model descriptions and zips the FMUs.
 *
 * Value references (the same in both versions):
 *   0 time (independent)    1 u  Float64 input          2 k  Float64 parameter (2.0)
 *   3 y = k * u + bias (output)     4 x  output, x += u * h per step (an integrator: the state)
 *   5 n  Int32 input         6 count = n + steps taken (Int32 output)
 *   7 flag Boolean input     8 flag_out = not flag (Boolean output)
 *   9 fail_at, 10 terminate_at, 11 event_at, 12 early_at (Float64 parameters, -1 = never):
 *     the step that reaches that time returns fmi3Error / sets terminateSimulation /
 *     sets eventHandlingNeeded / returns early (although early return was not allowed).
 *   13 bias (Float64 parameter, 0)
 * A non-finite k is refused at fmi3ExitInitializationMode with a logged error. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef PROBE_FMI2
#include "fmi2Functions.h"
#else
#include "fmi3Functions.h"
#endif

#define N_REALS 14

typedef struct {
    double r[N_REALS];
    int n, count, steps;
    int flag;
} State;

typedef struct {
    State s;
    char name[128];
    int logging;
#ifdef PROBE_FMI2
    fmi2CallbackFunctions cb;
#else
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
#endif
} Probe;

enum { VR_TIME, VR_U, VR_K, VR_Y, VR_X, VR_N, VR_COUNT, VR_FLAG, VR_FLAG_OUT,
       VR_FAIL_AT, VR_TERMINATE_AT, VR_EVENT_AT, VR_EARLY_AT, VR_BIAS };

static void say(Probe *p, int status, const char *category, const char *text)
{
#ifdef PROBE_FMI2
    if (p->cb.logger) p->cb.logger(p->cb.componentEnvironment, p->name, (fmi2Status)status, category, "%s", text);
#else
    if (p->log) p->log(p->env, (fmi3Status)status, category, text);
#endif
}

static void reset(State *s)
{
    memset(s, 0, sizeof *s);
    s->r[VR_K] = 2.0;
    s->r[VR_FAIL_AT] = s->r[VR_TERMINATE_AT] = s->r[VR_EVENT_AT] = s->r[VR_EARLY_AT] = -1.0;
}

static void outputs(State *s)
{
    s->r[VR_Y] = s->r[VR_K] * s->r[VR_U] + s->r[VR_BIAS];
    s->count = s->n + s->steps;
}

static int reached(double at, double t) { return at >= 0.0 && t >= at - 1e-12; }

/* One step; returns 0 OK, 3 error; sets the flags. */
static int step(Probe *p, double t, double h, int *terminate, int *event, int *early, double *last)
{
    State *s = &p->s;
    double end = t + h;
    char text[160];
    *terminate = *event = *early = 0;
    *last = end;
    if (reached(s->r[VR_FAIL_AT], end)) {
        snprintf(text, sizeof text, "the step to t = %g fails as fail_at = %g asks", end, s->r[VR_FAIL_AT]);
        say(p, 3, "logStatusError", text);
        return 3;
    }
    if (reached(s->r[VR_EARLY_AT], end)) {
        *early = 1;
        *last = t + 0.5 * h;
        end = *last;
        h = 0.5 * h;
    }
    s->r[VR_X] += s->r[VR_U] * h;
    s->steps += 1;
    s->r[VR_TIME] = end;
    outputs(s);
    *terminate = reached(s->r[VR_TERMINATE_AT], end);
    *event = reached(s->r[VR_EVENT_AT], end);
    return 0;
}

static int exit_init(Probe *p)
{
    if (!isfinite(p->s.r[VR_K])) {
        say(p, 3, "logStatusError", "k must be finite");
        return 3;
    }
    outputs(&p->s);
    return 0;
}

static int known(unsigned vr, int kind)  /* kind 0 real, 1 int, 2 bool */
{
    if (kind == 1) return vr == VR_N || vr == VR_COUNT;
    if (kind == 2) return vr == VR_FLAG || vr == VR_FLAG_OUT;
    return vr < N_REALS && vr != VR_N && vr != VR_COUNT && vr != VR_FLAG && vr != VR_FLAG_OUT;
}

static int get_int(State *s, unsigned vr) { return vr == VR_N ? s->n : s->count; }
static int get_bool(State *s, unsigned vr) { return vr == VR_FLAG ? s->flag : !s->flag; }

static void *copy_state(const State *s)
{
    State *copy = malloc(sizeof *copy);
    if (copy) *copy = *s;
    return copy;
}

/* ====================================================================================== */
#ifdef PROBE_FMI2

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{ (void)n; (void)cats; ((Probe *)c)->logging = on; return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)guid; (void)resources; (void)visible;
    if (type != fmi2CoSimulation || functions == NULL) return NULL;
    Probe *p = calloc(1, sizeof *p);
    if (p == NULL) return NULL;
    reset(&p->s);
    snprintf(p->name, sizeof p->name, "%s", name ? name : "");
    p->cb = *functions;
    p->logging = loggingOn;
    return p;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1)
{ (void)td; (void)tol; (void)sd; (void)t1; ((Probe *)c)->s.r[VR_TIME] = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return (fmi2Status)exit_init(c); }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { reset(&((Probe *)c)->s); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Probe *p = c;
    for (size_t i = 0; i < nvr; i++) { if (!known(vr[i], 0)) return fmi2Error; value[i] = p->s.r[vr[i]]; }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    Probe *p = c;
    for (size_t i = 0; i < nvr; i++) { if (!known(vr[i], 1)) return fmi2Error; value[i] = get_int(&p->s, vr[i]); }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    Probe *p = c;
    for (size_t i = 0; i < nvr; i++) { if (!known(vr[i], 2)) return fmi2Error; value[i] = get_bool(&p->s, vr[i]); }
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{ (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Probe *p = c;
    for (size_t i = 0; i < nvr; i++) { if (!known(vr[i], 0)) return fmi2Error; p->s.r[vr[i]] = value[i]; }
    outputs(&p->s);
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    Probe *p = c;
    for (size_t i = 0; i < nvr; i++) { if (vr[i] != VR_N) return fmi2Error; p->s.n = value[i]; }
    outputs(&p->s);
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    Probe *p = c;
    for (size_t i = 0; i < nvr; i++) { if (vr[i] != VR_FLAG) return fmi2Error; p->s.flag = value[i] != 0; }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{ (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK; }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{ *state = copy_state(&((Probe *)c)->s); return *state ? fmi2OK : fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{ ((Probe *)c)->s = *(State *)state; return fmi2OK; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) { (void)c; free(*state); *state = NULL; return fmi2OK; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{ (void)c; (void)state; *size = sizeof(State); return fmi2OK; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{ (void)c; if (size < sizeof(State)) return fmi2Error; memcpy(bytes, state, sizeof(State)); return fmi2OK; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    (void)c;
    if (size != sizeof(State)) return fmi2Error;
    State *s = malloc(sizeof *s);
    if (s == NULL) return fmi2Error;
    memcpy(s, bytes, sizeof *s);
    *state = s;
    return fmi2OK;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{ (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{ (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error; }
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    int terminate, event, early;
    double last;
    (void)noSetPrior;
    int status = step(c, t, h, &terminate, &event, &early, &last);
    return status ? fmi2Error : fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)c; (void)s; (void)v; return fmi2Discard; }

/* ====================================================================================== */
#else

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance i, fmi3Boolean on, size_t n, const fmi3String cats[])
{ (void)n; (void)cats; ((Probe *)i)->logging = on; return fmi3OK; }

#ifndef PROBE_CS_ONLY  /* -DPROBE_CS_ONLY: without the model exchange and Scheduled Execution functions */
fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback log)
{ (void)name; (void)token; (void)resources; (void)visible; (void)loggingOn; (void)env; (void)log; return NULL; }
#endif

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference required[],
                                         size_t nRequired, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback update)
{
    (void)token; (void)resources; (void)visible; (void)required; (void)nRequired; (void)update;
    Probe *p = calloc(1, sizeof *p);
    if (p == NULL) return NULL;
    reset(&p->s);
    snprintf(p->name, sizeof p->name, "%s", name ? name : "");
    p->env = env;
    p->log = log;
    p->logging = loggingOn;
    if (eventModeUsed || earlyReturnAllowed) {  /* this probe offers neither */
        say(p, 3, "logStatusError", "event mode and early return are not supported");
        free(p);
        return NULL;
    }
    return p;
}

#ifndef PROBE_CS_ONLY
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                               fmi3ClockUpdateCallback clock, fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock)
{
    (void)name; (void)token; (void)resources; (void)visible; (void)loggingOn; (void)env; (void)log;
    (void)clock; (void)lock; (void)unlock;
    return NULL;
}
#endif

void fmi3FreeInstance(fmi3Instance i) { free(i); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance i, fmi3Boolean td, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean sd, fmi3Float64 t1)
{ (void)td; (void)tol; (void)sd; (void)t1; ((Probe *)i)->s.r[VR_TIME] = t0; return fmi3OK; }
fmi3Status fmi3ExitInitializationMode(fmi3Instance i) { return (fmi3Status)exit_init(i); }
fmi3Status fmi3EnterEventMode(fmi3Instance i) { (void)i; return fmi3Error; }
fmi3Status fmi3Terminate(fmi3Instance i) { (void)i; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance i) { reset(&((Probe *)i)->s); return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 v[], size_t nv)
{
    Probe *p = i;
    if (nv != nvr) return fmi3Error;
    for (size_t k = 0; k < nvr; k++) { if (!known(vr[k], 0)) return fmi3Error; v[k] = p->s.r[vr[k]]; }
    return fmi3OK;
}
fmi3Status fmi3GetInt32(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 v[], size_t nv)
{
    Probe *p = i;
    if (nv != nvr) return fmi3Error;
    for (size_t k = 0; k < nvr; k++) { if (!known(vr[k], 1)) return fmi3Error; v[k] = get_int(&p->s, vr[k]); }
    return fmi3OK;
}
fmi3Status fmi3GetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean v[], size_t nv)
{
    Probe *p = i;
    if (nv != nvr) return fmi3Error;
    for (size_t k = 0; k < nvr; k++) { if (!known(vr[k], 2)) return fmi3Error; v[k] = get_bool(&p->s, vr[k]); }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 v[], size_t nv)
{
    Probe *p = i;
    if (nv != nvr) return fmi3Error;
    for (size_t k = 0; k < nvr; k++) { if (!known(vr[k], 0)) return fmi3Error; p->s.r[vr[k]] = v[k]; }
    outputs(&p->s);
    return fmi3OK;
}
fmi3Status fmi3SetInt32(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 v[], size_t nv)
{
    Probe *p = i;
    if (nv != nvr) return fmi3Error;
    for (size_t k = 0; k < nvr; k++) { if (vr[k] != VR_N) return fmi3Error; p->s.n = v[k]; }
    outputs(&p->s);
    return fmi3OK;
}
fmi3Status fmi3SetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean v[], size_t nv)
{
    Probe *p = i;
    if (nv != nvr) return fmi3Error;
    for (size_t k = 0; k < nvr; k++) { if (vr[k] != VR_FLAG) return fmi3Error; p->s.flag = v[k]; }
    return fmi3OK;
}

/* The types this probe has no variables of: any call with references is an error. */
#define NO_VARIABLES(T) \
    fmi3Status fmi3Get##T(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3##T v[], size_t nv) \
    { (void)i; (void)vr; (void)v; (void)nv; return nvr ? fmi3Error : fmi3OK; } \
    fmi3Status fmi3Set##T(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const fmi3##T v[], size_t nv) \
    { (void)i; (void)vr; (void)v; (void)nv; return nvr ? fmi3Error : fmi3OK; }
NO_VARIABLES(Float32)
NO_VARIABLES(Int8)
NO_VARIABLES(UInt8)
NO_VARIABLES(Int16)
NO_VARIABLES(UInt16)
NO_VARIABLES(UInt32)
NO_VARIABLES(Int64)
NO_VARIABLES(UInt64)

fmi3Status fmi3GetString(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3String v[], size_t nv)
{ (void)i; (void)vr; (void)v; (void)nv; return nvr ? fmi3Error : fmi3OK; }
fmi3Status fmi3SetString(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const fmi3String v[], size_t nv)
{ (void)i; (void)vr; (void)v; (void)nv; return nvr ? fmi3Error : fmi3OK; }
fmi3Status fmi3GetBinary(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, size_t sizes[], fmi3Binary v[],
                         size_t nv)
{ (void)i; (void)vr; (void)sizes; (void)v; (void)nv; return nvr ? fmi3Error : fmi3OK; }
fmi3Status fmi3SetBinary(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const size_t sizes[],
                         const fmi3Binary v[], size_t nv)
{ (void)i; (void)vr; (void)sizes; (void)v; (void)nv; return nvr ? fmi3Error : fmi3OK; }
fmi3Status fmi3GetClock(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3Clock v[])
{ (void)i; (void)vr; (void)v; return nvr ? fmi3Error : fmi3OK; }
fmi3Status fmi3SetClock(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock v[])
{ (void)i; (void)vr; (void)v; return nvr ? fmi3Error : fmi3OK; }

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance i, fmi3ValueReference vr, size_t *n)
{ (void)i; (void)vr; (void)n; return fmi3Error; }
fmi3Status fmi3GetVariableDependencies(fmi3Instance i, fmi3ValueReference dependent, size_t ei[],
                                       fmi3ValueReference independents[], size_t ii[], fmi3DependencyKind kinds[],
                                       size_t n)
{ (void)i; (void)dependent; (void)ei; (void)independents; (void)ii; (void)kinds; (void)n; return fmi3Error; }

fmi3Status fmi3GetFMUState(fmi3Instance i, fmi3FMUState *state)
{ *state = copy_state(&((Probe *)i)->s); return *state ? fmi3OK : fmi3Error; }
fmi3Status fmi3SetFMUState(fmi3Instance i, fmi3FMUState state)
{ if (state == NULL) return fmi3Error; ((Probe *)i)->s = *(State *)state; return fmi3OK; }
fmi3Status fmi3FreeFMUState(fmi3Instance i, fmi3FMUState *state) { (void)i; free(*state); *state = NULL; return fmi3OK; }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance i, fmi3FMUState state, size_t *size)
{ (void)i; (void)state; *size = sizeof(State); return fmi3OK; }
fmi3Status fmi3SerializeFMUState(fmi3Instance i, fmi3FMUState state, fmi3Byte bytes[], size_t size)
{ (void)i; if (size < sizeof(State)) return fmi3Error; memcpy(bytes, state, sizeof(State)); return fmi3OK; }
fmi3Status fmi3DeserializeFMUState(fmi3Instance i, const fmi3Byte bytes[], size_t size, fmi3FMUState *state)
{
    (void)i;
    if (size != sizeof(State)) return fmi3Error;
    State *s = malloc(sizeof *s);
    if (s == NULL) return fmi3Error;
    memcpy(s, bytes, sizeof *s);
    *state = s;
    return fmi3OK;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance i, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns,
                                        fmi3Float64 r[], size_t nr)
{ (void)i; (void)u; (void)nu; (void)k; (void)nk; (void)s; (void)ns; (void)r; (void)nr; return fmi3Error; }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance i, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns,
                                    fmi3Float64 r[], size_t nr)
{ (void)i; (void)u; (void)nu; (void)k; (void)nk; (void)s; (void)ns; (void)r; (void)nr; return fmi3Error; }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance i) { (void)i; return fmi3Error; }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance i) { (void)i; return fmi3Error; }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[],
                                  fmi3IntervalQualifier q[])
{ (void)i; (void)vr; (void)n; (void)v; (void)q; return fmi3Error; }
fmi3Status fmi3GetIntervalFraction(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[],
                                   fmi3UInt64 r[], fmi3IntervalQualifier q[])
{ (void)i; (void)vr; (void)n; (void)c; (void)r; (void)q; return fmi3Error; }
fmi3Status fmi3GetShiftDecimal(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[])
{ (void)i; (void)vr; (void)n; (void)s; return fmi3Error; }
fmi3Status fmi3GetShiftFraction(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[], fmi3UInt64 r[])
{ (void)i; (void)vr; (void)n; (void)c; (void)r; return fmi3Error; }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance i, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[])
{ (void)i; (void)vr; (void)n; (void)v; return fmi3Error; }
fmi3Status fmi3SetIntervalFraction(fmi3Instance i, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[],
                                   const fmi3UInt64 r[])
{ (void)i; (void)vr; (void)n; (void)c; (void)r; return fmi3Error; }
fmi3Status fmi3SetShiftDecimal(fmi3Instance i, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s[])
{ (void)i; (void)vr; (void)n; (void)s; return fmi3Error; }
fmi3Status fmi3SetShiftFraction(fmi3Instance i, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[],
                                const fmi3UInt64 r[])
{ (void)i; (void)vr; (void)n; (void)c; (void)r; return fmi3Error; }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance i) { (void)i; return fmi3Error; }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance i, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c, fmi3Boolean *d,
                                    fmi3Boolean *e, fmi3Float64 *f)
{ (void)i; (void)a; (void)b; (void)c; (void)d; (void)e; (void)f; return fmi3Error; }
#ifndef PROBE_CS_ONLY
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance i) { (void)i; return fmi3Error; }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance i, fmi3Boolean no, fmi3Boolean *a, fmi3Boolean *b)
{ (void)i; (void)no; (void)a; (void)b; return fmi3Error; }
fmi3Status fmi3SetTime(fmi3Instance i, fmi3Float64 t) { (void)i; (void)t; return fmi3Error; }
fmi3Status fmi3SetContinuousStates(fmi3Instance i, const fmi3Float64 x[], size_t n)
{ (void)i; (void)x; (void)n; return fmi3Error; }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance i, fmi3Float64 d[], size_t n)
{ (void)i; (void)d; (void)n; return fmi3Error; }
fmi3Status fmi3GetEventIndicators(fmi3Instance i, fmi3Float64 e[], size_t n) { (void)i; (void)e; (void)n; return fmi3Error; }
fmi3Status fmi3GetContinuousStates(fmi3Instance i, fmi3Float64 x[], size_t n) { (void)i; (void)x; (void)n; return fmi3Error; }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance i, fmi3Float64 x[], size_t n)
{ (void)i; (void)x; (void)n; return fmi3Error; }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance i, size_t *n) { (void)i; *n = 0; return fmi3OK; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance i, size_t *n) { (void)i; *n = 0; return fmi3OK; }
#endif
fmi3Status fmi3EnterStepMode(fmi3Instance i) { (void)i; return fmi3OK; }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 o[],
                                    fmi3Float64 v[], size_t nv)
{ (void)i; (void)vr; (void)nvr; (void)o; (void)v; (void)nv; return fmi3Error; }
fmi3Status fmi3DoStep(fmi3Instance i, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior, fmi3Boolean *event,
                      fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last)
{
    int term, ev, ea;
    double at;
    (void)noSetPrior;
    int status = step(i, t, h, &term, &ev, &ea, &at);
    *event = ev;
    *terminate = term;
    *early = ea;
    *last = at;
    return status ? fmi3Error : fmi3OK;
}
#ifndef PROBE_CS_ONLY
fmi3Status fmi3ActivateModelPartition(fmi3Instance i, fmi3ValueReference clock, fmi3Float64 t)
{ (void)i; (void)clock; (void)t; return fmi3Error; }
#endif

#endif
