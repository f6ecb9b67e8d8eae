/*
 * The loader shim's own instance handle (see shim.c): what the host holds is a
 * ShimInstance, which carries pythonfmu's instance, the FMI 2.0 co-simulation mode
 * it is in, the host's callbacks and the ones pythonfmu gets instead.
 */
#ifndef TORA_SHIM_INSTANCE_H
#define TORA_SHIM_INSTANCE_H

#include <stddef.h>

#include "fmi2Functions.h"

/* The modes of the FMI 2.0 co-simulation state machine (FMI 2.0.4, section 4.2.4) that a
 * synchronous slave can be in; one bit each, so that a set of modes is a mask.  A slave
 * that returned fmi2Fatal is marked apart (no call is allowed any more). */
enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INITIALIZATION = 1 << 1,
    MODE_STEP_COMPLETE = 1 << 2,
    MODE_STEP_FAILED = 1 << 3,
    MODE_TERMINATED = 1 << 4,
    MODE_ERROR = 1 << 5,
};

/* An FMU state pythonfmu handed out, and the mode the instance was in then. */
typedef struct SavedState {
    fmi2FMUstate state;
    int mode;
    struct SavedState *next;
} SavedState;

typedef struct ShimInstance {
    unsigned magic;
    fmi2Component real;         /* pythonfmu's instance */
    int mode;                   /* one MODE_ bit */
    int fatal;                  /* returned fmi2Fatal: every later call answers fmi2Fatal */
    char *name;
    fmi2CallbackFunctions host; /* the host's callbacks */
    fmi2CallbackFunctions ours; /* what pythonfmu gets: the shim's logger, this record as environment */
    int folder_fd;              /* the resources folder of a /proc/self/fd location, or -1 */
    SavedState *states;
    const char *call;           /* the FMI function being called, for messages */
    unsigned long messages;     /* messages pythonfmu has sent so far */
    unsigned long messages_before; /* ... when the call began */
} ShimInstance;

/* The name of a mode, for messages. */
const char *mode_name(int mode);

/* -- logging.c: messages safe as printf formats, each with a category -------------------- */
/* text with every '%' doubled into out (size bytes, truncated if longer). */
void escape_percent(const char *text, char *out, size_t size);
/* The log category pythonfmu declares for a status. */
const char *status_category(fmi2Status status);
/* One fmi2Error message through the host's logger (stderr without one). */
void report(const fmi2CallbackFunctions *functions, fmi2String instance, const char *text);
/* The logger pythonfmu is given: its text is escaped and categorized for the host's. */
void wrapped_logger(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status,
                    fmi2String category, fmi2String message, ...);

/* -- location.c: the resource location pythonfmu can read ------------------------------- */
/* 1 if text is valid UTF-8. */
int is_utf8(const char *text);
/* "file://<folder>" for pythonfmu (malloc'ed), or NULL and a message in problem.  A folder
 * pythonfmu would misread is named /proc/self/fd/<n>: *folder_fd is then n, else -1. */
char *pythonfmu_location(const char *uri, int *folder_fd, char *problem, size_t size);

#endif
