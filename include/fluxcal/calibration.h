/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_CALIBRATION_H
#define FLUXCAL_CALIBRATION_H

#include <stddef.h>
#include "export.h"
#include "fit.h"
#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A calibration, as one record: what a fit found, what it was found
 * against and how well, and everything that correcting readings with it
 * needs. fluxcal_calibrate() fills one (calibrate.h); libfluxcal-file reads
 * and writes it as the calibration file and in other tools' forms
 * (file.h); fluxcal_calibration_correct_n() corrects readings with any
 * kind. The record is plain data in the caller's memory: it may be copied,
 * kept and compared, and the library keeps no pointer to it.
 *
 * Growth follows the options structs' rule: fields are only ever added at
 * the end, under a new FLUXCAL_CALIBRATION_VERSION, and
 * fluxcal_calibration_init() says which version the caller's struct is. */

#define FLUXCAL_CALIBRATION_VERSION 4
/* Room for each name the record keeps (input, reference log), with its NUL. */
#define FLUXCAL_NAME_MAX 512
/* Room for the notes (below), with their NUL. */
#define FLUXCAL_NOTES_MAX 4096

/* What corrects a reading. Later kinds (a mounting rotation into a
 * vehicle's frame, the vehicle's own fields) get new values. */
typedef enum fluxcal_kind {
    FLUXCAL_KIND_SENSOR = 0,  /* the nine parameters: u = K^-1 A^-1 B2 - b */
    FLUXCAL_KIND_THERMAL = 1, /* the nine at t0_C with bias and scale linear in
                                 temperature (thermal.h): each reading needs
                                 its temperature */
    FLUXCAL_KIND_VECTOR = 2   /* the nine and the rotation from a reference
                                 frame (vector.h): the corrected field in
                                 that frame, R^T u */
} fluxcal_kind;

/* How the parameters were found. */
typedef enum fluxcal_method {
    FLUXCAL_METHOD_BATCH = 0,  /* fluxcal_fit(): closed-form start, Levenberg-Marquardt */
    FLUXCAL_METHOD_EKF = 1,    /* the online filter (ekf.h), one pass, in sample order */
    FLUXCAL_METHOD_VECTOR = 2, /* fluxcal_vector_fit(), against reference vectors */
    FLUXCAL_METHOD_MANUAL = 3, /* given, not fitted (a record filled by hand) */
    FLUXCAL_METHOD_GYRO = 4    /* the gyro's kinematics (calibrate.h's gyro_rad_s): kind
                                  VECTOR into the gyro's frame */
} fluxcal_method;

/* Which parameters a batch fit determines (MATLAB magcal's sym, diag and
 * eye; ArduPilot's sphere fit). A reduced model holds the others at their
 * nominal values (fluxcal_fit_options.held): what it holds is not
 * calibrated, and the result says so (FLUXCAL_WARN_REDUCED). */
typedef enum fluxcal_model {
    FLUXCAL_MODEL_FULL = 0,     /* all nine */
    FLUXCAL_MODEL_DIAGONAL = 1, /* biases and scale factors; the angles held at 0 */
    FLUXCAL_MODEL_OFFSETS = 2,  /* the biases; the scale factors held at 1 (relative:
                                   at one common value) and the angles at 0 */
    /* The sensor turned about one of its axes only (a vehicle on the
     * ground): the in-plane terms. The axis' bias (0), scale factor (1) and
     * the two angles that tie it to the others (0) are held. */
    FLUXCAL_MODEL_PLANAR_X = 3, /* turned about x: by bz ky kz gamma */
    FLUXCAL_MODEL_PLANAR_Y = 4, /* turned about y: bx bz kx kz beta */
    FLUXCAL_MODEL_PLANAR_Z = 5, /* turned about z: bx by kx ky alpha */
    /* The richest of full, diagonal, the planar ones and offsets that the
     * attitudes determine, in that order; result.model says which. */
    FLUXCAL_MODEL_AUTO = 6
} fluxcal_model;

