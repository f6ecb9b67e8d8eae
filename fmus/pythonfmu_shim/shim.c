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
 *     tests/test_native_hosts.py), so "file:/path", "file://localhost/path", a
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
 *     NULL string).
 * Calls before a successful fmi2Instantiate return fmi2Error (fmi2GetVersion and
 * fmi2GetTypesPlatform answer without loading anything).
 */
#define _GNU_SOURCE
#include <ctype.h>
#include <dlfcn.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"
#include "logging.h"

#ifndef SHIM_LIBPYTHON
#error "compile with -DSHIM_LIBPYTHON=\"/path/to/libpython3.X.so.1.0\""
#endif
#ifndef SHIM_REAL_LIBRARY
#error "compile with -DSHIM_REAL_LIBRARY=\"<id>_pythonfmu.so\""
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

/* Instances that returned fmi2Fatal (few; a linear list is enough). */
static fmi2Component *fatal;
static size_t fatal_count, fatal_capacity;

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

/* 1 if text is valid UTF-8 (pythonfmu hands such strings to PyUnicode_FromString). */
static int is_utf8(const char *text)
{
    const unsigned char *s = (const unsigned char *)text;
    while (*s) {
        size_t extra = *s < 0x80 ? 0 : (*s >> 5) == 0x6 ? 1 : (*s >> 4) == 0xE ? 2 : (*s >> 3) == 0x1E ? 3 : 9;
        if (extra == 9 || (extra == 1 && *s < 0xC2))
            return 0;
        for (size_t k = 1; k <= extra; k++)
            if ((s[k] & 0xC0) != 0x80)
                return 0;
        s += extra + 1;
    }
    return 1;
}

/* 1 if pythonfmu reads the folder back as written: no "%20" (it would become a space)
 * and ASCII only (an interpreter embedded in a host with the C locale decodes file
 * names as ASCII, and cannot import from a non-ASCII folder). */
static int pythonfmu_reads_back(const char *folder)
{
    if (strstr(folder, "%20") != NULL)
        return 0;
    for (const unsigned char *s = (const unsigned char *)folder; *s; s++)
        if (*s >= 0x80)
            return 0;
    return 1;
}

static int is_fatal(fmi2Component c)
{
    int found = 0;
    pthread_mutex_lock(&lock);
    for (size_t i = 0; i < fatal_count && !found; i++)
        found = fatal[i] == c;
    pthread_mutex_unlock(&lock);
    return found;
}

static fmi2Status after(fmi2Component c, fmi2Status status)
{
    if (status == fmi2Fatal && !is_fatal(c)) {
        pthread_mutex_lock(&lock);
        if (fatal_count == fatal_capacity) {
            size_t capacity = fatal_capacity ? 2 * fatal_capacity : 8;
            fmi2Component *grown = realloc(fatal, capacity * sizeof *grown);
            if (grown != NULL) {
                fatal = grown;
                fatal_capacity = capacity;
            }
        }
        if (fatal_count < fatal_capacity)
            fatal[fatal_count++] = c;
        pthread_mutex_unlock(&lock);
    }
    return status;
}

/* Forget an instance that is being freed; 1 if it had returned fmi2Fatal. */
static int forget(fmi2Component c)
{
    int found = 0;
    pthread_mutex_lock(&lock);
    for (size_t i = 0; i < fatal_count; i++) {
        if (fatal[i] == c) {
            fatal[i] = fatal[--fatal_count];
            found = 1;
            break;
        }
    }
    pthread_mutex_unlock(&lock);
    return found;
}

/* The folder a file URI (any of its forms, %XX decoded) or a plain path names;
 * NULL for anything else.  Free it. */
