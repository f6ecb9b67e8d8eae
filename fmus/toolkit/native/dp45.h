/*
 * The Dormand-Prince 5(4) integrator of fmus/ToraPlant/toraplant_physics.py
 * (DormandPrince45.advance_by and ._trial), generic over the model: it steps any
 * n continuous states y' = f(y) with the model's own derivative functions, in
 * exactly Python's order of operations, so that C and Python agree to the last bit.
 * No FMI here; its memory (Dp45) is plain data and lives in the FMU state.
 */
#ifndef DP45_H
#define DP45_H

#include <stddef.h>
#include <stdint.h>

#define DP45_MAX_STATES 16

typedef struct {
    double rtol, atol;
    double step_size;      /* the proposal carried to the next call, if has_step_size */
    int32_t has_step_size; /* Python's step_size is not None */
    int32_t reserved;
    int64_t substeps, rejected;
} Dp45;

/* dy = f(y); NULL, or the text of the exception Python raises (the state left the
 * domain of the model). */
typedef const char *(*Dp45Derivatives)(const void *context, const double *y, double *dy);

typedef struct {
    size_t n;              /* number of states (<= DP45_MAX_STATES) */
    Dp45Derivatives first; /* f at the start of a step (Python's derivative()) */
    const void *first_context;
    Dp45Derivatives stage; /* f at the stages; NULL: undefined (every trial fails) */
    const void *stage_context;
} Dp45System;

/* The state after `duration` from y0, on the step's own clock from 0 (`start` only
 * labels messages).  Returns 0, or 1 with the IntegrationError's text in message[]. */
int dp45_advance(Dp45 *it, const Dp45System *system, const double *y0, double duration, double start,
                 double *y_out, char *message, size_t capacity);

#endif