/* Warnings: each a bit of fluxcal_calibration.warnings (and of
 * fluxcal_calibrate_result.warnings), for the front end to word
 * (libfluxcal-file's fluxcal_calibration_warning() has the words every
 * front end shows). None of them withholds the calibration. */
/* no field and no reference: the overall scale is not calibrated */
#define FLUXCAL_WARN_RELATIVE 0x1u
/* coverage below coverage_warning */
#define FLUXCAL_WARN_LOW_COVERAGE 0x2u
/* the residual RMS exceeds twice the noise the caller fixed */
#define FLUXCAL_WARN_NOISE_ABOVE_SIGMA 0x4u
/* ekf: the innovations do not match the covariance (consistency) */
#define FLUXCAL_WARN_INCONSISTENT 0x8u
/* ekf: samples were refused */
#define FLUXCAL_WARN_REFUSED 0x10u
/* ekf: the paper's filter never took over; the estimate is the quadric's */
#define FLUXCAL_WARN_NO_HANDOVER 0x20u
/* over 5 % of the readings repeat the one before them exactly (a logger that repeats a stale
 * value); they are not counted as information */
#define FLUXCAL_WARN_REPEATED 0x40u
/* readings were set aside (batch, thermal, vector) or lie beyond the gate (ekf) */
#define FLUXCAL_WARN_OUTLIERS 0x80u
/* the estimate moves with the stretch of the readings it comes from far beyond chance: residuals
 * correlated in time or a model that does not fit every attitude (correlation_widening) */
#define FLUXCAL_WARN_CORRELATED 0x100u
/* a reduced model was fitted (result.model): the parameters it held (result.held) are their
 * nominal values, not calibrated */
#define FLUXCAL_WARN_REDUCED 0x200u
/* a constant field was given beside a per-sample reference, which was used */
#define FLUXCAL_WARN_FIELD_UNUSED 0x400u
/* a per-sample magnitude was given beside reference vectors, which were used */
#define FLUXCAL_WARN_REFERENCE_UNUSED 0x800u
/* readings outside the reference log or in its gaps were left out (reference_log.dropped) */
#define FLUXCAL_WARN_REFERENCE_GAPS 0x1000u
/* temperatures were given, but the method or model fits no temperature terms */
#define FLUXCAL_WARN_TEMPERATURE_UNUSED 0x2000u
/* the temperatures do not determine the temperature terms (too little spread): the nine stand */
#define FLUXCAL_WARN_TEMPERATURE_UNDETERMINED 0x4000u
/* the temperature terms could not be fitted (temperature_status says why): the nine stand */
#define FLUXCAL_WARN_TEMPERATURE_FAILED 0x8000u

/* readings stuck at an axis's extreme (or flagged over range) were set aside (saturated) */
#define FLUXCAL_WARN_SATURATED 0x10000u
/* readings whose temperature lies far from their neighbours' were set aside */
#define FLUXCAL_WARN_TEMPERATURE_OUTLIERS 0x20000u
/* the readings' radius and the field differ by more than a factor 3, and a
 * unit was given all the same (radius_ratio) */
#define FLUXCAL_WARN_UNIT_MISMATCH 0x40000u
/* the first and second halves of the recording in time give estimates
 * further apart than their uncertainty allows (halves_difference) */
#define FLUXCAL_WARN_DRIFT 0x80000u
/* an attitude-aided fit with the readings' times, no lag taken: the fit's
 * profile over a lag puts it beyond 4 sigma and a tenth of a reading's
 * interval from 0 (record version 3: lag_s and lag_stddev_s hold it, with
 * has_lag 0) */
#define FLUXCAL_WARN_LAG 0x100000u
/* two magnetometers calibrated together disagree, after the alignment,
 * beyond what ArduPilot (90 deg, 60 deg in x-y, 200 mG in x-y) or PX4
 * (COM_ARM_MAG_ANG, 60 deg) arm with (consistency_*) */
