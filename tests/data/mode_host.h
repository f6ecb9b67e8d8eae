/*
 * What the two mode hosts (mode_host_fmi2.c, mode_host_fmi3.c) share: the command
 * line, the library's symbols, the log bookkeeping, the modes and the loop that runs
 * every call in every mode in a child process of its own.  A host defines, before it
 * includes this file, FMI_PREFIX ("fmi2"), TOKEN_NAME (what argument 2 is) and the
 * types HostValueReference and HostByte (its value reference and byte); after it,
 * the four functions declared below.
 *
 *   mode_host_fmiN LIBRARY TOKEN cs|me N_STATES [INPUT_VR ...]
 *   mode_host_fmiN --calls
 *
 * Prints "<call> <mode> <status> <log lines> <first log line>" per case, or
 * "<call> <mode> crash <signal>" when the child died ("exit <code>" when it could
 * not reach the mode).
 */
#ifndef MODE_HOST_H
#define MODE_HOST_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

static int log_count;
static char first_log[512];
static const char *const MODES_CS[] = {"instantiated", "initialization", "step", "terminated", "error"};
static const char *const MODES_ME[] = {"instantiated", "initialization", "event", "continuous", "terminated"};

static void *library;
static const char *token; /* the GUID (FMI 2.0) or instantiation token (FMI 3.0) */
static int model_exchange;
static size_t n_states, n_inputs;
static HostValueReference inputs[64];
static HostByte serialized[1 << 20];
static size_t serialized_size;

/* Each host's own: an instance (exit 2 if it cannot be made), one in the named mode
 * (exit 2 where the path there fails), the named call on it (its status), and the
 * serialized FMU state of another instance kept for the state calls (1: done). */
static void *instantiate(const char *name);
static void *reach(const char *mode);
static int call(void *c, const char *name);
static int keep_state_of(void *other);

/* The first log line of a call, as the FMU wrote it. */
static void count_log(const char *message) {
    if (log_count++ == 0) snprintf(first_log, sizeof first_log, "%s", message);
}

static void *symbol(const char *name) {
    char full[128];
    void *f;
    snprintf(full, sizeof full, "%s%s", FMI_PREFIX, name);
    f = dlsym(library, full);
    if (f == NULL) {
        fprintf(stderr, "no %s\n", full);
        exit(2);
    }
    return f;
}

static int run_host(int argc, char **argv, const char *const calls[], size_t n_calls) {
    const char *const *modes;
    size_t i, m;
    int k;
    if (argc == 2 && strcmp(argv[1], "--calls") == 0) {
        for (i = 0; i < n_calls; i++) printf("%s\n", calls[i]);
        return 0;
    }
    if (argc < 5) {
        fprintf(stderr, "usage: mode_host_%s LIBRARY %s cs|me N_STATES [INPUT_VR ...]\n", FMI_PREFIX, TOKEN_NAME);
        return 2;
    }
    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    token = argv[2];
    model_exchange = strcmp(argv[3], "me") == 0;
    modes = model_exchange ? MODES_ME : MODES_CS;
    n_states = (size_t)atoi(argv[4]);
    for (k = 5; k < argc && n_inputs < 64; k++) inputs[n_inputs++] = (HostValueReference)strtoul(argv[k], NULL, 10);
    if (!keep_state_of(instantiate("other"))) {
        fprintf(stderr, "the FMU state of a second instance: %s\n", first_log);
        return 2;
    }
    for (i = 0; i < n_calls; i++)
        for (m = 0; m < 5; m++) {
            pid_t child;
            int status;
            fflush(stdout);
            child = fork();
            if (child == 0) {
                void *c = reach(modes[m]);
                int result;
                log_count = 0;
                first_log[0] = '\0';
                result = call(c, calls[i]);
                printf("%s %s %d %d %s\n", calls[i], modes[m], result, log_count, first_log);
                fflush(stdout);
                _exit(0);
            }
            if (waitpid(child, &status, 0) < 0 || WIFSIGNALED(status))
                printf("%s %s crash %d\n", calls[i], modes[m], WIFSIGNALED(status) ? WTERMSIG(status) : -1);
            else if (WEXITSTATUS(status) != 0)
                printf("%s %s exit %d\n", calls[i], modes[m], WEXITSTATUS(status));
        }
    return 0;
}

#endif
