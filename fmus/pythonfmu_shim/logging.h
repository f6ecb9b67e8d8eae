/* The loader shim's logging: messages safe as printf formats, each with a category. */
#ifndef TORA_SHIM_LOGGING_H
#define TORA_SHIM_LOGGING_H

#include "fmi2Functions.h"

/* What the shim keeps for one instance: the host's callbacks, the ones pythonfmu
 * gets instead (their environment is this record), and the folder descriptor of a
 * /proc/self/fd resource location (-1 if none). */
typedef struct Wrapper {
    fmi2CallbackFunctions host;
    fmi2CallbackFunctions ours;
    fmi2Component component;
    int folder_fd;
    struct Wrapper *next;
} Wrapper;

/* text with every '%' doubled into out (size bytes, truncated if longer). */
void escape_percent(const char *text, char *out, size_t size);
/* The log category pythonfmu declares for a status. */
const char *status_category(fmi2Status status);
/* One fmi2Error message through the host's logger (stderr without one). */
void report(const fmi2CallbackFunctions *functions, fmi2String instance, const char *text);
/* A wrapper of the host's callbacks (NULL if out of memory); free_wrapper releases it. */
Wrapper *new_wrapper(const fmi2CallbackFunctions *functions);
void free_wrapper(Wrapper *wrapper);
/* Keep a wrapper until its instance is freed; take_wrapper hands it back (or NULL). */
void remember_wrapper(Wrapper *wrapper, fmi2Component c);
Wrapper *take_wrapper(fmi2Component c);

#endif