#define FLUXCAL_WARN_SENSORS_DISAGREE 0x200000u
/* readings outside the attitude log or in its gaps were left out (attitude_log.dropped) */
#define FLUXCAL_WARN_ATTITUDE_GAPS 0x400000u
/* readings outside the other sensor's recording or in its gaps were left out
 * (against_log.dropped) */
#define FLUXCAL_WARN_SENSOR_GAPS 0x800000u

/* Models a comparison (FLUXCAL_MODEL_AUTO) weighs at most: all but auto. */
#define FLUXCAL_MODEL_CANDIDATES 6

/* One model as the comparison saw it (fluxcal_calibration.model_selection). */
typedef struct fluxcal_model_score {
    int model;                    /* fluxcal_model */
    int status;                   /* FLUXCAL_OK when it determined what it
                                     fits; else why not (FLUXCAL_ERR_UNOBSERVABLE,
                                     FLUXCAL_ERR_MODEL_MISMATCH, ...) */
    unsigned int free_parameters; /* the parameters it fits */
    double residual_rms_nT;       /* of the modulus over the readings every
                                     model is judged on, clipped at the common
                                     outlier limit; 0 when refused */
    double criterion;             /* the information criterion over the best
                                     accepted one's (0 for it; lower is
                                     better; docs/models.md); HUGE_VAL when
                                     refused */
    /* With FLUXCAL_ERR_MODEL_MISMATCH: the parameter it holds that the
     * readings reject (x order), the model that fits the readings better
     * and frees it (fluxcal_model), what that one puts it at and its
     * 1-sigma (nT, 1 or rad); -1 and 0 otherwise. */
    int held_parameter;
    int held_judged_by;
    double held_estimate, held_stddev;
} fluxcal_model_score;

/* Where a constant field came from. */
typedef enum fluxcal_field_source {
    FLUXCAL_FIELD_GIVEN = 0, /* a number (or no constant field at all) */
    FLUXCAL_FIELD_IGRF = 1   /* IGRF-14 (geomag.h) at a place and date */
} fluxcal_field_source;

/* Where a model's date came from, for the record. */
typedef enum fluxcal_date_source {
    FLUXCAL_DATE_NONE = 0,     /* a decimal year, no calendar date */
    FLUXCAL_DATE_GIVEN = 1,    /* given with the place */
    FLUXCAL_DATE_ACQUIRED = 2, /* the recording's acquisition date */
    FLUXCAL_DATE_TODAY = 3     /* the day of the fit */
} fluxcal_date_source;

/* The field model a constant field came from: source FLUXCAL_FIELD_IGRF,
 * the place (geodetic degrees, km above WGS84) and the decimal year, with
 * the calendar date it was taken from ("YYYY-MM-DD", "" for none). */
typedef struct fluxcal_field_model {
    int source; /* fluxcal_field_source */
    double latitude_deg, longitude_deg, altitude_km, decimal_year;
    char date[16];
    int date_source; /* fluxcal_date_source */
} fluxcal_field_model;

/* A separate scalar magnetometer's log the per-sample reference came from
 * (reference.h). */
typedef struct fluxcal_reference_log {
    int used;                       /* 1 when the reference came from a log */
    char file[FLUXCAL_NAME_MAX];    /* its name as the front end gave it */
    size_t entries;                 /* its entries */
    size_t dropped;                 /* readings outside it or in its gaps, left out */
    double offset_s, max_gap_s;     /* the clock offset and the largest gap bridged */
    double first_s, last_s;         /* the span of the readings' times */
    double log_first_s, log_last_s; /* the log's span, on the readings' clock */
} fluxcal_reference_log;

