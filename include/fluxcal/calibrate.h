/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_CALIBRATE_H
#define FLUXCAL_CALIBRATE_H

#include <stddef.h>
#include "calibration.h"
#include "export.h"
#include "fit.h"
#include "model.h"
#include "workspace.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A sample set to a calibration, the whole way: what `fluxcal-cli fit` and
 * the Python `fit` do, so every front end gets the same answer from the same
 * readings. It picks the reference (a per-sample array, a constant field, or
 * relative to the data's mean radius for the batch fit), runs the batch
 * maximum-likelihood fit or the online filter over the samples in order,
 * holds either to one observability rule (fit.h: a parameter whose 1-sigma,
 * as a field error, exceeds unobservable_limit is refused, named in the
 * mask), and computes the figures a user judges the result by.
 *
 * The stated uncertainty is for the readings as they are: readings that
 * repeat the one before them exactly carry no new information, so the
 * covariance is widened by (n - 9) / (n - repeats - 9) (their residuals
 * were counted as degrees of freedom too); and with the noise estimated
 * from nu residual degrees of freedom, the 1-sigma values are widened by
 * t_nu(Phi(3)) / 3 (Student's t; 1.036 at 80 readings, 78.6 at 10), so that
 * 3-sigma keeps its normal coverage however few the readings. The
 * observability rule then applies to the widened values. fluxcal_fit()'s
 * own covariance is the textbook one, sigma^2 (J^T J)^-1.
 *
 * Outliers: the batch fit sets aside readings whose modulus residual
 * exceeds a robust level, with the stretch of their neighbours a
 * disturbance spans (fit.h), unless keep_outliers is set. The filter gates
 * its innovations; what it took in before it could judge them (its first
 * readings) the pipeline finds with the batch fit's rule under the
 * filter's estimate, and runs it again without them (counted as refused).
 * result->outliers counts the readings set aside (batch) or beyond the
 * filter's gate, 8 sigma, under its estimate (ekf); outlier_limit_nT and
 * outlier_run_limit_nT are the rule, and fluxcal_calibrate_outliers()
 * lists them. More than a quarter of the readings beyond the level is a
 * refusal, FLUXCAL_ERR_OUTLIERS, for both. docs/outliers.md has the
 * argument.
 *
 * Residuals correlated in time (a slow disturbance, drift, a sensor that
 * filters its output) carry less information than as many independent
 * ones, and a model that fits some attitudes worse than others makes the
 * estimate depend on which were visited. Both show when the readings are
 * cut into 4 stretches in sample order and the estimate is taken without
 * each in turn (a delete-a-stretch jackknife, one Newton step each): a
 * parameter whose jackknife variance exceeds what the jackknife comes to
 * for white residuals beyond chance (2.08 times, chi^2_3 / 3's 90 % point)
 * is widened to it, after the observability rule (it says how well the
 * noise averages out, not what the attitudes determine);
 * correlation_widening is the largest widening of a 1-sigma, and evidence
 * beyond 7.03 times (its 99.99 % point) is a warning. docs/uncertainty.md. */

#define FLUXCAL_CALIBRATE_OPTIONS_VERSION 8
#define FLUXCAL_CALIBRATE_RESULT_VERSION 7
#define FLUXCAL_FIGURES_VERSION 2

/* The parameters a model holds, as a FLUXCAL_PARAM_BIT mask (0 for full or
 * auto; FLUXCAL_PARAM_ALL for a value that is no model). */
FLUXCAL_API unsigned int fluxcal_model_held(int model);
/* The model's name as the front ends spell it: "full", "diagonal",
 * "offsets", "planar-x", "planar-y", "planar-z", "auto"; NULL for a value
 * that is no model. */
FLUXCAL_API const char *fluxcal_model_name(int model);

typedef struct fluxcal_calibrate_options {
    unsigned int version;        /* FLUXCAL_CALIBRATE_OPTIONS_VERSION */
    int method;                  /* fluxcal_method; default BATCH */
    double field_nT;             /* constant |B| (> 0), or 0 for the reference
                                    array or, with neither, relative (batch) */
    double noise_nT;             /* the sensor's noise 1-sigma, fixed; 0 =
                                    estimate it (default) */
    double reference_noise_nT;   /* ekf: 1-sigma of the per-sample reference */
    unsigned int max_iterations; /* batch; default 200 */
    double tolerance;            /* batch; default 1e-9 */
    double unobservable_limit;   /* both; default 0.01 (fit.h) */
    double coverage_warning;     /* warn below this coverage; default 0.5 */
    double consistency_limit;    /* ekf: warn when the consistency figure is
                                    outside [1/limit, limit] and more than
                                    four standard errors, 4 sqrt(2/m) for m
                                    innovations, from 1; default 1.5 */
    /* version 2 */
    int keep_outliers;     /* batch: 1 sets no reading aside; default 0 */
    double outlier_sigmas; /* batch: the rejection level (fit.h); 0 =
                              automatic (default) */
    /* version 3 */
    double field_sigma_nT; /* 1-sigma of the constant field_nT as the true |B| at
                              the site (a model's, FLUXCAL_IGRF_TOTAL_SIGMA_NT);
                              default 0, exact. A field off by e scales the
                              corrected field by 1 + e / |B|: the three scale
                              factors by 1 - e / |B| and the biases by
                              1 + e / |B| together, which the covariance then
                              holds (a rank-one addition). */
    int model;             /* batch: fluxcal_model; default FULL. The
                              filter fits the full model only. */
    /* version 4: the stages around the fit, so that a calibration of any
     * kind is this one call. Each column is NULL when absent and otherwise
     * holds one entry per reading (three for vectors). */
    const double *temperature_C;        /* degC, in (-273.15, 1000): temperature
                                           terms (thermal.h), fitted after the nine
                                           by the full batch model when the spread
                                           determines them (else a warning says why
                                           and the nine stand); the record is then
                                           of kind THERMAL */
    const double *reference_vectors_nT; /* the field in a reference frame: the
                                           vector calibration (vector.h),
                                           kind VECTOR. It takes no constant
                                           field, log, filter or reduced model
                                           (FLUXCAL_ERR_INVALID_ARGUMENT); a
                                           per-sample magnitude beside it is
                                           not used (a warning) */
    const double *times_s;              /* seconds: with a log, below */
    /* A scalar magnetometer's log of log_count entries on its own clock
     * (fluxcal_reference_at(), reference.h): the per-sample reference at each
     * reading's time. The readings outside it or in its gaps are left out of
     * the fit (counted in the record's reference_log.dropped); outliers are
     * still listed by their place among the n. It needs times_s and takes
     * no reference_nT; the workspace then grows with n
     * (fluxcal_calibrate_workspace_size_for). */
    size_t log_count;
    const double *log_t_s, *log_nT;
    double log_offset_s;  /* the log's clock plus this is the readings'; default 0 */
    double log_max_gap_s; /* default 5 */
    /* A constant field from a model: field_model.source FLUXCAL_FIELD_IGRF
     * with its place and decimal_year (field_nT 0): |B| is IGRF-14's there,
     * and the record keeps the model. */
    fluxcal_field_model field_model;
    /* In version 4 a negative field_sigma_nT (the default) is the source's
     * own: 0 for a number, FLUXCAL_IGRF_TOTAL_SIGMA_NT for a model. */
    /* Where to list the readings set aside (the record's outliers then
     * points here): up to outlier_capacity indices among the n, in order;
     * NULL for no list (the count is in the record all the same). */
    size_t *outlier_indices;
    size_t outlier_capacity;
    /* For the record only, copied in: the readings' name, the log's name,
     * and the unit the front end read them in (NULL: none, "nT"; unit_nT 0
     * or 1: nT). The readings given here are nT whatever it was. */
    const char *input_name;
    const char *reference_log_name;
    const char *unit_name;
    double unit_nT;
    /* version 5: readings that no calibration describes are found before
     * the fit and set aside (counted in the record, with a warning):
     * saturated ones, stuck at an axis's extreme or flagged by the device,
     * and those whose temperature lies far from their neighbours'. The rest
     * are gathered in the workspace, which fluxcal_calibrate_workspace_size_for()
     * sizes for it; in a smaller one (fluxcal_calibrate_workspace_size()) they
     * are found and warned about but kept. The readings' radius is also
     * judged against the field: more than a factor 3 apart is
     * FLUXCAL_ERR_UNIT_MISMATCH unless unit_name or unit_nT says the unit
     * (a warning then). */
    const unsigned char *over_range; /* per reading, nonzero where the device
                                        flagged an axis over its range; NULL
                                        when it says nothing */
    int keep_saturated;              /* 1: set no saturated reading aside (they
                                        are counted and warned about all the
                                        same); default 0 */
    /* version 6: the vehicle's attitude per reading, which with the field's
     * vector in NED makes a vector reference in the body frame: the vector
     * calibration (vector.h) then finds the nine parameters and R, the
     * mounting rotation (the sensor's frame from the body's), and the record
     * says FLUXCAL_REFERENCE_ATTITUDE. attitude_q: n x 4, qw qx qy qz, the
     * rotation from the body frame to NED (unit, scalar first;
     * fluxcal_quaternion_from_euler() from roll, pitch, yaw). The field:
     * field_ned_per_reading_nT (n x 3), else field_ned_nT when not all 0,
     * else IGRF-14's vector at field_model (FLUXCAL_ERR_NO_FIELD without
     * any). field_sigma_nT is then the NED field's 1-sigma per component,
     * carried into the covariance (default: IGRF's for the model, 0 for a
     * field given). Not with reference vectors, a log, the filter or a
     * reduced model (FLUXCAL_ERR_INVALID_ARGUMENT); the workspace must be
     * fluxcal_calibrate_workspace_size_for()'s. */
    const double *attitude_q;
    double field_ned_nT[3];
    const double *field_ned_per_reading_nT;
    /* version 7: with an attitude, the readings' lag behind it: the reading
     * at times_s[k] saw the attitude at times_s[k] - lag, interpolated from
     * the attitudes at times_s (n, strictly increasing: cubic, as
     * fluxcal_attitudes_at()); readings whose attitude then falls outside
     * the recording are left out. lag_s is a lag known (default 0); with
     * estimate_lag the lag is estimated within max_lag_s of it (default
     * 2 s) by the fit's profile over it, and its 1-sigma (the larger of the
     * profile's curvature and the jackknife over four stretches) goes into
     * the twelve's covariance. The record keeps it (record version 3). */
    int estimate_lag;
    double lag_s;
    double max_lag_s;
    /* version 7 too: an accelerometer's readings beside the magnetometer's
     * (n x 3, any unit: only their direction counts), NULL for none. At
     * rest the angle between gravity and the field is the same in every
     * attitude: the rotation between the two sensors' axes and the field's
     * dip follow from that (the dot-product constraint, docs/attitude.md),
     * with 1-sigma, over the readings whose acceleration is within 2 % of
     * the median (the others moved). Gravity seen in too few directions to
     * determine the rotation is FLUXCAL_ERR_UNOBSERVABLE. */
    const double *accel;
    /* version 7 too: another magnetometer beside this one, its calibration
     * (against) and its raw readings taken with these (against_raw_nT, n x
     * 3): its corrected field is the vector reference, so the fit is the
     * vector calibration of this sensor into the other's frame (reference
     * FLUXCAL_REFERENCE_SENSOR; a thermal calibration's readings take
     * temperature_C), and the record says how consistent the two are
     * after it, against the limits ArduPilot and PX4 arm by. Not with
     * another reference, a log, the filter or a reduced model. */
    const fluxcal_calibration *against;
    const double *against_raw_nT;
    /* version 8: a gyro's rates beside the readings (n x 3, rad/s, in the
     * gyro's frame), with times_s (n, strictly increasing): gyro-aided
     * calibration, for when no field model and no attitude is trusted.
     * The field is fixed in space, so in the gyro's frame it turns against
     * the rates, dB/dt = -w x B: over each interval between two readings
     * that fixes the nine parameters but their common scale, the rotation
     * R from the gyro's frame (the record's kind VECTOR, method GYRO) and
     * the gyro's bias (the result's, not the record's: it changes at each
     * power-up), from rotations of any size about at least two axes.
     * The scale comes from field_nT or a field model (reference CONSTANT,
     * with field_sigma_nT), else from the readings' spread (RELATIVE, a
     * warning). Not with another reference, a log, an attitude, the
     * filter, a reduced model or a lag (FLUXCAL_OPTIONS_GYRO_ALONE).
     * Readings set aside before the fit break the intervals they sit in.
     * docs/attitude.md. */
    const double *gyro_rad_s;
    /* version 8 too: the attitude from a log of its own instead of
     * attitude_q: attitude_log_count attitudes (attitude_log_q, 4 each, as
     * attitude_q's) at attitude_log_t_s (strictly increasing) on the log's
     * clock, which plus attitude_log_offset_s is the readings' (times_s,
     * required). Each reading's attitude is the log's at its time (less a
     * lag), interpolated as fluxcal_attitudes_at() does; readings outside
     * the log or in its gaps longer than attitude_log_max_gap_s (default
     * 1 s: a vehicle turns) are left out, and the record's attitude_log
     * says how many (FLUXCAL_WARN_ATTITUDE_GAPS). Not with attitude_q
     * (FLUXCAL_OPTIONS_ATTITUDE_TWICE). attitude_log_name is for the record. */
    size_t attitude_log_count;
    const double *attitude_log_t_s, *attitude_log_q;
    double attitude_log_offset_s;
    double attitude_log_max_gap_s;
    const char *attitude_log_name;
    /* version 8 too: the other sensor's raw readings (against) from a
     * recording of its own instead of against_raw_nT: against_log_count
     * readings (against_log_raw_nT, 3 each) at against_log_t_s (strictly
     * increasing) on its clock, which plus against_log_offset_s is these
     * readings' (times_s, required). Each reading's reference is the
     * other's corrected field at its time: the other's raw readings there
     * (cubic between them, as the field turns) corrected by its
     * calibration, with this reading's temperature for a thermal one.
     * Readings outside the recording or in its gaps longer than
     * against_log_max_gap_s (default 1 s) are left out, and the record's
     * against_log says how many (FLUXCAL_WARN_SENSOR_GAPS). */
    size_t against_log_count;
    const double *against_log_t_s, *against_log_raw_nT;
    double against_log_offset_s;
    double against_log_max_gap_s;
    const char *against_log_name;
} fluxcal_calibrate_options;

typedef struct fluxcal_calibrate_result {
    unsigned int version;  /* set by fluxcal_calibrate_result_init */
    int method;            /* fluxcal_method */
    int reference;         /* fluxcal_reference */
    fluxcal_params params; /* identity on a refusal */
    double covariance[81]; /* row-major, x order (nT^2, 1, rad^2) */
    double stddev[9];
    double raw_rms_nT;         /* RMS of |B2_k| - |B_k| */
    double residual_rms_nT;    /* RMS of |u_k| - |B_k| */
    double sigma_nT;           /* noise 1-sigma the covariance assumes */
    double field_nT;           /* the constant, the relative radius, or the
                                  reference array's mean */
    double coverage_raw;       /* sphere coverage of the readings as they are */
    double coverage;           /* as seen through the estimate (on a
                                  refusal, through the best one there was) */
    double condition;          /* batch: of the scaled information matrix;
                                  0 for ekf */
    unsigned int iterations;   /* batch */
    int stop;                  /* batch: fluxcal_stop */
    unsigned int unobservable; /* FLUXCAL_PARAM_BIT mask with
                                  FLUXCAL_ERR_UNOBSERVABLE */
    unsigned int warnings;     /* FLUXCAL_WARN_* */
    size_t samples;            /* fitted: given, less those outside a log */
    size_t refused;            /* ekf: samples the filter refused */
    size_t handover;           /* ekf: samples taken in when the paper's
                                  filter took over (0: it did not) */
    double consistency;        /* ekf: mean normalised innovation squared
                                  (fluxcal_ekf_stats); 0 for batch */
    size_t repeated;           /* readings identical to the one before */
    double noise_dof;          /* residual degrees of freedom of the noise
                                  estimate (readings less repeats less 9);
                                  0 when the noise was given */
    /* version 2 */
    size_t outliers;             /* readings whose modulus residual under
                                    params exceeds outlier_limit_nT */
    double outlier_limit_nT;     /* 0 when the batch fit kept every reading */
    double outlier_run_limit_nT; /* batch: its neighbours in an unbroken run
                                    beyond this went with an outlier (fit.h);
                                    ekf: outlier_limit_nT */
    double correlation_widening; /* the 1-sigma values' widening for the
                                    residuals' correlation in time (>= 1;
                                    docs/uncertainty.md) */
    /* version 3 */
    int model;              /* the fluxcal_model fitted (auto: the one it chose) */
    unsigned int held;      /* the parameters it held (fluxcal_model_held) */
    int determinable_model; /* on FLUXCAL_ERR_UNOBSERVABLE (batch): the richest
                               reduced model the attitudes determine, or -1
                               for none; else the model fitted */
    /* version 4: the calibration as a record, with the stages of options
     * version 4 in it (the fields above are then the nine-parameter fit's,
     * before temperature terms). On a refusal it holds what was tried (kind,
     * method, reference, samples, coverage, the log's span) with the
     * identity sensor. With reference vectors, unobservable bits 9, 10, 11
     * name roll, pitch and yaw. */
    fluxcal_calibration calibration;
    /* version 5: the record above is of FLUXCAL_CALIBRATION_VERSION 2
     * (version 4's is of version 1); version 6's of version 3; nothing is
     * added here. */
    /* version 7: a gyro-aided fit's estimate of the gyro's bias (rad/s, its
     * frame; what it reads at rest) and its 1-sigma; 0 otherwise. */
    double gyro_bias_rad_s[3];
    double gyro_bias_stddev_rad_s[3];
} fluxcal_calibrate_result;

FLUXCAL_API int fluxcal_calibrate_options_init(fluxcal_calibrate_options *options,
                                               unsigned int version);
FLUXCAL_API int fluxcal_calibrate_result_init(fluxcal_calibrate_result *result,
                                              unsigned int version);

/* Independent of the number of samples: enough for every call without a
 * reference log (with options of version 5, readings found before the fit
 * that no calibration describes are then kept, with a warning). */
FLUXCAL_API size_t fluxcal_calibrate_workspace_size(void);
/* Enough for these options and n readings: fluxcal_calibrate_workspace_size()
 * but with a reference log (options->log_count > 0), whose readings are
 * gathered in it; SIZE_MAX when that does not fit in memory. options may
 * be NULL for the defaults. */
FLUXCAL_API size_t fluxcal_calibrate_workspace_size_for(const fluxcal_calibrate_options *options,
                                                        size_t n);

/* What fluxcal_calibrate() refuses in its options before it looks at a
 * reading. The values are fixed forever; libfluxcal-file words them
 * (fluxcal_calibrate_options_words). Since 1.8. */
enum {
    FLUXCAL_OPTIONS_OK = 0,
    FLUXCAL_OPTIONS_VERSION = 1,               /* a version this library does not know */
    FLUXCAL_OPTIONS_NOT_FINITE = 2,            /* a number is NaN or infinite */
    FLUXCAL_OPTIONS_NEGATIVE = 3,              /* a magnitude, noise or unit below 0 */
    FLUXCAL_OPTIONS_METHOD = 4,                /* not FLUXCAL_METHOD_BATCH or _EKF */
    FLUXCAL_OPTIONS_MODEL = 5,                 /* not a FLUXCAL_MODEL_* */
    FLUXCAL_OPTIONS_EKF_MODEL = 6,             /* the filter with a reduced model */
    FLUXCAL_OPTIONS_CONSISTENCY = 7,           /* consistency_limit not above 1 */
    FLUXCAL_OPTIONS_OUTLIER_LIST = 8,          /* an outlier_capacity without the list */
    FLUXCAL_OPTIONS_FIELD_MODEL = 9,           /* field_model.source not known */
    FLUXCAL_OPTIONS_FIELD_TWICE = 10,          /* two of field_nT, a model, field_ned_nT */
    FLUXCAL_OPTIONS_REFERENCE_TWICE = 11,      /* a per-sample reference and a log */
    FLUXCAL_OPTIONS_LOG_TIMES = 12,            /* a log without the readings' times */
    FLUXCAL_OPTIONS_TIMES_WITHOUT_LOG = 13,    /* the readings' times without a log */
    FLUXCAL_OPTIONS_VECTOR_TWICE = 14,         /* reference vectors and an attitude */
    FLUXCAL_OPTIONS_VECTOR_ALONE = 15,         /* reference vectors with a field or log */
    FLUXCAL_OPTIONS_ATTITUDE_ALONE = 16,       /* an attitude with a log, ekf or model */
    FLUXCAL_OPTIONS_NED_WITHOUT_ATTITUDE = 17, /* the field's NED vector, no attitude */
    FLUXCAL_OPTIONS_ATTITUDE_NO_FIELD = 18,    /* an attitude, no NED vector nor model */
    FLUXCAL_OPTIONS_SIGMA_WITHOUT_FIELD = 19,  /* field_sigma_nT with no field to widen */
    FLUXCAL_OPTIONS_EKF_NO_FIELD = 20,         /* the filter with no field or reference */
    FLUXCAL_OPTIONS_LAG_WITHOUT_ATTITUDE = 21, /* a lag with no attitude to lag behind */
    FLUXCAL_OPTIONS_LAG_WITHOUT_TIMES = 22,    /* a lag with no times to take it over */
    FLUXCAL_OPTIONS_AGAINST_INCOMPLETE = 23,   /* another sensor's calibration or readings alone */
    FLUXCAL_OPTIONS_AGAINST_ALONE = 24,        /* another sensor with another reference */
    FLUXCAL_OPTIONS_GYRO_WITHOUT_TIMES = 25,   /* a gyro's rates with no times to turn over */
    FLUXCAL_OPTIONS_GYRO_ALONE = 26,           /* a gyro with another reference, a log,
                                                  an attitude, ekf, a model or a lag */
    FLUXCAL_OPTIONS_ATTITUDE_TWICE = 27,       /* attitude_q and an attitude log */
    FLUXCAL_OPTIONS_ATTITUDE_LOG_TIMES = 28,   /* an attitude log without the readings' times */
    FLUXCAL_OPTIONS_AGAINST_LOG = 29           /* the other's recording: with its raw readings
                                                  too, without its calibration or the
                                                  readings' times */
};

/* The first problem fluxcal_calibrate() would find in options (NULL: the
 * defaults, which have none), given whether it is passed a per-sample
 * reference array (with_reference); *member (member may be NULL) names
 * the member at fault for FLUXCAL_OPTIONS_NOT_FINITE and _NEGATIVE, else
 * NULL. fluxcal_calibrate() returns FLUXCAL_ERR_NONFINITE for the first,
 * FLUXCAL_ERR_NO_FIELD for _ATTITUDE_NO_FIELD and _EKF_NO_FIELD,
 * FLUXCAL_ERR_VERSION for _VERSION, FLUXCAL_ERR_INVALID_ARGUMENT for the
 * others. */
FLUXCAL_API int fluxcal_calibrate_options_problem(const fluxcal_calibrate_options *options,
                                                  int with_reference, const char **member);

/* An older options struct is read only up to its own size (a version 1's
 * readings get the robust fit); an older result is filled only as far as
 * its version reaches. */

/* Calibrate from n readings raw_nT ((n,3)) with reference_nT NULL or n
 * magnitudes; options may be NULL for the defaults.
 *
 * Returns FLUXCAL_OK (result complete), or: FLUXCAL_ERR_TOO_FEW_SAMPLES;
 * FLUXCAL_ERR_OUTLIERS with result->outliers and outlier_limit_nT filled;
 * FLUXCAL_ERR_UNOBSERVABLE with result->unobservable naming the parameters
 * and result->coverage_raw/coverage filled; FLUXCAL_ERR_NO_FIELD for the
 * filter without a field or reference; FLUXCAL_ERR_NO_CONVERGENCE with the
 * last batch iterate; FLUXCAL_ERR_NONFINITE / BAD_REFERENCE for the batch
 * fit's inputs (the filter refuses such samples one by one instead); or an
 * argument error. */
FLUXCAL_API int fluxcal_calibrate(const fluxcal_calibrate_options *options, size_t n,
                                  const double *raw_nT, const double *reference_nT, void *workspace,
                                  size_t workspace_size, fluxcal_calibrate_result *result);

/* The 0-based indices, in input order, of the readings result counted as
 * outliers: the same n readings and reference given to fluxcal_calibrate().
 * For a calibration with temperature terms, reference vectors or a log,
 * whose rule this does not know, FLUXCAL_ERR_INVALID_ARGUMENT: such a call
 * lists them itself (options->outlier_indices).
 * Up to capacity indices are written (indices may be NULL when capacity is
 * 0); *count gets how many there are. FLUXCAL_ERR_INVALID_ARGUMENT when the
 * readings are not the ones result describes (n differs). */
FLUXCAL_API int fluxcal_calibrate_outliers(const fluxcal_calibrate_result *result, size_t n,
                                           const double *raw_nT, const double *reference_nT,
                                           size_t *indices, size_t capacity, size_t *count);

/* How well parameters describe readings: the figures fluxcal_calibrate()
 * reports, for any parameters on any readings (held-out data, say). */
typedef struct fluxcal_figures {
    unsigned int version;   /* FLUXCAL_FIGURES_VERSION */
    double raw_rms_nT;      /* RMS of |B2_k| - |B_k| */
    double residual_rms_nT; /* RMS of |u_k| - |B_k| */
    double field_nT;        /* the constant, or the reference array's mean */
    double coverage_raw;    /* of the readings as they are */
    double coverage;        /* of the corrected readings */
    /* version 2 */
    double raw_radius_nT; /* the readings' mean modulus, as they are */
} fluxcal_figures;

FLUXCAL_API int fluxcal_figures_init(fluxcal_figures *figures, unsigned int version);

/* |B_k| is reference_nT[k] when it is not NULL, else field_nT (> 0). The
 * samples must be finite (FLUXCAL_ERR_NONFINITE) and n > 0. */
FLUXCAL_API int fluxcal_evaluate(const fluxcal_params *params, size_t n, const double *raw_nT,
                                 const double *reference_nT, double field_nT,
                                 fluxcal_figures *figures);

#ifdef __cplusplus
}
#endif

#endif
