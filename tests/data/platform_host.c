/*
 * A small FMI 2.0 / 3.0 co-simulation host in plain C99 for the platform tests: the
 * same file compiles for Linux x86-64, Windows x86-64 (mingw-w64, run under Wine) and
 * Linux aarch64 (run under qemu-aarch64), so each platform's binaries of the native
 * FMUs are run as a user of that platform would run them.  No Python anywhere.
 *
 *   platform_host JOBFILE
 *
 * JOBFILE holds jobs, whitespace-separated tokens (a path has no spaces); one process
 * runs many jobs, since a Wine start-up costs seconds.  An FMU is "V LIBRARY TOKEN
 * RESOURCES" (V = 2 or 3: FMI 2.0 or 3.0; RESOURCES its resources folder as the version
 * passes it, a file URI or a path, or - for none), a typed value "T VR VALUE" (T = r Real/Float64,
 * i Integer/Int32, b Boolean), a typed variable "T VR".  Jobs:
 *
 *   refset FMU H STEPS IN.csv|- OUT.csv  NSET {T VR VALUE}  NIN {T VR}  NOUT {T VR}
 *       Instantiate, set the values, enter initialization mode, set the inputs of
 *       IN.csv's first row (its columns after time are the NIN inputs, in order),
 *       exit; then per step k: the inputs of row k, a step from k*H.  OUT.csv gets
 *       time and the NOUT outputs after initialization and after every step (%.17g).
 *   loop ALGORITHM H STEPS OUT.csv  FMU FMU  NCONN {FROM VR TO VR}  NSET {WHO T VR VALUE}
 *        NREC {WHO VR}
 *       Two instances (WHO 0 and 1, stepped in that order), Real connections from
 *       instance FROM to instance TO; ALGORITHM gs (Gauss-Seidel: an instance gets
 *       the outputs its sources have now) or jacobi (every instance gets the outputs
 *       of the previous communication point).  OUT.csv: time and the NREC Reals.
 *   state FMU H STEPS1 STEPS2  NSET {T VR VALUE}  NOUT {VR}
 *       STEPS1 steps, then the FMU state is got and serialized; STEPS2 steps are
 *       made three times: on from there (a), after setting the state got (b), after
 *       setting the state deserialized from the bytes (c).  Prints
 *       "state <label> <values...>" for the values at STEPS1 and after a, b, c.
 *   refuse FMU H FIXED_VR
 *       Calls the standard forbids, each printed "refuse <call> <status> <log lines>"
 *       (an instantiation with a wrong token prints status -1 for NULL).
 *
 * Every job prints "done <job>" at its end; a failed call prints "failed <call>
 * <status>" and the program exits 4 (2: bad arguments, a library that cannot load).
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#ifdef _WIN32
#include <windows.h>
static void *open_library(const char *path) { return (void *)LoadLibraryA(path); }
static void *find_symbol(void *library, const char *name)
{
    FARPROC address = GetProcAddress((HMODULE)library, name);
    void *pointer;
    memcpy(&pointer, &address, sizeof pointer);
    return pointer;
}
static const char *load_error(void) { return "LoadLibraryA failed"; }
#else
#include <dlfcn.h>
static void *open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *find_symbol(void *library, const char *name) { return dlsym(library, name); }
static const char *load_error(void) { return dlerror(); }
#endif

#define MAX_VARS 64

static int log_lines = 0;

static void logger2(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    va_list args;
    (void)env;
    (void)instance;
    printf("log %d %s ", (int)status, category == NULL ? "NULL" : category);
    va_start(args, message);
    vprintf(message, args);
    va_end(args);
    printf("\n");
    log_lines++;
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    printf("log %d %s %s\n", (int)status, category == NULL ? "NULL" : category, message);
    log_lines++;
}

/* The FMI calls of one FMU, either version: field fmi2DoStep has type fmi2DoStepTYPE *. */
#define FMI2_CALLS(X) X(2, Instantiate) X(2, SetupExperiment) X(2, EnterInitializationMode) \
    X(2, ExitInitializationMode) X(2, SetReal) X(2, GetReal) X(2, SetInteger) X(2, GetInteger) X(2, SetBoolean) \
    X(2, GetBoolean) X(2, DoStep) X(2, GetFMUstate) X(2, SetFMUstate) X(2, FreeFMUstate) \
    X(2, SerializedFMUstateSize) X(2, SerializeFMUstate) X(2, DeSerializeFMUstate) X(2, Terminate) \
    X(2, FreeInstance)
