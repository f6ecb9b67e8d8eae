/*
 * The version-neutral model interface of the project's native FMUs (in the manner
 * of the Reference FMUs' model.h): what a model file provides (one `const Model
 * MODEL`: its variable table and hooks) and what the neutral core (instance.c) does
 * for every FMI version: the instance and its state block, the modes, get/set by
 * value reference with causality and variability checks, logging, FMU state copy and
 * serialization, and the communication grid.  Nothing here names an FMI version;
 * the glue files (fmi2_functions.c, fmi3_functions.c) map the standard's calls onto
 * it, each with one table of the modes every call is allowed in.
 *
 * The variable table is an X-macro, X(name, start, kind), in value-reference order;
 * kind is FIXED, TUNABLE, CALCULATED, INPUT, OUTPUT or STATE (a continuous state:
 * an output of co-simulation, a state of Model Exchange) with _INTEGER or _BOOLEAN
 * appended for variables that are not Reals.  Every value is stored as a double
 * (exact for integers and booleans), so an FMU state has no pointers and is copied
 * and serialized with memcpy.
 */
#ifndef MODEL_H
#define MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "python_parity.h"

/* The status of every call, with the numbers fmi2Status and fmi3Status share. */
typedef enum { STATUS_OK, STATUS_WARNING, STATUS_DISCARD, STATUS_ERROR, STATUS_FATAL } Status;

typedef enum { KIND_FIXED, KIND_TUNABLE, KIND_CALCULATED, KIND_INPUT, KIND_OUTPUT } VariableKind;
typedef enum { TYPE_REAL, TYPE_INTEGER, TYPE_BOOLEAN } VariableType;

/* The kind tokens of the variable tables: causality/variability and type. */
#define KIND_OF_FIXED KIND_FIXED
#define KIND_OF_TUNABLE KIND_TUNABLE
#define KIND_OF_CALCULATED KIND_CALCULATED
#define KIND_OF_INPUT KIND_INPUT
#define KIND_OF_OUTPUT KIND_OUTPUT
#define KIND_OF_FIXED_INTEGER KIND_FIXED
#define KIND_OF_FIXED_BOOLEAN KIND_FIXED
#define KIND_OF_TUNABLE_INTEGER KIND_TUNABLE
#define KIND_OF_TUNABLE_BOOLEAN KIND_TUNABLE
#define KIND_OF_INPUT_INTEGER KIND_INPUT
#define KIND_OF_INPUT_BOOLEAN KIND_INPUT
#define KIND_OF_OUTPUT_INTEGER KIND_OUTPUT
#define KIND_OF_OUTPUT_BOOLEAN KIND_OUTPUT
#define TYPE_OF_FIXED TYPE_REAL
#define TYPE_OF_TUNABLE TYPE_REAL
#define TYPE_OF_CALCULATED TYPE_REAL
#define TYPE_OF_INPUT TYPE_REAL
#define TYPE_OF_OUTPUT TYPE_REAL
#define TYPE_OF_FIXED_INTEGER TYPE_INTEGER
#define TYPE_OF_FIXED_BOOLEAN TYPE_BOOLEAN
#define TYPE_OF_TUNABLE_INTEGER TYPE_INTEGER
#define TYPE_OF_TUNABLE_BOOLEAN TYPE_BOOLEAN
#define TYPE_OF_INPUT_INTEGER TYPE_INTEGER
#define TYPE_OF_INPUT_BOOLEAN TYPE_BOOLEAN
#define TYPE_OF_OUTPUT_INTEGER TYPE_INTEGER
#define TYPE_OF_OUTPUT_BOOLEAN TYPE_BOOLEAN

/* What a model's file derives from its table, X(name, start, kind). */
#define AS_ENUM(name, start, kind) VR_##name,
#define AS_NAME(name, start, kind) #name,
#define AS_START(name, start, kind) start,
#define AS_KIND(name, start, kind) KIND_OF_##kind,
#define AS_TYPE(name, start, kind) TYPE_OF_##kind,

/* After its MODEL_VARIABLES(X) table, a model's file says MODEL_TABLES once: the value
 * references VR_<name>, N_VARIABLES, and the tables its Model descriptor points to. */
