/*
 * Python's float semantics in C, so that the native models and their Python twins
 * agree to the last bit and in their messages: repr() of a float, round(), min()/
 * max() with Python's NaN behaviour, the exception texts, and the t0 + k h
 * communication grid of fmus/toolkit/pythonfmu_runtime.py (CommunicationGrid).  No FMI here.
 */
#ifndef PYTHON_PARITY_H
#define PYTHON_PARITY_H

#include <stdint.h>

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

/* Communication points as t0 + k h: CommunicationGrid of fmus/toolkit/pythonfmu_runtime.py. */
typedef struct {
    double start, step; /* t0 and h0 (h0 if has_step) */
    int32_t has_step;
    int32_t reserved;
} Grid;

/* Snap a master's (time, step) onto the grid, learning h0 from the first step. */
void grid_snap(Grid *g, double *time, double *step);

#endif