#define FMI3_CALLS(X) X(3, InstantiateCoSimulation) X(3, EnterInitializationMode) X(3, ExitInitializationMode) \
    X(3, SetFloat64) X(3, GetFloat64) X(3, SetInt32) X(3, GetInt32) X(3, SetBoolean) X(3, GetBoolean) \
    X(3, DoStep) X(3, GetFMUState) X(3, SetFMUState) X(3, FreeFMUState) X(3, SerializedFMUStateSize) \
    X(3, SerializeFMUState) X(3, DeserializeFMUState) X(3, Terminate) X(3, FreeInstance)
#define FIELD(version, name) fmi##version##name##TYPE *fmi##version##name;

typedef struct {
    int version;
    char token[256];
    char resources[4096];
    FMI2_CALLS(FIELD)
    FMI3_CALLS(FIELD)
} Fmu;

static fmi2CallbackFunctions callbacks = {logger2, calloc, free, NULL, NULL};
static FILE *jobs;

static const char *token(void)
{
    static char text[4096];
    if (fscanf(jobs, "%4095s", text) != 1) {
        fprintf(stderr, "job file ends early\n");
        exit(2);
    }
    return text;
}

/* The next token into dst (too long for it: exit 2). */
static void copy_token(char *dst, size_t size)
{
    const char *text = token();
    size_t length = strlen(text);
    if (length >= size) {
        fprintf(stderr, "token too long: %s\n", text);
        exit(2);
    }
    memcpy(dst, text, length + 1);
}

static long number(void) { return strtol(token(), NULL, 10); }
static double real(void) { return strtod(token(), NULL); }

#define LOAD(field, name)                                                                    \
    do {                                                                                     \
        void *address = find_symbol(library, name);                                          \
        if (address == NULL) {                                                               \
            fprintf(stderr, "no %s\n", name);                                                \
            exit(2);                                                                         \
        }                                                                                    \
        memcpy(&f->field, &address, sizeof address);                                         \
    } while (0)

static void read_fmu(Fmu *f)
{
    void *library;
    char path[4096];
    memset(f, 0, sizeof *f);
    f->version = (int)number();
    copy_token(path, sizeof path);
    copy_token(f->token, sizeof f->token);
    copy_token(f->resources, sizeof f->resources);
    library = open_library(path);
    if (library == NULL) {
        fprintf(stderr, "cannot load %s: %s\n", path, load_error());
        exit(2);
    }
#define LOAD_CALL(version, name) LOAD(fmi##version##name, "fmi" #version #name);
    if (f->version == 2) {
        FMI2_CALLS(LOAD_CALL)
    } else {
        FMI3_CALLS(LOAD_CALL)
    }
}

static void *instantiate(const Fmu *f, const char *name, const char *guid, int logging)
{
    const char *resources = strcmp(f->resources, "-") == 0 ? NULL : f->resources;
    if (f->version == 2)
        return f->fmi2Instantiate(name, fmi2CoSimulation, guid, resources, &callbacks, fmi2False,
                     logging ? fmi2True : fmi2False);
    return f->fmi3InstantiateCoSimulation(name, guid, resources, fmi3False, logging ? fmi3True : fmi3False, fmi3False, fmi3False, NULL, 0, NULL,
                 logger3, NULL);
}

static int enter_init(const Fmu *f, void *c)
{
    if (f->version == 2) {
        int status = f->fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        return status > (int)fmi2Warning ? status : (int)f->fmi2EnterInitializationMode(c);
    }
    return f->fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
}