static char *resource_folder(const char *uri)
{
    const char *path;
    char *out;
    size_t j = 0;
    if (uri == NULL)
        return NULL;
    if (strncmp(uri, "file://localhost/", 17) == 0)
        path = uri + 16;
    else if (strncmp(uri, "file:///", 8) == 0)
        path = uri + 7;
    else if (strncmp(uri, "file:/", 6) == 0 && uri[6] != '/')
        path = uri + 5;
    else if (uri[0] == '/')
        return strdup(uri); /* not a URI, but some hosts pass the path itself */
    else
        return NULL;
    out = malloc(strlen(path) + 1);
    if (out == NULL)
        return NULL;
    for (size_t i = 0; path[i] != '\0'; i++) {
        unsigned int byte;
        if (path[i] == '%' && isxdigit((unsigned char)path[i + 1]) && isxdigit((unsigned char)path[i + 2]) &&
            sscanf(path + i + 1, "%2x", &byte) == 1) {
            out[j++] = (char)byte;
            i += 2;
        } else {
            out[j++] = path[i];
        }
    }
    out[j] = '\0';
    return out;
}

/* "file://<folder>" for pythonfmu, or NULL and a message if the folder is not usable.
 * pythonfmu 0.7.0 strips "file://" and replaces every "%20" by a space, so a folder
 * it would not read back is named by a descriptor the shim opens on it:
 * *folder_fd is that descriptor, or -1. */
static char *pythonfmu_location(const char *uri, int *folder_fd, char *problem, size_t size)
{
    char *folder = resource_folder(uri);
    char *location, *marker;
    *folder_fd = -1;
    if (folder == NULL) {
        snprintf(problem, size, "fmuResourceLocation %s is not a file URI of the FMU's resources folder",
                 uri ? uri : "(none)");
        return NULL;
    }
    marker = malloc(strlen(folder) + sizeof "/slavemodule.txt");
    location = malloc(strlen(folder) + sizeof "file:///proc/self/fd/2147483647");
    if (marker == NULL || location == NULL) {
        snprintf(problem, size, "out of memory");
        free(folder), free(marker), free(location);
        return NULL;
    }
    sprintf(marker, "%s/slavemodule.txt", folder);
    if (access(marker, R_OK) != 0) {
        snprintf(problem, size, "fmuResourceLocation %s: %s is not this FMU's resources folder (no slavemodule.txt)",
                 uri, folder);
        free(location);
        location = NULL;
    } else if (!pythonfmu_reads_back(folder)) {
        *folder_fd = open(folder, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (*folder_fd < 0) {
            snprintf(problem, size, "fmuResourceLocation %s: cannot open the folder %s", uri, folder);
            free(location);
            location = NULL;
        } else {
            sprintf(location, "file:///proc/self/fd/%d", *folder_fd);
        }
    } else {
        sprintf(location, "file://%s", folder);
    }
    free(folder);
    free(marker);
    return location;
}

#define GUARD(c)                                                                            \
    if (!loaded || (c) == NULL)                                                             \
        return fmi2Error;                                                                   \
    if (is_fatal(c))                                                                        \
        return fmi2Fatal;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    char problem[6144];
    char *location;
    fmi2Component c;
    Wrapper *wrapper;
    int ready, folder_fd;

    if (instanceName == NULL || !is_utf8(instanceName)) {
        report(functions, NULL, "fmi2Instantiate: the instance name is missing or not UTF-8");
        return NULL;
    }
    if (functions == NULL || fmuGUID == NULL) {
        report(functions, instanceName, "fmi2Instantiate: no callback functions or no GUID");
        return NULL;
    }
    pthread_mutex_lock(&lock);
    ready = load_runtime(problem, sizeof problem);
    pthread_mutex_unlock(&lock);
    if (!ready) {
        report(functions, instanceName, problem);
        return NULL;
    }
    location = pythonfmu_location(fmuResourceLocation, &folder_fd, problem, sizeof problem);
    if (location == NULL) {
        report(functions, instanceName, problem);
        return NULL;
    }
    wrapper = new_wrapper(functions);
    if (wrapper == NULL) {
        free(location);
        if (folder_fd >= 0)
            close(folder_fd);
        report(functions, instanceName, "fmi2Instantiate: out of memory");
        return NULL;
    }
    wrapper->folder_fd = folder_fd;
    c = real_Instantiate(instanceName, fmuType, fmuGUID, location, &wrapper->ours, visible, loggingOn);
    free(location);
    if (c == NULL)
        free_wrapper(wrapper);
    else
        remember_wrapper(wrapper, c);
    return c;
}