typedef struct fluxcal_calibration {
    unsigned int version; /* set by fluxcal_calibration_init */
    int kind;             /* fluxcal_kind */
    int method;           /* fluxcal_method */
    int reference;        /* fluxcal_reference: how |B| was known */
    int model;            /* fluxcal_model fitted (FULL for the other kinds) */
    unsigned int held;    /* the parameters a reduced model held, FLUXCAL_PARAM_BIT */

    /* The nine parameters (kind THERMAL: at t0_C) and their covariance,
     * row-major in x order (nT^2, 1, rad^2), with the 1-sigma values. */
    fluxcal_params params;
    double covariance[81];
    double stddev[9];

    /* kind THERMAL: b(T) = b0 + b1 (T - t0), k(T) = k0 (1 + k1 (T - t0)),
     * b0 and k0 in params. thermal_covariance is the fifteen's, in the order
     * b0, k0, angles, b1, k1 (nT, 1, rad, nT/K, 1/K); thermal_stddev the
     * 1-sigma of b1 (3) and k1 (3). */
    double t0_C;
    double bias_tempco_nT_per_K[3];
    double scale_tempco_per_K[3];
    double thermal_covariance[225];
    double thermal_stddev[6];
    /* The readings' temperature range, whenever temperatures were given
     * (with FLUXCAL_WARN_TEMPERATURE_UNDETERMINED too); has_temperature_range
     * 0 when none were. */
    int has_temperature_range;
    double temperature_range_C[2];
    int temperature_status; /* with FLUXCAL_WARN_TEMPERATURE_FAILED: the
                               thermal fit's status */

    /* kind VECTOR: R (row-major), u = R B_ref in the sensor's
     * orthogonalised frame, as roll, pitch, yaw (R = Rz(yaw) Ry(pitch)
     * Rx(roll)) with their 1-sigma. */
    double rotation[9];
    double rotation_rad[3];
    double rotation_stddev_rad[3];

    /* The field it was fitted against: the constant, the per-sample
     * reference's mean, the relative radius, or the reference vectors' mean
     * modulus; with a constant, its 1-sigma as |B| at the site (0: exact) and
     * the model it came from. */
    double field_nT;
    double field_sigma_nT;
    fluxcal_field_model field_model;
    fluxcal_reference_log reference_log;

    /* The unit of the raw readings the front end read (fit --unit): nT per
     * unit and its name. The record's numbers are nT whatever it is, and
     * so are fluxcal_calibration_correct_n()'s readings. */
    double unit_nT;
    char unit[16];
    /* The raw readings' mean modulus (nT): what a reading of this sensor
     * looks like, for telling a file in another unit. */
    double raw_radius_nT;

    /* How well it describes the readings it came from. */
    size_t samples;         /* readings fitted */
    double raw_rms_nT;      /* RMS of |B2| - |B| before correction (vector: |B2 - B_ref|) */
    double residual_rms_nT; /* after (vector: of the vector residual) */
    double coverage_raw;    /* sphere coverage of the readings as they are */
    double coverage;        /* of the corrected readings */
    double sigma_nT;        /* noise 1-sigma the covariance assumes */
    double noise_nT;        /* the noise the caller fixed; 0 when estimated */
    unsigned int iterations;
    int stop;                    /* fluxcal_stop (batch); FLUXCAL_STOP_NONE otherwise */
    double condition;            /* batch: of the scaled information matrix; 0 otherwise */
    double correlation_widening; /* >= 1 when judged (batch, ekf); 0 when not */
    size_t refused;              /* ekf: readings the filter refused */
    size_t handover;             /* ekf: readings in when the paper's filter took over */
    double consistency;          /* ekf: the consistency figure; 0 otherwise */
    size_t repeated;             /* readings identical to the one before */

    /* What was set aside. outliers, when not NULL, lists outliers_count
     * indices (0-based, in the order of the readings as given) in the
     * caller's memory; NULL when not listed. */
    int keep_outliers; /* 1: the fit was asked to set none aside */
    size_t outliers_count;
    double outlier_limit_nT;     /* 0 when none was judged */
    double outlier_run_limit_nT; /* batch: an outlier's neighbours beyond this went with it */
    const size_t *outliers;

    unsigned int warnings; /* FLUXCAL_WARN_* */
    /* Sentences for a person that no warning flag holds (a file's older
     * warnings, a front end's own), one per line; "" for none. */
    char notes[FLUXCAL_NOTES_MAX];

    /* Provenance: the fluxcal that fitted it and the readings' name. */
    char fluxcal_version[32];
    char input[FLUXCAL_NAME_MAX];

    /* Version 2 (libfluxcal 1.6). */
    /* The readings found before the fit that no calibration describes
     * are set aside, unless screened_kept (asked, or no room in the
     * workspace). Saturated ones: a run of equal values at the extreme of
     * an axis, or flagged over range by the device; per axis, how many
     * stuck and the values they stuck at, low and high (0 when none). */
    int screened_kept;
    size_t saturated;
    size_t saturated_axis[3];
    double saturation_low_nT[3], saturation_high_nT[3];
    /* Readings whose temperature lies far from their neighbours' (a bad
     * temperature reading). */
    size_t temperature_outliers;
    /* The readings' mean radius about their centre over the field: near 1
     * when they are in the unit the fit assumes (0 when not judged). */
    double radius_ratio;
    /* The models compared (FLUXCAL_MODEL_AUTO), the chosen first, then the
     * rest in order of the criterion; 0 entries when none was compared. */
    size_t model_candidates;
    fluxcal_model_score model_selection[FLUXCAL_MODEL_CANDIDATES];
    /* The recording's halves in time (batch): the second's estimate less
     * the first's (x order) and that over its 1-sigma; has_halves 0 when
     * not judged (too few readings). */
    int has_halves;
    double halves_difference[9];
    double halves_sigmas[9];

    /* Version 3 (libfluxcal 1.8). An attitude-aided calibration's readings
     * lag behind the attitude by lag_s (the reading at t saw the attitude
     * at t - lag_s); has_lag 0 when no lag was taken (-1 on a refusal: the
     * readings' times did not rise, so none could be). lag_estimated 1 when
     * the fit estimated it, with lag_stddev_s its 1-sigma (0 for one
     * given). With has_lag 0 and FLUXCAL_WARN_LAG, the lag the readings
     * suggest and its 1-sigma. */
    int has_lag;
    int lag_estimated;
    double lag_s;
    double lag_stddev_s;
    /* The accelerometer beside the sensor (options' accel): accel_status 1
     * when its alignment was found: accel_rotation, the magnetometer's
     * frame from the accelerometer's (v_mag = R v_acc, row-major; R =
     * Rz(yaw) Ry(pitch) Rx(roll) of accel_rotation_rad, with 1-sigma), and
     * the field's dip below the horizontal (the inclination), over
     * accel_readings readings at rest; -1 when gravity was seen in too few
     * directions to determine it (accel_span_rad: the widest angle between
     * two of its directions); 0 without an accelerometer. */
    int accel_status;
    size_t accel_readings;
    double accel_rotation[9];
    double accel_rotation_rad[3];
    double accel_rotation_stddev_rad[3];
    double dip_rad;
    double dip_stddev_rad;
    double accel_span_rad;
    /* Reference FLUXCAL_REFERENCE_SENSOR: the two sensors' corrected fields,
     * this one turned into the other's frame, over every reading: the angle
     * between them (RMS and largest), and in the other's x-y plane the
     * largest angle and length of their difference, as ArduPilot's
     * consistency check takes them (FLUXCAL_WARN_SENSORS_DISAGREE). */
    double consistency_angle_rms_rad;
    double consistency_angle_max_rad;
    double consistency_xy_angle_max_rad;
    double consistency_xy_length_max_nT;

    /* Version 4 (libfluxcal 1.9). The log the attitude came from (options'
     * attitude_log_*), as reference_log is for a scalar one: its name,
     * entries, the readings outside it or in its gaps left out, the clock
     * offset, the largest gap bridged and the spans; used 0 without one. */
    fluxcal_reference_log attitude_log;
    /* And the other sensor's recording (options' against_log_*), alike. */
    fluxcal_reference_log against_log;
} fluxcal_calibration;

