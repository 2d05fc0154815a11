/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fluxcal_calibrate()'s stages (calibrate.c runs them in order): the
 * reference log, then the vector calibration or the nine parameters
 * (batch or filter), then the temperature terms. Each fills the result and
 * its record as far as it goes. */
#ifndef FLUXCAL_LIB_CALIBRATE_STAGES_H
#define FLUXCAL_LIB_CALIBRATE_STAGES_H

#include "sensor_map.h"

/* The readings the stages fit: the caller's, or those a reference log
 * covers, gathered in the workspace past the fit's part. */
typedef struct calibrate_job {
    const fluxcal_calibrate_options *o; /* a current struct, the field resolved */
    unsigned int caller_version;        /* the caller's options version */
    size_t given;                       /* readings given */
    size_t n;                           /* readings fitted */
    const double *raw, *reference, *temperature, *vectors;
    double *body; /* with an attitude: the field in the body frame, n x 3 (the vectors) */
    const size_t *kept_index; /* each fitted reading's place among those given; NULL: the same */
    void *ws;                 /* the fit's (or the filter's) workspace */
    size_t ws_size;
    int room_to_set_aside; /* the workspace has the readings' part past the fit's */
    /* an estimated lag's variance (s^2) and the twelve's change per second
     * of it, for their covariance; 0 without */
    double lag_variance;
    double lag_jacobian[12];
    void *accel_space;         /* with an accelerometer: its part of the workspace, past the rest */
    int against;               /* the vectors are another sensor's corrected field */
    const double *against_raw; /* and its raw readings, one per fitted reading (3 each) */
} calibrate_job;

/* The workspace's first part: the fit's or the filter's, whichever is larger. */
size_t calibrate_fit_workspace_size(void);

/* With options->log_count: the readings within the log, their |B| from it,
 * and their temperatures, into the workspace past its first part. */
int stage_reference_log(calibrate_job *job, fluxcal_calibrate_result *r);
/* Options version 5 (screen.c): the saturated readings and those with a
 * stray temperature set aside, into the same part of the workspace, and
 * the readings' size judged against the field. */
int stage_screen(calibrate_job *job, fluxcal_calibrate_result *r);
/* The field in the body frame for each reading, from options' attitude and
 * its NED field (per reading, or ned, n x 3 into body). FLUXCAL_ERR_INVALID_ARGUMENT
 * for an attitude that is not a unit quaternion (to 1e-6), _NONFINITE. */
int calibrate_body_references(const fluxcal_calibrate_options *o, size_t n, const double ned[3],
                              double *body);
/* The workspace a lag takes per reading given, past the body-frame
 * references. */
size_t calibrate_lag_space_per_reading(void);
/* A lag (options version 7): the readings whose attitude the recording
 * holds at every lag within reach, their attitudes at their times less the
 * lag (estimated when asked) into the workspace, and job made of them
 * (job->o becomes lagged, whose attitude they are); the record's lag. */
int calibrate_lag(calibrate_job *job, fluxcal_calibrate_options *lagged,
                  fluxcal_calibrate_result *r);
/* The workspace an accelerometer takes per reading given. */
size_t calibrate_accel_space_per_reading(void);
/* An accelerometer's alignment to the sensor (options' accel) on the
 * record the fit filled: the readings' unit vectors go into
 * job->accel_space. FLUXCAL_ERR_UNOBSERVABLE when gravity was seen in too
 * few directions. */
int stage_accel(const calibrate_job *job, fluxcal_calibrate_result *r);
/* Gyro-aided calibration (options' gyro_rad_s, calibrate_gyro.c), record
 * and all. */
int stage_gyro(const calibrate_job *job, fluxcal_calibrate_result *r);
/* The workspace another sensor's recording takes per reading given, past
 * the readings' part. */
size_t calibrate_against_log_space_per_reading(void);
/* Another sensor's recording (options' against_log_*): the readings it
 * covers, its raw readings at their times and its corrected field there
 * (into refs, the readings' part of the workspace, then the rest), and job
 * made of them; the record's against_log. */
int calibrate_against_log(calibrate_job *job, double *refs, fluxcal_calibrate_result *r);
/* The vector calibration (vector.h), record and all. */
int stage_vector(const calibrate_job *job, fluxcal_calibrate_result *r);
/* The nine parameters by the batch fit (with the model's choice) or the
 * filter, with the figures, the widening and the warnings; the result's
 * version 3 fields. */
int stage_nine(const calibrate_job *job, fluxcal_calibrate_result *r);
/* The batch fit's part of stage_nine (models.c): the model asked for, or
 * auto's choice among the candidates by evidence, into the result and the
 * record's model_selection; FLUXCAL_ERR_MODEL_MISMATCH for a reduced model
 * whose held value the readings reject. */
int calibrate_models(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                     const double *reference, void *ws, size_t ws_size,
                     fluxcal_calibrate_result *r);
/* The filter's part of stage_nine. */
int calibrate_ekf(const fluxcal_calibrate_options *o, size_t n, const double *raw,
                  const double *reference, void *ws, size_t ws_size, fluxcal_calibrate_result *r);
/* Temperature terms on the record stage_nine filled. */
int stage_thermal(const calibrate_job *job, fluxcal_calibrate_result *r);

/* The readings the nine-parameter result r set aside, by its rule
 * (fluxcal_calibrate_outliers). */
int calibrate_nine_outliers(const fluxcal_calibrate_result *r, size_t n, const double *raw,
                            const double *reference, size_t *indices, size_t capacity,
                            size_t *count);
/* The first min(count, capacity) indices of the caller's list, from places
 * among the fitted readings to places among those given. */
void calibrate_map_outliers(const calibrate_job *job, size_t count);

/* |v| without overflow or underflow on the way; HUGE_VAL beyond the doubles. */
double calibrate_modulus(const double v[3]);
/* A reading the figures can take: finite, with a positive reference. */
int calibrate_usable(const double *raw, const double *reference, size_t k);
/* fluxcal_evaluate()'s figures over the usable readings (all of them,
 * unless skip_unusable lets the filter's refusals pass). */
int calibrate_figures(const fluxcal_params *params, size_t n, const double *raw,
                      const double *reference, double field, int skip_unusable,
                      fluxcal_figures *fig);
/* The readings' size over the field (screen.c's unit check); 0 without a field. */
double calibrate_radius_ratio(size_t n, const double *raw, double field);
/* The readings' mean modulus, over those that have one. */
double calibrate_raw_radius(size_t n, const double *raw);
/* The covariance times variance, held to the observability rule again: a
 * refusal when it then says nothing. */
int calibrate_widen(const fluxcal_calibrate_options *o, fluxcal_calibrate_result *r,
                    double variance);
/* A constant field's 1-sigma share (its 1-sigma over |B|) along v in a
 * dim x dim covariance and its 1-sigma values: the rank-one addition that
 * scaling to a field off by e makes. */
void calibrate_add_field_share(size_t dim, const double *v, double share, double *covariance,
                               double *stddev);
/* Whether a usable reading corrected to u is beyond the outlier limit. */
int calibrate_outlier_under(const double u[3], double field, double limit);

#endif