static int exit_init(const Fmu *f, void *c) { return f->version == 2 ? f->fmi2ExitInitializationMode(c) : f->fmi3ExitInitializationMode(c); }

/* Set or get one value of type kind ('r', 'i', 'b'); the value travels as a double. */
static int set_value(const Fmu *f, void *c, char kind, unsigned vr, double value)
{
    if (kind == 'r')
        return f->version == 2 ? f->fmi2SetReal(c, &vr, 1, &value) : f->fmi3SetFloat64(c, &vr, 1, &value, 1);
    if (kind == 'i') {
        int integer = (int)value;
        return f->version == 2 ? f->fmi2SetInteger(c, &vr, 1, &integer) : f->fmi3SetInt32(c, &vr, 1, &integer, 1);
    }
    if (f->version == 2) {
        fmi2Boolean flag = value != 0.0;
        return f->fmi2SetBoolean(c, &vr, 1, &flag);
    } else {
        fmi3Boolean flag = value != 0.0;
        return f->fmi3SetBoolean(c, &vr, 1, &flag, 1);
    }
}

static int get_value(const Fmu *f, void *c, char kind, unsigned vr, double *value)
{
    int status;
    if (kind == 'r')
        return f->version == 2 ? f->fmi2GetReal(c, &vr, 1, value) : f->fmi3GetFloat64(c, &vr, 1, value, 1);
    if (kind == 'i') {
        int integer = 0;
        status = f->version == 2 ? f->fmi2GetInteger(c, &vr, 1, &integer) : f->fmi3GetInt32(c, &vr, 1, &integer, 1);
        *value = integer;
        return status;
    }
    if (f->version == 2) {
        fmi2Boolean flag = 0;
        status = f->fmi2GetBoolean(c, &vr, 1, &flag);
        *value = flag ? 1.0 : 0.0;
    } else {
        fmi3Boolean flag = 0;
        status = f->fmi3GetBoolean(c, &vr, 1, &flag, 1);
        *value = flag ? 1.0 : 0.0;
    }
    return status;
}

static int do_step(const Fmu *f, void *c, double t, double h)
{
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 last = 0.0;
    if (f->version == 2)
        return f->fmi2DoStep(c, t, h, fmi2True);
    return f->fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &last);
}

static void discard(const Fmu *f, void *c)
{
    if (f->version == 2)
        f->fmi2FreeInstance(c);
    else
        f->fmi3FreeInstance(c);
}

static int terminate_and_free(const Fmu *f, void *c)
{
    int status = f->version == 2 ? f->fmi2Terminate(c) : f->fmi3Terminate(c);
    discard(f, c);
    return status;
}

#define CHECK(call, name)                                                                    \
    do {                                                                                     \
        int status_ = (call);                                                                \
        if (status_ > 1) {                                                                   \
            printf("failed %s %d\n", name, status_);                                         \
            exit(4);                                                                         \
        }                                                                                    \
    } while (0)

typedef struct {
    int count;
    char kind[MAX_VARS];
    unsigned vr[MAX_VARS];
    double value[MAX_VARS];
    int who[MAX_VARS];
} Vars;

/* n, then n of {[WHO] T VR [VALUE]} */
static void read_vars(Vars *v, int with_who, int with_kind, int with_value)
{
    v->count = (int)number();
    if (v->count < 0 || v->count > MAX_VARS) {
        fprintf(stderr, "too many variables\n");
        exit(2);
    }
    for (int i = 0; i < v->count; i++) {
        v->who[i] = with_who ? (int)number() : 0;
        v->kind[i] = with_kind ? token()[0] : 'r';
        v->vr[i] = (unsigned)number();
        v->value[i] = with_value ? real() : 0.0;
    }
}