/* The temperatures a reading may have, degC, exclusive: what the fit and
 * the correction take (the sample file's rule, docs/formats.md). */
#define FLUXCAL_TEMPERATURE_MIN_C (-273.15)
#define FLUXCAL_TEMPERATURE_MAX_C 1000.0

/* An empty record of the caller's version: the identity sensor, kind
 * SENSOR, method MANUAL, reference RELATIVE, unit nT, this library's
 * version; zero elsewhere. FLUXCAL_ERR_VERSION for an unknown version. */
FLUXCAL_API int fluxcal_calibration_init(fluxcal_calibration *calibration, unsigned int version);

/* FLUXCAL_OK when the record can correct readings: a known version and
 * kind, usable parameters (fluxcal_params_check), for THERMAL finite terms
 * and t0_C, for VECTOR a rotation (rows orthonormal to 1e-9, determinant
 * +1). FLUXCAL_ERR_VERSION, _INVALID_ARGUMENT (kind, rotation),
 * _NONFINITE or _BAD_PARAMS otherwise. */
FLUXCAL_API int fluxcal_calibration_check(const fluxcal_calibration *calibration);

/* 1 when correcting readings with the record needs each one's temperature
 * (kind THERMAL), 0 when it takes none. */
FLUXCAL_API int fluxcal_calibration_needs_temperature(const fluxcal_calibration *calibration);