#define MODEL_TABLES                                                              \
    enum { MODEL_VARIABLES(AS_ENUM) N_VARIABLES };                                \
    static const char *const VARIABLE_NAMES[N_VARIABLES] = {MODEL_VARIABLES(AS_NAME)}; \
    static const double START_VALUES[N_VARIABLES] = {MODEL_VARIABLES(AS_START)};   \
    static const unsigned char KINDS[N_VARIABLES] = {MODEL_VARIABLES(AS_KIND)};    \
    static const unsigned char TYPES[N_VARIABLES] = {MODEL_VARIABLES(AS_TYPE)}

/* MODEL_GUID: the GUID (FMI 2.0) or instantiation token (FMI 3.0).  The build passes
 * -DMODEL_GUID="..."; the FMU's sources/ carry it in their model_guid.h, so that a
 * binary rebuilt from them alone checks it too. */
#include "model_guid.h"


/* The modes of the standards' state machines (the numbers are stored in FMU states;
 * a glue's mode table is a mask of bit (1 << mode) per call). */
typedef enum {
    MODE_INSTANTIATED = 1,
    MODE_INITIALIZATION,
    MODE_STEP, /* co-simulation: step complete (FMI 2.0), step mode (FMI 3.0) */
    MODE_TERMINATED,
    MODE_ERROR,
    MODE_EVENT,      /* Model Exchange: event mode */
    MODE_CONTINUOUS, /* Model Exchange: continuous-time mode */
    MODE_LAST = MODE_CONTINUOUS,
} Mode;

#define IN_MODE(mode) (1u << (mode))

extern const char *const MODE_NAMES[];

typedef enum { INTERFACE_COSIMULATION, INTERFACE_MODEL_EXCHANGE } Interface;

#define MESSAGE_CAPACITY 2048

/* The head of every FMU state; the values (double[n_variables]) and the model's
 * data follow it in one block. */
typedef struct {
    uint32_t magic; /* Model.state_magic */
    uint32_t mode;
    double time; /* the last communication point reached (ME: the time set) */
    Grid grid;
} StateHead;

typedef struct Instance Instance;

/* Where the glue sends a ready-made log line of an instance. */
typedef void (*LogSink)(const Instance *inst, Status status, const char *category, const char *message);

typedef struct {
    const char *identifier;
    const char *guid; /* "" : no GUID check */
    size_t n_variables;
    const char *const *names;
    const double *starts;
    const unsigned char *kinds; /* VariableKind */
    const unsigned char *types; /* VariableType */
    size_t data_size;           /* the model's part of an FMU state (a multiple of 8) */
    uint32_t state_magic, state_version;
    char serial_magic[8];
    /* In instantiated and initialization mode, before values are read: let outputs
     * and calculated parameters follow the parameters.  May be NULL. */
    Status (*outputs_before_run)(Instance *inst);
    /* The end of initialization: validate, set up the model data, publish. */
    Status (*exit_initialization)(Instance *inst);
    /* A tunable parameter set in step mode (its old value given): take it over,
     * or restore it and refuse.  May be NULL (nothing to do). */
    Status (*parameter_changed)(Instance *inst, uint32_t vr, double old_value);
    /* One communication step, with time and step snapped to the grid (raw_time as
     * the master gave it, for messages).  An error puts the instance in error mode. */
    Status (*do_step)(Instance *inst, double raw_time, double time, double step);
    /* Plausibility of the model data of an FMU state given to the FMU. */
    int (*valid_data)(const void *data);
    /* Model Exchange (0 and NULLs for a co-simulation-only model): the continuous
     * states are the variables states[0..n_states) (value references), with their
     * nominal values. */
    size_t n_states;
    const uint32_t *states;
    const double *nominals;
    /* Take the continuous states x and publish what follows from them and the
     * inputs: NULL, or the text of the failure. */
    const char *(*set_states)(Instance *inst, const double *x);
    /* dx at the current states and inputs: NULL, or the text of the failure. */
    const char *(*get_derivatives)(Instance *inst, double *dx);
    /* Co-simulation with direct feedthrough: in step mode (and terminated), before
     * values are read, compute the outputs from the inputs set at this communication
     * point.  NULL: the outputs are those of the last step. */
    Status (*evaluate)(Instance *inst);
} Model;

