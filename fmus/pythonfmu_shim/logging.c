/*
 * The loader shim's logging (see shim.c): pythonfmu 0.7.0 passes its log text, which
 * holds the instance name and the slave's words, as the logger's printf *format*, and
 * sends its "Fatal py exception" messages with no category (cppfmu's Logger::Log, called
 * from PySlaveInstance.cpp and cppfmu/fmi_functions.cpp).  Each instance therefore gets
 * the callbacks of a Wrapper: its logger doubles every '%' and names the category of
 * the status before it calls the host's.
 */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "logging.h"

/* text with every '%' doubled, so that it prints as itself when used as a format. */
void escape_percent(const char *text, char *out, size_t size)
{
    size_t j = 0;
    for (size_t i = 0; text != NULL && text[i] != '\0' && j + 2 < size; i++) {
        if (text[i] == '%')
            out[j++] = '%';
        out[j++] = text[i];
    }
    out[j] = '\0';
}

/* The log category pythonfmu declares for a status (every message gets one). */
const char *status_category(fmi2Status status)
{
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

/* Log through the host's logger; '%' doubled, since the message is a format. */
void report(const fmi2CallbackFunctions *functions, fmi2String instance, const char *text)
{
    char escaped[8192];
    escape_percent(text, escaped, sizeof escaped);
    if (functions != NULL && functions->logger != NULL)
        functions->logger(functions->componentEnvironment, instance ? instance : "", fmi2Error,
                          status_category(fmi2Error), escaped);
    else
        fprintf(stderr, "%s: %s\n", instance ? instance : "FMU", text);
}

static Wrapper *wrappers;
static pthread_mutex_t wrappers_lock = PTHREAD_MUTEX_INITIALIZER;

/* pythonfmu's messages are text, never formats with arguments (it passes none). */
static void wrapped_logger(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status,
                           fmi2String category, fmi2String message, ...)
{
    const Wrapper *wrapper = environment;
    char escaped[8192];
    if (wrapper == NULL || wrapper->host.logger == NULL)
        return;
    escape_percent(message, escaped, sizeof escaped);
    wrapper->host.logger(wrapper->host.componentEnvironment, instance ? instance : "", status,
                         category != NULL && category[0] != '\0' ? category : status_category(status), escaped);
}

Wrapper *new_wrapper(const fmi2CallbackFunctions *functions)
{
    Wrapper *wrapper = calloc(1, sizeof *wrapper);
    if (wrapper == NULL)
        return NULL;
    wrapper->host = *functions;
    wrapper->ours = *functions;
    wrapper->ours.logger = wrapped_logger;
    wrapper->ours.componentEnvironment = wrapper;
    wrapper->folder_fd = -1;
    return wrapper;
}

void free_wrapper(Wrapper *wrapper)
{
    if (wrapper->folder_fd >= 0)
        close(wrapper->folder_fd);
    free(wrapper);
}

/* Keep a wrapper until its instance is freed. */
void remember_wrapper(Wrapper *wrapper, fmi2Component c)
{
    wrapper->component = c;
    pthread_mutex_lock(&wrappers_lock);
    wrapper->next = wrappers;
    wrappers = wrapper;
    pthread_mutex_unlock(&wrappers_lock);
}

/* The wrapper of an instance, taken out of the list (NULL if it has none). */
Wrapper *take_wrapper(fmi2Component c)
{
    Wrapper *found = NULL;
    pthread_mutex_lock(&wrappers_lock);
    for (Wrapper **link = &wrappers; *link != NULL; link = &(*link)->next) {
        if ((*link)->component == c) {
            found = *link;
            *link = found->next;
            break;
        }
    }
    pthread_mutex_unlock(&wrappers_lock);
    return found;
}