/* The corrected field for n readings raw_nT (3 each, nT) with any kind:
 * THERMAL needs each reading's temperature in temperature_C (n, degC,
 * within the range above: FLUXCAL_ERR_NONFINITE or _INVALID_ARGUMENT
 * otherwise, before anything is written; FLUXCAL_ERR_MISSING_COLUMN when
 * NULL); the others take none (NULL;
 * FLUXCAL_ERR_INVALID_ARGUMENT when given, so that a temperature never
 * goes unused without a word). out_nT may be raw_nT. Readings are not
 * checked: a non-finite one gives a non-finite result for that reading.
 * FLUXCAL_ERR_BAD_PARAMS when the temperature terms are no model at a
 * reading's temperature (a scale factor no longer positive); what out
 * holds is then unspecified. */
FLUXCAL_API int fluxcal_calibration_correct_n(const fluxcal_calibration *calibration, size_t n,
                                              const double *raw_nT, const double *temperature_C,
                                              double *out_nT);

/* An attitude-aided record's corrected field (body frame: n x 3, as
 * fluxcal_calibration_correct_n() gives it) in NED, turned by each
 * reading's attitude as the fit took it: with times_s NULL, track_q holds
 * one attitude per reading (track_n = n, track_t_s NULL); with the
 * readings' times, the attitude at times_s[k] less the record's lag,
 * interpolated from track_n attitudes track_q at track_t_s (strictly
 * increasing, on the clock of times_s: for a log of its own, the
 * readings' times less its offset, as the fit took them) as
 * fluxcal_attitudes_at() does (which checks the four
 * entries around each reading, not the whole track, so that a reading at
 * a time costs the same as the whole file at once). A reading whose
 * attitude the track does not hold (outside it, or between two entries
 * more than max_gap_s apart; HUGE_VAL: no limit) gets NaN. out_nT may be
 * body_nT. FLUXCAL_ERR_INVALID_ARGUMENT for a record of another reference
 * or a track that is not one, _NONFINITE. Since 1.9. */