static void *start(const Fmu *f, const char *name, const Vars *sets, int who)
{
    void *c = instantiate(f, name, f->token, 0);
    if (c == NULL) {
        printf("failed instantiate %s\n", name);
        exit(4);
    }
    for (int i = 0; i < sets->count; i++)
        if (sets->who[i] == who)
            CHECK(set_value(f, c, sets->kind[i], sets->vr[i], sets->value[i]), "set");
    CHECK(enter_init(f, c), "enter initialization mode");
    return c;
}

static void write_row(FILE *out, double t, const double *values, int n)
{
    fprintf(out, "%.17g", t);
    for (int i = 0; i < n; i++)
        fprintf(out, ",%.17g", values[i]);
    fprintf(out, "\n");
}

static FILE *open_output(const char *path)
{
    FILE *out = fopen(path, "w");
    if (out == NULL) {
        fprintf(stderr, "cannot write %s\n", path);
        exit(2);
    }
    return out;
}

static int read_row(FILE *in, double *row, int n)
{
    char line[8192];
    char *cursor, *end;
    if (in == NULL || fgets(line, sizeof line, in) == NULL)
        return 0;
    cursor = line;
    strtod(cursor, &end); /* time */
    for (int i = 0; i < n; i++) {
        cursor = end + (*end == ',');
        row[i] = strtod(cursor, &end);
    }
    return 1;
}

static void job_refset(void) /* see the top of the file for each job's arguments */
{
    Fmu f;
    Vars sets, inputs, outputs;
    double h, row[MAX_VARS], values[MAX_VARS];
    long steps;
    char in_path[4096], header[8192];
    FILE *in = NULL, *out;
    void *c;

    read_fmu(&f);
    h = real();
    steps = number();
    copy_token(in_path, sizeof in_path);
    out = open_output(token());
    read_vars(&sets, 0, 1, 1);
    read_vars(&inputs, 0, 1, 0);
    read_vars(&outputs, 0, 1, 0);
    if (strcmp(in_path, "-") != 0) {
        in = fopen(in_path, "r");
        if (in == NULL || fgets(header, sizeof header, in) == NULL) {
            fprintf(stderr, "cannot read %s\n", in_path);
            exit(2);
        }
    }
    c = start(&f, "refset", &sets, 0);
    int have = read_row(in, row, inputs.count);
    for (int i = 0; have && i < inputs.count; i++)
        CHECK(set_value(&f, c, inputs.kind[i], inputs.vr[i], row[i]), "set input");
    CHECK(exit_init(&f, c), "exit initialization mode");
    for (long k = 0; k <= steps; k++) {
        if (k > 0)
            have = read_row(in, row, inputs.count);
        for (int i = 0; i < outputs.count; i++)
            CHECK(get_value(&f, c, outputs.kind[i], outputs.vr[i], &values[i]), "get output");
        write_row(out, k * h, values, outputs.count);
        if (k == steps)
            break;
        for (int i = 0; have && i < inputs.count; i++)
            CHECK(set_value(&f, c, inputs.kind[i], inputs.vr[i], row[i]), "set input");
        CHECK(do_step(&f, c, k * h, h), "do step");
    }
    CHECK(terminate_and_free(&f, c), "terminate");
    fclose(out);
    if (in != NULL)
        fclose(in);
    printf("done refset\n");
}