extern const Model MODEL; /* defined by the model's file */

struct Instance {
    uint32_t magic;
    StateHead *state;
    char *instance_name;
    Interface interface;
    LogSink sink; /* set by the glue */
    void (*host_logger)(void); /* the host's logger, as the glue knows its type */
    void *environment;
    int logging_on;
    unsigned categories; /* bit i: the i-th log category enabled */
};

static inline double *fmu_values(const Instance *inst) { return (double *)(void *)(inst->state + 1); }
static inline void *fmu_data(const Instance *inst) { return fmu_values(inst) + MODEL.n_variables; }

/* -- the neutral core (instance.c) ------------------------------------------------ */
extern const char *const LOG_CATEGORIES[];
extern const size_t N_LOG_CATEGORIES;

/* Log "<instance>: <message>" as an error and return STATUS_ERROR. */
Status fmu_fail(Instance *inst, const char *message);
/* Log "<instance>: <message>" as a warning. */
void fmu_warn(Instance *inst, const char *message);
/* "<function> must not be called in <mode>": the one line of a forbidden call. */
Status fail_in_mode(Instance *inst, const char *function);
/* "<function> must not be called in a <interface> instance". */
Status fail_in_interface(Instance *inst, const char *function);
/* "<function>: NULL argument". */
Status null_argument(Instance *inst, const char *function);

/* A new instance in instantiated mode (NULL, after a log line through probe). */
Instance *instance_new(Instance *probe, Interface interface);
void instance_free(Instance *inst);
/* Every value back to its start value, instantiated mode, the model data cleared. */
void instance_reset(Instance *inst);
Instance *instance_checked(void *c); /* NULL unless c is a live instance of this binary */
Status instance_set_categories(Instance *inst, int logging_on, size_t n, const char *const categories[],
                               const char *function);

/* vr[] all name variables of this type (type_name as the version calls it). */
Status check_references(Instance *inst, const uint32_t vr[], size_t nvr, const void *value, VariableType type,
                        const char *type_name, const char *function);
Status unknown_reference(Instance *inst, uint32_t vr, const char *type_name);
/* Before values are read: the model's outputs_before_run (instantiated, initialization mode). */
Status before_get(Instance *inst);
/* Store one checked value after the checks of causality and variability. */
Status set_value(Instance *inst, uint32_t vr, double value);

Status start_experiment(Instance *inst, double start_time);
Status exit_initialization(Instance *inst);
/* One communication step on the grid; an error puts the instance in error mode. */
Status do_step(Instance *inst, double time, double step);

/* Model Exchange: the continuous states, their derivatives and nominals (nx, the
 * count the host gives, must be MODEL.n_states); no event indicators (ni must be 0). */
Status set_states(Instance *inst, const double *x, size_t nx, const char *function);
Status get_states(Instance *inst, double *x, size_t nx, const char *function);
Status get_derivatives(Instance *inst, double *dx, size_t nx, const char *function);
Status get_nominals(Instance *inst, double *nominals, size_t nx, const char *function);
Status get_event_indicators(Instance *inst, size_t ni, const char *function);

/* FMU states: heap copies of the state block; serialized as a header and its bytes. */
size_t state_size(void);
int valid_state(const void *state);
Status state_get(Instance *inst, void **state, const char *function);
Status state_set(Instance *inst, const void *state, const char *function);
Status state_free(Instance *inst, void **state, const char *function);
Status state_serialized_size(Instance *inst, const void *state, size_t *size, const char *function);
Status state_serialize(Instance *inst, const void *state, unsigned char *bytes, size_t size, const char *function);
Status state_deserialize(Instance *inst, const unsigned char *bytes, size_t size, void **state,
                         const char *function);