FLUXCAL_API int fluxcal_calibration_to_ned(const fluxcal_calibration *calibration, size_t n,
                                           const double *body_nT, const double *times_s,
                                           size_t track_n, const double *track_t_s,
                                           const double *track_q, double max_gap_s, double *out_nT);

/* The record's figures on these readings, by fluxcal_evaluate() with its
 * parameters: held-out data, or the readings an online filter took in
 * (fluxcal_ekf_calibration() has none). samples, raw_rms_nT,
 * residual_rms_nT, coverage_raw, coverage and raw_radius_nT become these
 * readings'; with reference_nT (n magnitudes) the reference becomes
 * per-sample and field_nT their mean, otherwise constant at field_nT
 * (> 0). The fluxcal_calibration_check() and fluxcal_evaluate() statuses;
 * on a failure the record is as it was. */
FLUXCAL_API int fluxcal_calibration_evaluate(fluxcal_calibration *calibration, size_t n,
                                             const double *raw_nT, const double *reference_nT,
                                             double field_nT);

/* What correcting readings with a record should know of them, gathered
 * over one call or many (a stream in chunks, in any order): readings whose
 * temperature lies outside the range the record was fitted over (its terms
 * are then extrapolated), and readings whose size is not that of the ones
 * it was fitted on (another unit, or another sensor). libfluxcal-file's
 * fluxcal_readings_warning() words them. */
#define FLUXCAL_READINGS_CHECK_VERSION 1
/* temperatures outside the record's temperature_range_C */
#define FLUXCAL_READINGS_OUTSIDE_TEMPERATURE 0x1u
/* the readings' mean modulus more than a factor 3 from the record's raw_radius_nT */
#define FLUXCAL_READINGS_OTHER_SIZE 0x2u
typedef struct fluxcal_readings_check {
    unsigned int version;                         /* FLUXCAL_READINGS_CHECK_VERSION */
    size_t readings;                              /* readings looked at */
    size_t outside_temperature;                   /* with a temperature outside the fitted range */
    double temperature_low_C, temperature_high_C; /* their temperatures' span */
    size_t moduli;                                /* readings with a finite modulus, and its sum */
    double modulus_sum_nT;
} fluxcal_readings_check;

FLUXCAL_API int fluxcal_readings_check_init(fluxcal_readings_check *check, unsigned int version);
/* Add n readings (and their temperatures, NULL for none) to check. */
FLUXCAL_API int fluxcal_calibration_check_readings(const fluxcal_calibration *calibration, size_t n,
                                                   const double *raw_nT,
                                                   const double *temperature_C,
                                                   fluxcal_readings_check *check);
/* Add what part gathered to into (the chunks of one stream). */
FLUXCAL_API int fluxcal_readings_check_add(fluxcal_readings_check *into,
                                           const fluxcal_readings_check *part);
/* The FLUXCAL_READINGS_* findings of a check under the record; with ratio
 * (may be NULL) the readings' mean modulus over the record's raw radius (0
 * when either is unknown). */
FLUXCAL_API unsigned int fluxcal_readings_findings(const fluxcal_calibration *calibration,
                                                   const fluxcal_readings_check *check,
                                                   double *ratio);

/* Names as every front end spells them (and the calibration file): NULL
 * for a value that is none of them. */
FLUXCAL_API const char *fluxcal_kind_name(int kind);     /* "sensor", "thermal", "vector" */
FLUXCAL_API const char *fluxcal_method_name(int method); /* "batch", "ekf", "vector", "manual",
                                                            "gyro" */
FLUXCAL_API const char *fluxcal_reference_name(int reference); /* "constant", "column",
                                                                  "relative", "vector" */
FLUXCAL_API const char *fluxcal_stop_name(int stop);           /* "none", "small step",
                                                                  "no improvement",
                                                                  "iteration limit" */
FLUXCAL_API const char *fluxcal_param_name(int index);         /* "bx" ... "gamma" */

#ifdef __cplusplus
}
#endif

#endif
