/*
 * The loader shim's logging (see shim.c): pythonfmu 0.7.0 passes its log text, which
 * holds the instance name and the slave's words, as the logger's printf *format*, and
 * sends its "Fatal py exception" messages with no category (cppfmu's Logger::Log, called
 * from PySlaveInstance.cpp and cppfmu/fmi_functions.cpp).  pythonfmu is therefore given
 * the shim's logger, which doubles every '%' and names the category of the status
 * before it calls the host's.
 */
#include <stdio.h>

#include "instance.h"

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

/* pythonfmu's messages are text, never formats with arguments (it passes none). */
void wrapped_logger(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status,
                    fmi2String category, fmi2String message, ...)
{
    ShimInstance *s = environment;
    char escaped[8192];
    if (s == NULL || s->host.logger == NULL)
        return;
    s->messages++;
    escape_percent(message, escaped, sizeof escaped);
    s->host.logger(s->host.componentEnvironment, instance ? instance : "", status,
                   category != NULL && category[0] != '\0' ? category : status_category(status), escaped);
}