/* -- for the glue files (they define FMU_GLUE first) ------------------------------- */
#ifdef FMU_GLUE
/* The modes and interfaces of the glue's table of calls. */
#define INS IN_MODE(MODE_INSTANTIATED)
#define INI IN_MODE(MODE_INITIALIZATION)
#define STP IN_MODE(MODE_STEP)
#define TRM IN_MODE(MODE_TERMINATED)
#define ERR IN_MODE(MODE_ERROR)
#define EVT IN_MODE(MODE_EVENT)
#define CTS IN_MODE(MODE_CONTINUOUS)
#define ANY (INS | INI | STP | TRM | ERR | EVT | CTS)
#define NONE 0u /* a call these FMUs do not offer */
#define ME (1u << INTERFACE_MODEL_EXCHANGE)
#define CS (1u << INTERFACE_COSIMULATION)

/* The table of a glue file, rows X(call, modes it is allowed in, interfaces it
 * belongs to): CALL_<call>, ALLOWED[] and INTERFACES[]. */
#define AS_CALL(name, modes, interfaces) CALL_##name,
#define AS_MODES(name, modes, interfaces) modes,
#define AS_INTERFACES(name, modes, interfaces) interfaces,
#define CALL_TABLE(CALLS)                                                \
    enum { CALLS(AS_CALL) N_CALLS };                                     \
    static const unsigned ALLOWED[N_CALLS] = {CALLS(AS_MODES)};          \
    static const unsigned char INTERFACES[N_CALLS] = {CALLS(AS_INTERFACES)}

/* The first lines of every glue function with an instance (parameter ARG): a live
 * instance of the right interface, in a mode the table allows; the glue defines
 * BEGIN(name) as BEGIN_CALL(its prefix, its parameter, name). */