void fmi2FreeInstance(fmi2Component c)
{
    Wrapper *wrapper;
    if (!loaded || c == NULL)
        return;
    wrapper = take_wrapper(c);
    if (forget(c))
        return; /* after fmi2Fatal the instance is left alone: its memory (and the wrapper
                 * pythonfmu may still hold) is lost */
    real_FreeInstance(c);
    if (wrapper != NULL)
        free_wrapper(wrapper);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    GUARD(c)
    return after(c, real_SetDebugLogging(c, loggingOn, nCategories, categories));
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    GUARD(c)
    return after(c, real_SetupExperiment(c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime));
}

#define NO_ARGUMENTS(name)                                                                  \
    fmi2Status fmi2##name(fmi2Component c)                                                  \
    {                                                                                       \
        GUARD(c)                                                                            \
        return after(c, real_##name(c));                                                    \
    }
NO_ARGUMENTS(EnterInitializationMode)
NO_ARGUMENTS(ExitInitializationMode)
NO_ARGUMENTS(Terminate)
NO_ARGUMENTS(Reset)
NO_ARGUMENTS(CancelStep)

#define VALUES(name, type, qualifier)                                                       \
    fmi2Status fmi2##name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,       \
                          qualifier type value[])                                           \
    {                                                                                       \
        GUARD(c)                                                                            \
        return after(c, real_##name(c, vr, nvr, value));                                    \
    }
VALUES(GetReal, fmi2Real, )
VALUES(GetInteger, fmi2Integer, )
VALUES(GetBoolean, fmi2Boolean, )
VALUES(GetString, fmi2String, )
VALUES(SetReal, fmi2Real, const)
VALUES(SetInteger, fmi2Integer, const)
VALUES(SetBoolean, fmi2Boolean, const)
VALUES(SetString, fmi2String, const)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    GUARD(c)
    return after(c, real_GetFMUstate(c, state));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    GUARD(c)
    return after(c, real_SetFMUstate(c, state));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    GUARD(c)
    return after(c, real_FreeFMUstate(c, state));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    GUARD(c)
    return after(c, real_SerializedFMUstateSize(c, state, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    GUARD(c)
    return after(c, real_SerializeFMUstate(c, state, bytes, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    GUARD(c)
    return after(c, real_DeSerializeFMUstate(c, bytes, size, state));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknowns[], size_t nUnknown,
                                        const fmi2ValueReference knowns[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    GUARD(c)
    return after(c, real_GetDirectionalDerivative(c, unknowns, nUnknown, knowns, nKnown, dvKnown, dvUnknown));
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    GUARD(c)
    return after(c, real_SetRealInputDerivatives(c, vr, nvr, order, value));
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    GUARD(c)
    return after(c, real_GetRealOutputDerivatives(c, vr, nvr, order, value));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    fmi2Status status;
    GUARD(c)
    status = real_DoStep(c, currentCommunicationPoint, communicationStepSize,
                         noSetFMUStatePriorToCurrentCommunicationPoint);
    return after(c, status == fmi2Discard ? fmi2Error : status);
}

#define STATUS(name, type)                                                                  \
    fmi2Status fmi2##name(fmi2Component c, const fmi2StatusKind s, type *value)             \
    {                                                                                       \
        GUARD(c)                                                                            \
        return after(c, real_##name(c, s, value));                                          \
    }
STATUS(GetStatus, fmi2Status)
STATUS(GetRealStatus, fmi2Real)
STATUS(GetIntegerStatus, fmi2Integer)
STATUS(GetBooleanStatus, fmi2Boolean)
STATUS(GetStringStatus, fmi2String)
