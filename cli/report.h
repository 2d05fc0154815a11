/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The fit report: one self-contained SVG (no scripts, no external files)
 * with the modulus before and after correction against the reference (the
 * paper's Figs. 2 and 5), a histogram of the residuals and the attitudes on
 * an equal-area map of the sphere with the coverage cells. */
#ifndef FLUXCAL_CLI_REPORT_H
#define FLUXCAL_CLI_REPORT_H

#include <stddef.h>
#include <stdio.h>

#include <fluxcal/fluxcal.h>

typedef struct report_input {
    const char *input;     /* the sample file's name */
    const char *method;    /* for the subtitle */
    const char *reference; /* how |B| was known, for the subtitle */
    size_t n;
    const double *raw;            /* 3n */
    const double *modulus_before; /* n */
    const double *modulus_after;  /* n */
    const double *reference_nT;   /* n */
    const fluxcal_params *params;
    double raw_rms_nT, residual_rms_nT, coverage;
    const unsigned char *outlier; /* n flags, or NULL: the readings the fit
                                     set aside, marked in the plot after
                                     correction and left out of its scale
                                     and of the histogram */
    size_t n_outliers;
} report_input;

/* 0, or -1 when out of memory; write errors show in ferror(out). Plots of
 * many samples are reduced (a min/max envelope per pixel column, a bounded
 * number of map points), so the file stays small whatever n is. */
int report_write(FILE *out, const report_input *in);

#endif