#define BEGIN_CALL(V, ARG, name)                                         \
    Instance *inst = instance_checked(ARG);                              \
    if (inst == NULL) return V##Error;                                   \
    if (!(INTERFACES[CALL_##name] & (1u << inst->interface)))            \
        return (V##Status)fail_in_interface(inst, #V #name);             \
    if (!(ALLOWED[CALL_##name] & IN_MODE(inst->state->mode)))            \
    return (V##Status)fail_in_mode(inst, #V #name)

/* The six FMU-state calls, which FMI 2.0 and 3.0 name and type differently but define
 * alike: the glue's BEGIN (its mode table), then the core's state_* above.  V is the
 * prefix (fmi2, fmi3), COMPONENT ARG the instance parameter BEGIN reads, FMU_STATE
 * the state type; then the six call names after the prefix, in the standard's order. */
#define FMU_STATE_CALLS(V, COMPONENT, ARG, FMU_STATE, GET, SET, FREE, SIZE, SERIALIZE, DESERIALIZE)          \
    V##Status V##GET(COMPONENT ARG, FMU_STATE *state) {                                                      \
        BEGIN(GET);                                                                                          \
        return (V##Status)state_get(inst, state, #V #GET);                                                   \
    }                                                                                                        \
    V##Status V##SET(COMPONENT ARG, FMU_STATE state) {                                                       \
        BEGIN(SET);                                                                                          \
        return (V##Status)state_set(inst, state, #V #SET);                                                   \
    }                                                                                                        \
    V##Status V##FREE(COMPONENT ARG, FMU_STATE *state) {                                                     \
        BEGIN(FREE);                                                                                         \
        return (V##Status)state_free(inst, state, #V #FREE);                                                 \
    }                                                                                                        \
    V##Status V##SIZE(COMPONENT ARG, FMU_STATE state, size_t *size) {                                        \
        BEGIN(SIZE);                                                                                         \
        return (V##Status)state_serialized_size(inst, state, size, #V #SIZE);                                \
    }                                                                                                        \
    V##Status V##SERIALIZE(COMPONENT ARG, FMU_STATE state, V##Byte bytes[], size_t size) {                   \
        BEGIN(SERIALIZE);                                                                                    \
        return (V##Status)state_serialize(inst, state, (unsigned char *)bytes, size, #V #SERIALIZE);         \
    }                                                                                                        \
    V##Status V##DESERIALIZE(COMPONENT ARG, const V##Byte bytes[], size_t size, FMU_STATE *state) {          \
        BEGIN(DESERIALIZE);                                                                                  \
        return (V##Status)state_deserialize(inst, (const unsigned char *)bytes, size, state, #V #DESERIALIZE); \
    }

/* The calls that only change the mode, alike in both versions. */
#define MODE_CALLS(V, COMPONENT, ARG)                                                                         \
    V##Status V##ExitInitializationMode(COMPONENT ARG) {                                                     \
        BEGIN(ExitInitializationMode);                                                                       \
        return (V##Status)exit_initialization(inst);                                                         \
    }                                                                                                        \
    V##Status V##EnterEventMode(COMPONENT ARG) {                                                             \
        BEGIN(EnterEventMode);                                                                               \
        inst->state->mode = MODE_EVENT;                                                                      \
        return V##OK;                                                                                        \
    }                                                                                                        \
    V##Status V##EnterContinuousTimeMode(COMPONENT ARG) {                                                    \
        BEGIN(EnterContinuousTimeMode);                                                                      \
        inst->state->mode = MODE_CONTINUOUS;                                                                 \
        return V##OK;                                                                                        \
    }                                                                                                        \
    V##Status V##Terminate(COMPONENT ARG) {                                                                  \
        BEGIN(Terminate);                                                                                    \
        inst->state->mode = MODE_TERMINATED;                                                                 \
        return V##OK;                                                                                        \
    }                                                                                                        \
    V##Status V##Reset(COMPONENT ARG) {                                                                      \
        BEGIN(Reset);                                                                                        \
        instance_reset(inst);                                                                                \
        return V##OK;                                                                                        \
    }

/* The Model Exchange calls alike in both versions (REAL: the version's double): the
 * core's continuous states, nominals, no event indicators, nothing to do after a step. */
#define MODEL_EXCHANGE_CALLS(V, COMPONENT, ARG, REAL)                                                         \
    V##Status V##CompletedIntegratorStep(COMPONENT ARG, V##Boolean noSetFMUStatePriorToCurrentPoint,         \
                                         V##Boolean *enterEventMode, V##Boolean *terminateSimulation) {     \
        BEGIN(CompletedIntegratorStep);                                                                      \
        (void)noSetFMUStatePriorToCurrentPoint;                                                              \
        if (enterEventMode == NULL || terminateSimulation == NULL)                                           \
            return (V##Status)null_argument(inst, #V "CompletedIntegratorStep");                             \
        *enterEventMode = *terminateSimulation = V##False;                                                   \
        return V##OK;                                                                                        \
    }                                                                                                        \
    V##Status V##SetTime(COMPONENT ARG, REAL time) {                                                         \
        BEGIN(SetTime);                                                                                      \
        inst->state->time = time;                                                                            \
        return V##OK;                                                                                        \
    }                                                                                                        \
    V##Status V##SetContinuousStates(COMPONENT ARG, const REAL x[], size_t nx) {                             \
        BEGIN(SetContinuousStates);                                                                          \
        return (V##Status)set_states(inst, x, nx, #V "SetContinuousStates");                                 \
    }                                                                                                        \
    V##Status V##GetEventIndicators(COMPONENT ARG, REAL eventIndicators[], size_t ni) {                      \
        BEGIN(GetEventIndicators);                                                                           \
        (void)eventIndicators;                                                                               \
        return (V##Status)get_event_indicators(inst, ni, #V "GetEventIndicators");                           \
    }                                                                                                        \
    V##Status V##GetContinuousStates(COMPONENT ARG, REAL x[], size_t nx) {                                   \
        BEGIN(GetContinuousStates);                                                                          \
        return (V##Status)get_states(inst, x, nx, #V "GetContinuousStates");                                 \
    }                                                                                                        \
    V##Status V##GetNominalsOfContinuousStates(COMPONENT ARG, REAL nominals[], size_t nx) {                  \
        BEGIN(GetNominalsOfContinuousStates);                                                                \
        return (V##Status)get_nominals(inst, nominals, nx, #V "GetNominalsOfContinuousStates");              \
    }
#endif

#endif