static void job_loop(void)
{
    Fmu f[2];
    Vars connections, sets, records;
    double h, values[MAX_VARS], moved[MAX_VARS];
    long steps;
    char algorithm[16];
    FILE *out;
    void *c[2];
    int jacobi;

    copy_token(algorithm, sizeof algorithm);
    jacobi = strcmp(algorithm, "jacobi") == 0;
    h = real();
    steps = number();
    out = open_output(token());
    read_fmu(&f[0]);
    read_fmu(&f[1]);
    /* a connection is FROM VR TO VR: read as {who=FROM, vr=VR, value=TO, then VR} */
    connections.count = (int)number();
    unsigned target_vr[MAX_VARS];
    for (int i = 0; i < connections.count; i++) {
        connections.who[i] = (int)number();
        connections.vr[i] = (unsigned)number();
        connections.value[i] = (double)number();
        target_vr[i] = (unsigned)number();
    }
    read_vars(&sets, 1, 1, 1);
    read_vars(&records, 1, 0, 0);
    c[0] = start(&f[0], "first", &sets, 0);
    c[1] = start(&f[1], "second", &sets, 1);
    CHECK(exit_init(&f[0], c[0]), "exit initialization mode");
    CHECK(exit_init(&f[1], c[1]), "exit initialization mode");
    for (long k = 0; k <= steps; k++) {
        for (int i = 0; i < records.count; i++)
            CHECK(get_value(&f[records.who[i]], c[records.who[i]], 'r', records.vr[i], &values[i]), "get");
        write_row(out, k * h, values, records.count);
        if (k == steps)
            break;
        if (jacobi) /* every instance gets the values of this communication point */
            for (int i = 0; i < connections.count; i++)
                CHECK(get_value(&f[connections.who[i]], c[connections.who[i]], 'r', connections.vr[i], &moved[i]), "get");
        for (int w = 0; w < 2; w++) {
            for (int i = 0; i < connections.count; i++) {
                int to = (int)connections.value[i];
                if (to != w)
                    continue;
                if (!jacobi)
                    CHECK(get_value(&f[connections.who[i]], c[connections.who[i]], 'r', connections.vr[i], &moved[i]),
                          "get");
                CHECK(set_value(&f[w], c[w], 'r', target_vr[i], moved[i]), "set");
            }
            CHECK(do_step(&f[w], c[w], k * h, h), "do step");
        }
    }
    CHECK(terminate_and_free(&f[0], c[0]), "terminate");
    CHECK(terminate_and_free(&f[1], c[1]), "terminate");
    fclose(out);
    printf("done loop\n");
}

static void print_values(const Fmu *f, void *c, const char *label, const Vars *outputs)
{
    double value;
    printf("state %s", label);
    for (int i = 0; i < outputs->count; i++) {
        CHECK(get_value(f, c, 'r', outputs->vr[i], &value), "get");
        printf(" %.17g", value);
    }
    printf("\n");
}

static void job_state(void)
{
    Fmu f;
    Vars sets, outputs;
    double h;
    long first, second;
    void *c, *state = NULL, *restored = NULL;
    size_t size = 0;
    unsigned char *bytes;

    read_fmu(&f);
    h = real();
    first = number();
    second = number();
    read_vars(&sets, 0, 1, 1);
    read_vars(&outputs, 0, 0, 0);
    c = start(&f, "state", &sets, 0);
    CHECK(exit_init(&f, c), "exit initialization mode");
    for (long k = 0; k < first; k++)
        CHECK(do_step(&f, c, k * h, h), "do step");
    print_values(&f, c, "saved", &outputs);
    if (f.version == 2) {
        CHECK(f.fmi2GetFMUstate(c, (fmi2FMUstate *)&state), "get state");
        CHECK(f.fmi2SerializedFMUstateSize(c, state, &size), "serialized size");
    } else {
        CHECK(f.fmi3GetFMUState(c, (fmi3FMUState *)&state), "get state");
        CHECK(f.fmi3SerializedFMUStateSize(c, state, &size), "serialized size");
    }
    bytes = (unsigned char *)malloc(size);
    if (bytes == NULL)
        exit(2);
    CHECK(f.version == 2 ? f.fmi2SerializeFMUstate(c, state, (fmi2Byte *)bytes, size) : f.fmi3SerializeFMUState(c, state, bytes, size), "serialize");
    printf("state bytes %lu\n", (unsigned long)size);
    for (int round = 0; round < 3; round++) {
        if (round == 1)
            CHECK(f.version == 2 ? f.fmi2SetFMUstate(c, state) : f.fmi3SetFMUState(c, state), "set state");
        if (round == 2) {
            if (f.version == 2)
                CHECK(f.fmi2DeSerializeFMUstate(c, (const fmi2Byte *)bytes, size, (fmi2FMUstate *)&restored), "deserialize");
            else
                CHECK(f.fmi3DeserializeFMUState(c, bytes, size, (fmi3FMUState *)&restored), "deserialize");
            CHECK(f.version == 2 ? f.fmi2SetFMUstate(c, restored) : f.fmi3SetFMUState(c, restored), "set deserialized state");
        }
        for (long k = first; k < first + second; k++)
            CHECK(do_step(&f, c, k * h, h), "do step");
        print_values(&f, c, round == 0 ? "a" : round == 1 ? "b" : "c", &outputs);
    }
    if (f.version == 2) {
        CHECK(f.fmi2FreeFMUstate(c, (fmi2FMUstate *)&state), "free state");
        CHECK(f.fmi2FreeFMUstate(c, (fmi2FMUstate *)&restored), "free state");
    } else {
        CHECK(f.fmi3FreeFMUState(c, (fmi3FMUState *)&state), "free state");
        CHECK(f.fmi3FreeFMUState(c, (fmi3FMUState *)&restored), "free state");
    }
    free(bytes);
    CHECK(terminate_and_free(&f, c), "terminate");
    printf("done state\n");
}

