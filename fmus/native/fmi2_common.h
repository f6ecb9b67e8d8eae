/*
 * The FMI 2.0 co-simulation layer shared by the project's native FMUs (in the
 * manner of Reference-FMUs' src/): instantiation, the mode state machine, get/set by
 * value reference with type and causality checks, logging, FMU state get/set/
 * serialize, and the t0 + k h communication grid of fmus/support.py.
 *
 * A model provides one `const Model MODEL` (its variable table and hooks, below) and
 * keeps its own data in the model part of the FMU state.  The variable table is
 * written as an X-macro, X(name, start, kind), in value-reference order; kind is
 * FIXED, TUNABLE, CALCULATED, INPUT or OUTPUT, with _INTEGER or _BOOLEAN appended
 * for variables that are not Reals.  Every value is stored as a double (exact for
 * fmi2Integer and fmi2Boolean), so an FMU state has no pointers and is copied and
 * serialized with memcpy.
 */
#ifndef FMI2_COMMON_H
#define FMI2_COMMON_H

#include <stddef.h>
#include <stdint.h>

#include "fmi2Functions.h"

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

/* The build passes -DMODEL_GUID="..."; compiled without it, the GUID is not checked. */
#ifndef MODEL_GUID
#define MODEL_GUID ""
#endif

typedef enum {
    MODE_INSTANTIATED = 1,
    MODE_INITIALIZATION,
    MODE_STEP,
    MODE_TERMINATED,
    MODE_ERROR,
} Mode;

extern const char *const MODE_NAMES[];

#define MESSAGE_CAPACITY 2048

/* Communication points as t0 + k h: CommunicationGrid of fmus/support.py. */
typedef struct {
    double start, step; /* t0 and h0 (h0 if has_step) */
    int32_t has_step;
    int32_t reserved;
} Grid;

void grid_snap(Grid *g, double *time, double *step);

/* The head of every FMU state; the values (double[n_variables]) and the model's
 * data follow it in one block. */
typedef struct {
    uint32_t magic; /* Model.state_magic */
    uint32_t mode;
    double time; /* the last communication point reached */
    Grid grid;
} StateHead;

typedef struct Instance Instance;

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
    /* In instantiated and initialization mode, before fmi2GetReal: let outputs and
     * calculated parameters follow the parameters.  May be NULL. */
    fmi2Status (*preview)(Instance *inst);
    /* fmi2ExitInitializationMode: validate, set up the model data, publish. */
    fmi2Status (*exit_initialization)(Instance *inst);
    /* A tunable parameter set in step mode (its old value given): take it over,
     * or restore it and refuse.  May be NULL (nothing to do). */
    fmi2Status (*retune)(Instance *inst, fmi2ValueReference vr, double old_value);
    /* fmi2DoStep, with time and step snapped to the grid (raw_time as the master
     * gave it, for messages).  An error puts the instance in error mode. */
    fmi2Status (*do_step)(Instance *inst, double raw_time, double time, double step);
    /* Plausibility of the model data of an FMU state given to the FMU. */
    int (*valid_data)(const void *data);
} Model;

extern const Model MODEL; /* defined by the model's file */

struct Instance {
    uint32_t magic;
    StateHead *state;
    char *instance_name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    int logging_on;
    unsigned categories; /* bit i: the i-th log category enabled */
};

static inline double *fmu_values(const Instance *inst) { return (double *)(void *)(inst->state + 1); }
static inline void *fmu_data(const Instance *inst) { return fmu_values(inst) + MODEL.n_variables; }

/* Log "<instance>: <message>" with fmi2Error and return fmi2Error. */
fmi2Status fmu_fail(Instance *inst, const char *message);
/* Log "<instance>: <message>" with fmi2Warning. */
void fmu_warn(Instance *inst, const char *message);

/* -- Python's float semantics, so that C and Python agree to the last bit and in
 *    their messages. -------------------------------------------------------------- */
typedef struct {
    char text[40];
} Repr;

Repr py_repr(double x); /* repr() of a float */
/* min(a, b), max(a, b): the first argument unless the second is strictly smaller
 * (larger); this also fixes what happens with a NaN. */
static inline double py_min(double a, double b) { return b < a ? b : a; }
static inline double py_max(double a, double b) { return b > a ? b : a; }
double py_round(double x); /* round() of a float: ties to even */

/* Python's exception texts, for the messages of failed steps. */
#define DIVISION_BY_ZERO "float division by zero"
#define DOMAIN_ERROR "math domain error"

#endif
