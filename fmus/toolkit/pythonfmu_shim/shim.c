/*
 * Loader shim of tora-cosim's pythonfmu FMUs: binaries/linux64/<id>.so.
 *
 * pythonfmu's own library (shipped beside this one as <id>_pythonfmu.so) calls
 * CPython but is deliberately not linked against libpython (pythonfmu 0.7.0,
 * pythonfmu/pythonfmu-export/src/CMakeLists.txt: "on linux, dont link!"), so it
 * works only in a process that already has the interpreter's symbols: a Python
 * host, or a native host started with libpython in LD_PRELOAD.  Anywhere else the
 * host crashes or fails while loading the FMU.
 *
 * This library is what the host loads.  At fmi2Instantiate it
 *   1. uses the interpreter of the process if there is one (a Python host: never a
 *      second libpython in one process), else dlopen()s libpython with
 *      RTLD_NOW | RTLD_GLOBAL from $TORA_COSIM_LIBPYTHON or, if that is unset, from
 *      the path the build recorded (SHIM_LIBPYTHON, the building interpreter's);
 *   2. dlopen()s pythonfmu's library from its own folder and forwards every FMI 2.0
 *      co-simulation function to it.
 * Where that fails, fmi2Instantiate returns NULL after one message through the
 * host's logger saying what is missing and how to provide it.
 *
 * On the way through it also
 *   - reports a failed step as fmi2Error: pythonfmu's fmi2DoStep returns
 *     fmi2Discard when do_step returns false (cppfmu/fmi_functions.cpp), which
 *     tells a master it may retry with a smaller step; our slaves fail only for good;
 *   - refuses a communication step whose time or size is not finite, or whose size is
 *     negative (pythonfmu hands it to the slave, and the controllers step on);
 *   - keeps the FMI 2.0 co-simulation state machine, which pythonfmu does not: a
 *     call in a mode the standard forbids it in (MODES_ below, FMI 2.0.4 section
 *     4.2.4) returns fmi2Error after one message and does not reach pythonfmu;
 *   - answers fmi2Fatal to every call on an instance that returned fmi2Fatal, and
 *     skips its fmi2FreeInstance (its memory is lost): FMI 2.0 allows no call after
 *     fmi2Fatal, and pythonfmu reports every Python exception as fmi2Fatal after
 *     releasing the slave's Python objects without forgetting them
 *     (PySlaveInstance.cpp handle_py_exception -> cleanPyObject in
 *     PySlaveInstance.hpp): later calls use released objects (after a refused
 *     parameter the instance even steps on with fmi2OK) and fmi2FreeInstance
 *     releases them a second time;
 *   - hands pythonfmu a resource location it can read, and refuses one that is not
 *     this FMU's resources folder with a message: pythonfmu only strips a literal
 *     "file://" and decodes only "%20" (PySlaveInstance.cpp,
 *     CppfmuInstantiateSlave), and a folder without its slavemodule.txt crashes
 *     the host (a segmentation fault on the constructor's error path, observed in
 *     tests/fmu/test_native_hosts.py), so "file:/path", "file://localhost/path", a
 *     "%23" or a wrong folder would each crash it.  A folder whose path holds a
 *     literal "%20" cannot be written so that pythonfmu reads it back, nor can a
 *     non-ASCII one in a host with the C locale (the embedded interpreter decodes
 *     file names as ASCII): such a folder is handed over as /proc/self/fd/<n> of a
 *     descriptor the shim holds open on the folder until fmi2FreeInstance;
 *   - logs pythonfmu's messages safely: pythonfmu passes its text (which holds the
 *     instance name and the slave's words) as the logger's *format* and sends
 *     "Fatal py exception" messages with no category (cppfmu's Logger::Log via
 *     PySlaveInstance.cpp), so a '%' in an instance name crashed any host that
 *     formats with varargs, as FMI 2.0 requires hosts to.  Each instance gets the
 *     shim's logger, which doubles every '%' and names the category of the status;
 *   - refuses an instance name that is not UTF-8 (pythonfmu would hand Python a
 *     NULL string), and a GUID that is not the FMU's (SHIM_GUID; pythonfmu checks none).
 * Calls before a successful fmi2Instantiate return fmi2Error (fmi2GetVersion and
 * fmi2GetTypesPlatform answer without loading anything).  The handle the host gets is
 * the shim's (instance.h); location.c makes the resource location, logging.c the
 * messages.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"
#include "instance.h"

#ifndef SHIM_LIBPYTHON
#error "compile with -DSHIM_LIBPYTHON=\"/path/to/libpython3.X.so.1.0\""
#endif
#ifndef SHIM_REAL_LIBRARY
#error "compile with -DSHIM_REAL_LIBRARY=\"<id>_pythonfmu.so\""
#endif
#if !defined(SHIM_GUID) || !defined(SHIM_MODEL)
#error "compile with -DSHIM_GUID=\"<the FMU's guid>\" -DSHIM_MODEL=\"<id>\""
#endif

#define LIBPYTHON_VARIABLE "TORA_COSIM_LIBPYTHON"

/* Every function forwarded to pythonfmu's library. */
#define FORWARDED(X)                                                                        \
    X(SetDebugLogging) X(Instantiate) X(FreeInstance) X(SetupExperiment)                    \
    X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset)              \
    X(GetReal) X(GetInteger) X(GetBoolean) X(GetString)                                     \
    X(SetReal) X(SetInteger) X(SetBoolean) X(SetString)                                     \
    X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate)                                           \
    X(SerializedFMUstateSize) X(SerializeFMUstate) X(DeSerializeFMUstate)                   \
    X(GetDirectionalDerivative) X(SetRealInputDerivatives) X(GetRealOutputDerivatives)      \
    X(DoStep) X(CancelStep)                                                                 \
    X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

