/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Calibration files (docs/formats.md): JSON, read and written with
 * jansson. Angles are degrees in the file and radians in memory (angles.h). */
#ifndef FLUXCAL_CLI_CALFILE_H
#define FLUXCAL_CLI_CALFILE_H

#include <stddef.h>

#include <fluxcal/fluxcal.h>

#define CALFILE_FORMAT "fluxcal-calibration"
#define CALFILE_VERSION 1
/* calibration.reference for a vector calibration (fit with ref_x, ref_y,
 * ref_z columns), beside the fluxcal_reference values: "vector" in the
 * file, which then holds the rotation to the reference frame. */
#define CALFILE_REFERENCE_VECTOR 100

typedef struct calibration {
    fluxcal_params params;
    double covariance[81]; /* x order; nT, 1, rad */
    double stddev[9];      /* x order; nT, 1, rad */
    int reference;         /* fluxcal_reference, or CALFILE_REFERENCE_VECTOR */
    double rotation[9];    /* vector: R (row-major), u = R B_ref */
    double rotation_rad[3], rotation_stddev_rad[3]; /* roll, pitch, yaw */
    /* Temperature terms (fit with a temp column; thermal.h): params are
     * then those at t0_C, and apply needs each reading's temperature. */
    int has_thermal;
    fluxcal_thermal_params thermal;
    double thermal_range_C[2];
    double bias_tempco_stddev[3], scale_tempco_stddev[3];
    double thermal_covariance[225]; /* b0 k0 angles b1 k1; nT, 1, rad, nT/K, 1/K */
    double field_nT;                /* the constant field, the reference mean, or the
                                       relative radius */
    /* Where a constant field came from when a model gave it (fit --field
     * igrf:...), for fit to write: model NULL when none; the reader leaves
     * it so (apply does not need it). */
    struct {
        const char *model; /* FLUXCAL_IGRF_NAME */
        double latitude_deg, longitude_deg, altitude_km, decimal_year;
        const char *date;        /* YYYY-MM-DD, or "" for a decimal year */
        const char *date_source; /* "given", "the file's acquisition date", "today" */
    } field_model;
    /* The per-sample reference when it came from a separate log (fit
     * --reference), for fit to write: file NULL when it did not. */
    struct {
        const char *file;
        size_t entries, dropped;
        double offset_s, max_gap_s;
    } reference_log;
    char method[16]; /* "batch" or "ekf" */
    /* A reduced model (fit --model), for fit to write: NULL for the full
     * one; held, the parameters it held (FLUXCAL_PARAM_BIT). */
    const char *model;
    unsigned int held;
    size_t samples;
    double raw_rms_nT, residual_rms_nT, coverage;
    char fluxcal_version[32];
    /* Written by fit for people; not needed to apply. */
    double sigma_nT;
    unsigned int iterations;
    const char *stop; /* NULL: not written */
    double condition;
    /* What the fit set aside (fluxcal_calibrate_outliers), for fit to
     * write; the reader leaves them empty. */
    const size_t *outliers;
    size_t outliers_count;
    double outlier_limit_nT;     /* 0: none was to be set aside */
    double correlation_widening; /* 0: not written */
    /* The unit of the sample files it was fitted on and applies to (fit
     * --unit): nT per unit, 0 or 1 for nT, and its name ("uT", "counts"). */
    double unit_nT;
    char unit[16];
} calibration;

/* bx by bz kx ky kz alpha beta gamma: the x order's names. */
extern const char *const calfile_parameter_names[9];

/* The file's text (malloc'd, NUL-terminated, ending in a newline), or NULL
 * when out of memory. 'warnings' (count n) go into a "warnings" array;
 * 'input' (may be NULL) names the sample file. */
char *calfile_format(const calibration *cal, const char *input, const char *const *warnings,
                     size_t n_warnings);
/* Read and check a calibration file; 0, or -1 with message set. */
int calfile_load(const char *path, calibration *cal, char *message, size_t size);
/* The same for a file's text in memory; name is what messages call it. */
int calfile_parse_text(const char *text, size_t length, const char *name, calibration *cal,
                       char *message, size_t size);
/* The reference kind's name in the file. */
const char *calfile_reference_name(int reference);

#endif
