/*
 * Python's float semantics in C (see python_parity.h).
 */

#include "python_parity.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------------------------
 * Python's repr() of a float (shortest round-trip digits, Python's switch to
 * exponent notation), so that messages read exactly like the Python FMUs'.
 * ------------------------------------------------------------------------------ */
Repr py_repr(double x) {
    Repr r;
    char e[40], digits[20];
    int precision, n = 0, exponent, negative, i, pos = 0;
    const char *p;
    if (isnan(x)) {
        strcpy(r.text, "nan");
        return r;
    }
    if (isinf(x)) {
        strcpy(r.text, x > 0 ? "inf" : "-inf");
        return r;
    }
    if (x == 0.0) {
        strcpy(r.text, signbit(x) ? "-0.0" : "0.0");
        return r;
    }
    for (precision = 1; precision < 17; precision++) {
        snprintf(e, sizeof e, "%.*e", precision - 1, x);
        if (strtod(e, NULL) == x) break;
    }
    snprintf(e, sizeof e, "%.*e", precision - 1, x);
    /* e = [-]d[<point>ddd]e(+|-)XX; the decimal point depends on the locale */
    negative = e[0] == '-';
    for (p = e + negative; *p && *p != 'e' && *p != 'E'; p++)
        if (*p >= '0' && *p <= '9' && n < (int)sizeof digits - 1) digits[n++] = *p;
    digits[n] = '\0';
    exponent = *p ? (int)strtol(p + 1, NULL, 10) : 0;
    while (n > 1 && digits[n - 1] == '0') digits[--n] = '\0';
    if (negative) r.text[pos++] = '-';
    if (exponent >= -4 && exponent < 16) {
        if (exponent < 0) {
            r.text[pos++] = '0';
            r.text[pos++] = '.';
            for (i = 0; i < -exponent - 1; i++) r.text[pos++] = '0';
            for (i = 0; i < n; i++) r.text[pos++] = digits[i];
        } else {
            for (i = 0; i <= exponent; i++) r.text[pos++] = i < n ? digits[i] : '0';
            r.text[pos++] = '.';
            if (n > exponent + 1)
                for (i = exponent + 1; i < n; i++) r.text[pos++] = digits[i];
            else
                r.text[pos++] = '0';
        }
        r.text[pos] = '\0';
    } else {
        r.text[pos++] = digits[0];
        if (n > 1) {
            r.text[pos++] = '.';
            for (i = 1; i < n; i++) r.text[pos++] = digits[i];
        }
        snprintf(r.text + pos, sizeof r.text - (size_t)pos, "e%c%02d", exponent < 0 ? '-' : '+',
                 exponent < 0 ? -exponent : exponent);
    }
    return r;
}

/* CPython's float.__round__ without ndigits: to the nearest integer, ties to even. */
double py_round(double x) {
    double r = round(x);
    if (fabs(x - r) == 0.5) r = 2.0 * round(x / 2.0);
    return r;
}

/* ---------------------------------------------------------------------------------
 * Communication points as t0 + k h: CommunicationGrid of fmus/toolkit/pythonfmu_runtime.py.  A step
 * within 1e-12 of a 12-digit decimal is taken as that decimal (h0, from the first
 * step), a step within 1e-9 of h0 as h0, a time within 1e-9 s of t0 + k h0 as that
 * grid point; anything else is used as given.
 * ------------------------------------------------------------------------------ */
#define GRID_TOLERANCE 1e-9

void grid_snap(Grid *g, double *time, double *step) {
    double h0, quotient, k, point;
    if (!g->has_step) {
        char text[40];
        double decimal;
        snprintf(text, sizeof text, "%.12g", *step);
        decimal = strtod(text, NULL);
        h0 = fabs(decimal - *step) <= 1e-12 * fabs(*step) ? decimal : *step;
        /* Python takes no grid from a step that is not in (0, inf); neither does this. */
        if (!(isfinite(h0) && h0 > 0.0)) return;
        g->step = h0;
        g->has_step = 1;
    }
    h0 = g->step;
    if (fabs(*step - h0) <= 1e-9 * h0) *step = h0;
    quotient = (*time - g->start) / h0;
    if (!isfinite(quotient)) return; /* Python: round() raises; the time is used as given */
    k = py_round(quotient);
    point = g->start + k * h0;
    if (fabs(*time - point) <= GRID_TOLERANCE) *time = point;
}