#define REFUSE(name, call)                                                                   \
    do {                                                                                     \
        int before_ = log_lines;                                                             \
        int status_ = (call);                                                                \
        printf("refuse %s %d %d\n", name, status_, log_lines - before_);                     \
    } while (0)

/* A fresh instance for each refusal: after an error an instance takes no more calls. */
static void *fresh(const Fmu *f, int initialized)
{
    void *c = instantiate(f, "refused", f->token, 1);
    if (c == NULL) {
        printf("failed instantiate\n");
        exit(4);
    }
    if (initialized) {
        CHECK(enter_init(f, c), "enter initialization mode");
        CHECK(exit_init(f, c), "exit initialization mode");
    }
    return c;
}

static void job_refuse(void)
{
    Fmu f;
    double h, value = 0.0;
    unsigned fixed;
    void *c;
    int before;

    read_fmu(&f);
    h = real();
    fixed = (unsigned)number();
    before = log_lines;
    c = instantiate(&f, "wrong", "{00000000-0000-0000-0000-000000000000}", 1);
    printf("refuse instantiate-wrong-token %d %d\n", c == NULL ? -1 : 0, log_lines - before);
    if (c != NULL)
        discard(&f, c);
    c = fresh(&f, 0);
    REFUSE("step-before-initialization", do_step(&f, c, 0.0, h));
    discard(&f, c);
    c = fresh(&f, 1);
    REFUSE("get-unknown-reference", get_value(&f, c, 'r', 1000000u, &value));
    discard(&f, c);
    c = fresh(&f, 1);
    REFUSE("set-fixed-parameter-after-initialization", set_value(&f, c, 'r', fixed, 1.0));
    discard(&f, c);
    c = fresh(&f, 1);
    CHECK(f.version == 2 ? f.fmi2Terminate(c) : f.fmi3Terminate(c), "terminate");
    REFUSE("step-after-terminate", do_step(&f, c, 0.0, h));
    discard(&f, c);
    printf("done refuse\n");
}

int main(int argc, char **argv)
{
    char job[64];
    if (argc != 2) {
        fprintf(stderr, "usage: platform_host JOBFILE\n");
        return 2;
    }
    setvbuf(stdout, NULL, _IOLBF, 1 << 16);
    jobs = fopen(argv[1], "r");
    if (jobs == NULL) {
        fprintf(stderr, "cannot read %s\n", argv[1]);
        return 2;
    }
    while (fscanf(jobs, "%63s", job) == 1) {
        if (strcmp(job, "refset") == 0)
            job_refset();
        else if (strcmp(job, "loop") == 0)
            job_loop();
        else if (strcmp(job, "state") == 0)
            job_state();
        else if (strcmp(job, "refuse") == 0)
            job_refuse();
        else {
            fprintf(stderr, "unknown job %s\n", job);
            return 2;
        }
        fflush(stdout);
    }
    fclose(jobs);
    return 0;
}