#define DECLARE(name) static fmi2##name##TYPE *real_##name;
FORWARDED(DECLARE)

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static int loaded;

static void anchor(void) {}

/* The folder of this library, with a trailing '/', or "" if unknown. */
static void own_folder(char *out, size_t size)
{
    Dl_info info;
    out[0] = '\0';
    if (dladdr((void *)&anchor, &info) && info.dli_fname) {
        const char *slash = strrchr(info.dli_fname, '/');
        if (slash && (size_t)(slash - info.dli_fname + 2) <= size) {
            memcpy(out, info.dli_fname, (size_t)(slash - info.dli_fname + 1));
            out[slash - info.dli_fname + 1] = '\0';
        }
    }
}

/* Make the interpreter and pythonfmu's library available; 0 and a message if not. */
static int load_runtime(char *problem, size_t size)
{
    char path[4096];
    void *handle;
    const char *missing = NULL;

    if (loaded)
        return 1;
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        const char *chosen = getenv(LIBPYTHON_VARIABLE);
        const char *origin = LIBPYTHON_VARIABLE;
        if (chosen == NULL || chosen[0] == '\0') {
            chosen = SHIM_LIBPYTHON;
            origin = "recorded at build time";
        }
        if (chosen[0] == '\0') {
            snprintf(problem, size,
                     "this FMU runs Python inside and the process has none: set %s to the path of a shared "
                     "libpython (the building Python had none to record)",
                     LIBPYTHON_VARIABLE);
            return 0;
        }
        if (dlopen(chosen, RTLD_NOW | RTLD_GLOBAL) == NULL) {
            snprintf(problem, size,
                     "this FMU runs Python inside and cannot load libpython %s (%s): %s; set %s to the "
                     "path of a shared libpython (the FMU was built with %s)",
                     chosen, origin, dlerror(), LIBPYTHON_VARIABLE, SHIM_LIBPYTHON);
            return 0;
        }
    }
    own_folder(path, sizeof path);
    strncat(path, SHIM_REAL_LIBRARY, sizeof path - strlen(path) - 1);
    handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (handle == NULL) {
        snprintf(problem, size, "cannot load pythonfmu's library of this FMU: %s", dlerror());
        return 0;
    }
#define RESOLVE(name)                                                                       \
    *(void **)(&real_##name) = dlsym(handle, "fmi2" #name);                                 \
    if (real_##name == NULL && missing == NULL)                                             \
        missing = "fmi2" #name;
    FORWARDED(RESOLVE)
    if (missing != NULL) {
        snprintf(problem, size, "pythonfmu's library %s has no function %s", path, missing);
        return 0;
    }
    loaded = 1;
    return 1;
}

/* -- the modes each call is allowed in (FMI 2.0.4, table of section 4.2.4) ----------------- */
#define LIVE (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED | MODE_ERROR)
#define MODES_SetDebugLogging LIVE
#define MODES_SetupExperiment MODE_INSTANTIATED
#define MODES_EnterInitializationMode MODE_INSTANTIATED
#define MODES_ExitInitializationMode MODE_INITIALIZATION
#define MODES_Terminate (MODE_STEP_COMPLETE | MODE_STEP_FAILED)
#define MODES_Reset LIVE
#define MODES_Get (MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED | MODE_ERROR)
#define MODES_Set (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE)
#define MODES_FMUstate LIVE
/* FMI 2.0.4, 2.1.3 on fmi2Error: a state to restore must have been taken "in non-erroneous state". */
#define MODES_GetFMUstate (LIVE & ~MODE_ERROR)
#define MODES_GetDirectionalDerivative (MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED)
#define MODES_SetRealInputDerivatives (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE)
#define MODES_GetRealOutputDerivatives (MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED)
#define MODES_DoStep MODE_STEP_COMPLETE
#define MODES_CancelStep 0 /* only while an asynchronous step is in progress: never here */
#define MODES_Status (MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED)

#define SHIM_MAGIC 0x70fa51e2u

const char *mode_name(int mode)
{
    switch (mode) {
    case MODE_INSTANTIATED: return "instantiated";
    case MODE_INITIALIZATION: return "initialization mode";
    case MODE_STEP_COMPLETE: return "step complete";
    case MODE_STEP_FAILED: return "step failed";
    case MODE_TERMINATED: return "terminated";
    default: return "error";
    }
}

/* The instance behind a handle if the call may go on; else NULL and *refusal is the
 * answer: fmi2Error (after one message if the mode forbids the call) or fmi2Fatal. */
static ShimInstance *admit(fmi2Component c, const char *function, int allowed, fmi2Status *refusal)
{
    ShimInstance *s = c;
    char text[512];
    *refusal = fmi2Error;
    if (!loaded || s == NULL || s->magic != SHIM_MAGIC)
        return NULL;
    if (s->fatal) {
        *refusal = fmi2Fatal;
        return NULL;
    }
    if ((s->mode & allowed) == 0) {
        snprintf(text, sizeof text, "%s: %s must not be called in %s", s->name, function, mode_name(s->mode));
        report(&s->host, s->name, text);
        return NULL;
    }
    s->call = function;
    s->messages_before = s->messages;
    return s;
}

/* A status of pythonfmu's, with what it means for the mode.  pythonfmu fails some calls
 * without a word (those it does not implement, and any when debug logging is off):
 * the host is then told which call failed. */
static fmi2Status settle(ShimInstance *s, fmi2Status status)
{
    if (status >= fmi2Error && s->messages == s->messages_before) {
        char text[512];
        snprintf(text, sizeof text, "%s: %s returned %s (pythonfmu gave no reason)", s->name, s->call,
                 status == fmi2Fatal ? "fmi2Fatal" : "fmi2Error");
        report(&s->host, s->name, text);
    }
    if (status == fmi2Fatal)
        s->fatal = 1;
    else if (status == fmi2Error)
        s->mode = MODE_ERROR;
    return status;
}

/* settle(), and on success the mode the call leads to. */
static fmi2Status advance(ShimInstance *s, fmi2Status status, int next)
{
    if (status == fmi2OK || status == fmi2Warning)
        s->mode = next;
    return settle(s, status);
}

#define ADMIT(c, function, allowed)                                                         \
    fmi2Status refusal;                                                                     \
    ShimInstance *s = admit(c, "fmi2" #function, allowed, &refusal);                        \
    if (s == NULL)                                                                          \
        return refusal;

static void free_instance(ShimInstance *s)
{
    while (s->states != NULL) {
        SavedState *next = s->states->next;
        free(s->states);
        s->states = next;
    }
    if (s->folder_fd >= 0)
        close(s->folder_fd);
    s->magic = 0;
    free(s->name);
    free(s);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    char problem[6144];
    char *location;
    ShimInstance *s;
    int ready;

    if (instanceName == NULL || !is_utf8(instanceName)) {
        report(functions, NULL, "fmi2Instantiate: the instance name is missing or not UTF-8");
        return NULL;
    }
    if (functions == NULL || fmuGUID == NULL) {
        report(functions, instanceName, "fmi2Instantiate: no callback functions or no GUID");
        return NULL;
    }
    if (strcmp(fmuGUID, SHIM_GUID) != 0) { /* pythonfmu checks none */
        snprintf(problem, sizeof problem, "%s: wrong GUID: this binary belongs to %s with GUID %s, not %.200s",
                 instanceName, SHIM_MODEL, SHIM_GUID, fmuGUID);
        report(functions, instanceName, problem);
        return NULL;
    }
    pthread_mutex_lock(&lock);
    ready = load_runtime(problem, sizeof problem);
    pthread_mutex_unlock(&lock);
    if (!ready) {
        report(functions, instanceName, problem);
        return NULL;
    }
    s = calloc(1, sizeof *s);
    if (s == NULL || (s->name = strdup(instanceName)) == NULL) {
        free(s);
        report(functions, instanceName, "fmi2Instantiate: out of memory");
        return NULL;
    }
    location = pythonfmu_location(fmuResourceLocation, &s->folder_fd, problem, sizeof problem);
    if (location == NULL) {
        report(functions, instanceName, problem);
        free_instance(s);
        return NULL;
    }
    s->magic = SHIM_MAGIC;
    s->mode = MODE_INSTANTIATED;
    s->host = *functions;
    s->ours = *functions;
    s->ours.logger = wrapped_logger;
    s->ours.componentEnvironment = s;
    s->real = real_Instantiate(instanceName, fmuType, fmuGUID, location, &s->ours, visible, loggingOn);
    free(location);
    if (s->real == NULL) {
        free_instance(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    ShimInstance *s = c;
    if (!loaded || s == NULL || s->magic != SHIM_MAGIC)
        return;
    if (s->fatal)
        return; /* after fmi2Fatal the instance is left alone: its memory (and this record,
                 * which pythonfmu may still hold) is lost */
    real_FreeInstance(s->real);
    free_instance(s);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    ADMIT(c, SetDebugLogging, MODES_SetDebugLogging)
    return settle(s, real_SetDebugLogging(s->real, loggingOn, nCategories, categories));
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ADMIT(c, SetupExperiment, MODES_SetupExperiment)
    return settle(s, real_SetupExperiment(s->real, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime));
}

#define TRANSITION(name, next)                                                              \
    fmi2Status fmi2##name(fmi2Component c)                                                  \
    {                                                                                       \
        ADMIT(c, name, MODES_##name)                                                        \
        return advance(s, real_##name(s->real), next);                                      \
    }
TRANSITION(EnterInitializationMode, MODE_INITIALIZATION)
TRANSITION(ExitInitializationMode, MODE_STEP_COMPLETE)
TRANSITION(Terminate, MODE_TERMINATED)
TRANSITION(Reset, MODE_INSTANTIATED)

fmi2Status fmi2CancelStep(fmi2Component c)
{
    ADMIT(c, CancelStep, MODES_CancelStep)
    return settle(s, real_CancelStep(s->real));
}

#define VALUES(name, type, qualifier, allowed)                                              \
    fmi2Status fmi2##name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,       \
                          qualifier type value[])                                           \
    {                                                                                       \
        ADMIT(c, name, allowed)                                                             \
        return settle(s, real_##name(s->real, vr, nvr, value));                             \
    }
VALUES(GetReal, fmi2Real, , MODES_Get)
VALUES(GetInteger, fmi2Integer, , MODES_Get)
VALUES(GetBoolean, fmi2Boolean, , MODES_Get)
VALUES(GetString, fmi2String, , MODES_Get)
VALUES(SetReal, fmi2Real, const, MODES_Set)
VALUES(SetInteger, fmi2Integer, const, MODES_Set)
VALUES(SetBoolean, fmi2Boolean, const, MODES_Set)
VALUES(SetString, fmi2String, const, MODES_Set)

/* -- FMU states: each remembers the mode it was taken in, and restores it ------------------ */
static SavedState **saved(ShimInstance *s, fmi2FMUstate state)
{
    SavedState **link = &s->states;
    while (*link != NULL && (*link)->state != state)
        link = &(*link)->next;
    return link;
}

static fmi2Status remember(ShimInstance *s, fmi2Status status, fmi2FMUstate state, int mode)
{
    SavedState *entry;
    if (status > fmi2Warning || state == NULL)
        return settle(s, status);
    entry = *saved(s, state);
    if (entry == NULL) {
        entry = calloc(1, sizeof *entry);
        if (entry == NULL) {
            report(&s->host, s->name, "fmi2GetFMUstate: out of memory");
            return fmi2Error;
        }
        entry->state = state;
        entry->next = s->states;
        s->states = entry;
    }
    entry->mode = mode;
    return status;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    ADMIT(c, GetFMUstate, MODES_GetFMUstate)
    if (state == NULL)
        return settle(s, real_GetFMUstate(s->real, state));
    return remember(s, real_GetFMUstate(s->real, state), *state, s->mode);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    SavedState *entry;
    ADMIT(c, SetFMUstate, MODES_FMUstate)
    entry = *saved(s, state);
    return advance(s, real_SetFMUstate(s->real, state), entry != NULL ? entry->mode : MODE_STEP_COMPLETE);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    ADMIT(c, FreeFMUstate, MODES_FMUstate)
    if (state != NULL && *state != NULL) {
        SavedState **link = saved(s, *state);
        if (*link != NULL) {
            SavedState *entry = *link;
            *link = entry->next;
            free(entry);
        }
    }
    return settle(s, real_FreeFMUstate(s->real, state));
}

/* Serialized states carry their mode in one byte ahead of pythonfmu's bytes. */
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    fmi2Status status;
    ADMIT(c, SerializedFMUstateSize, MODES_FMUstate)
    status = settle(s, real_SerializedFMUstateSize(s->real, state, size));
    if (status <= fmi2Warning && size != NULL)
        *size += 1;
    return status;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    SavedState *entry;
    ADMIT(c, SerializeFMUstate, MODES_FMUstate)
    if (bytes == NULL || size < 1) {
        report(&s->host, s->name, "fmi2SerializeFMUstate: no room for the state");
        return fmi2Error;
    }
    entry = *saved(s, state);
    bytes[0] = (fmi2Byte)(entry != NULL ? entry->mode : MODE_STEP_COMPLETE);
    return settle(s, real_SerializeFMUstate(s->real, state, bytes + 1, size - 1));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    int mode;
    ADMIT(c, DeSerializeFMUstate, MODES_FMUstate)
    mode = bytes != NULL && size >= 1 ? (unsigned char)bytes[0] : 0;
    if (state == NULL || (mode & LIVE) == 0 || (mode & (mode - 1)) != 0) {
        report(&s->host, s->name, "fmi2DeSerializeFMUstate: these bytes are not a state of this FMU");
        return fmi2Error;
    }
    return remember(s, real_DeSerializeFMUstate(s->real, bytes + 1, size - 1, state), *state, mode);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknowns[], size_t nUnknown,
                                        const fmi2ValueReference knowns[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    ADMIT(c, GetDirectionalDerivative, MODES_GetDirectionalDerivative)
    return settle(s, real_GetDirectionalDerivative(s->real, unknowns, nUnknown, knowns, nKnown, dvKnown, dvUnknown));
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    ADMIT(c, SetRealInputDerivatives, MODES_SetRealInputDerivatives)
    return settle(s, real_SetRealInputDerivatives(s->real, vr, nvr, order, value));
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    ADMIT(c, GetRealOutputDerivatives, MODES_GetRealOutputDerivatives)
    return settle(s, real_GetRealOutputDerivatives(s->real, vr, nvr, order, value));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    fmi2Status status;
    ADMIT(c, DoStep, MODES_DoStep)
    if (!isfinite(currentCommunicationPoint) || !isfinite(communicationStepSize) || communicationStepSize < 0.0) {
        char text[512];  /* pythonfmu's controllers would step on (fmus/toolkit/native/instance.c checks the same) */
        snprintf(text, sizeof text, "%s: the communication step from t = %.17g by %.17g s is refused: its time and "
                 "step size must be finite, the step size not negative", s->name, currentCommunicationPoint,
                 communicationStepSize);
        report(&s->host, s->name, text);
        s->mode = MODE_ERROR;
        return fmi2Error;
    }
    status = real_DoStep(s->real, currentCommunicationPoint, communicationStepSize,
                         noSetFMUStatePriorToCurrentCommunicationPoint);
    return settle(s, status == fmi2Discard ? fmi2Error : status);
}

#define STATUS(name, type)                                                                  \
    fmi2Status fmi2##name(fmi2Component c, const fmi2StatusKind kind, type *value)          \
    {                                                                                       \
        ADMIT(c, name, MODES_Status)                                                        \
        return settle(s, real_##name(s->real, kind, value));                                \
    }
STATUS(GetStatus, fmi2Status)
STATUS(GetRealStatus, fmi2Real)
STATUS(GetIntegerStatus, fmi2Integer)
STATUS(GetBooleanStatus, fmi2Boolean)
STATUS(GetStringStatus, fmi2String)
