/* SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef FLUXCAL_STATUS_H
#define FLUXCAL_STATUS_H

#include "export.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Every fallible call returns one of these. The values are part of the ABI
 * and never change; new codes only ever get new, more negative values. */
typedef enum fluxcal_status {
    FLUXCAL_OK = 0,
    /* A required pointer was NULL, a count was zero or an option out of range. */
    FLUXCAL_ERR_INVALID_ARGUMENT = -1,
    /* An input number (sample, reference, option, parameter) was NaN or infinite. */
    FLUXCAL_ERR_NONFINITE = -2,
    /* Calibration parameters are not a usable model: a scale factor that is
     * not positive, an angle outside the small-angle model, a singular map. */
    FLUXCAL_ERR_BAD_PARAMS = -3,
    /* The caller's workspace is smaller than the *_workspace_size() answer. */
    FLUXCAL_ERR_WORKSPACE_TOO_SMALL = -4,
    /* The caller's workspace is not aligned to FLUXCAL_WORKSPACE_ALIGNMENT. */
    FLUXCAL_ERR_WORKSPACE_MISALIGNED = -5,
    /* An options or result struct carries a version this library does not know. */
    FLUXCAL_ERR_VERSION = -6,
    /* Fewer samples than the fit needs (FLUXCAL_FIT_MIN_SAMPLES). */
    FLUXCAL_ERR_TOO_FEW_SAMPLES = -7,
    /* The attitudes do not determine some parameters; the result's
     * unobservable mask names them. */
    FLUXCAL_ERR_UNOBSERVABLE = -8,
    /* The iteration limit was reached before the fit converged. */
    FLUXCAL_ERR_NO_CONVERGENCE = -9,
    /* A covariance given by the caller is not symmetric positive definite. */
    FLUXCAL_ERR_NOT_POSITIVE_DEFINITE = -10,
    /* A reference magnitude was zero or negative. */
    FLUXCAL_ERR_BAD_REFERENCE = -11,
    /* A step would have produced a non-finite or indefinite state; the
     * state was left as it was before the call. */
    FLUXCAL_ERR_NUMERICAL = -12,
    /* The filter refused a sample whose innovation lies beyond its gate
     * (fluxcal_ekf_options.gate); the state was left as it was. */
    FLUXCAL_ERR_GATED = -13,
    /* The method needs the field's magnitude (a constant or a per-sample
     * reference) and was given neither. */
    FLUXCAL_ERR_NO_FIELD = -14,
    /* More than a quarter of the readings lie beyond the outlier level of
     * the robust fit: no calibration describes the recording as a whole. */
    FLUXCAL_ERR_OUTLIERS = -15,
    /* The calibration needs a column of the readings that was not given
     * (each reading's temperature, for temperature terms). */
    FLUXCAL_ERR_MISSING_COLUMN = -16,
    /* The caller's buffer cannot hold the text; *needed says how much would
     * (libfluxcal-file). */
    FLUXCAL_ERR_BUFFER_TOO_SMALL = -17,
    /* A calibration file that is not one, or not one this library reads; the
     * message names the key and the problem (libfluxcal-file). */
    FLUXCAL_ERR_BAD_FILE = -18,
    /* The system refused to read or write a file; the message says why
     * (libfluxcal-file). */
    FLUXCAL_ERR_IO = -19,
    /* The file to write exists and replacing it was not asked for
     * (libfluxcal-file). */
    FLUXCAL_ERR_EXISTS = -20,
    /* An allocation failed (libfluxcal-file; the core never allocates). */
    FLUXCAL_ERR_OUT_OF_MEMORY = -21,
    /* The model holds a parameter at its nominal value where the readings
     * put it far from there (the record's model_selection says which). */
    FLUXCAL_ERR_MODEL_MISMATCH = -22,
    /* The readings' radius and the field differ by more than a factor 3:
     * readings in another unit than the one given (or none given), or the
     * wrong field. */
    FLUXCAL_ERR_UNIT_MISMATCH = -23
} fluxcal_status;

/* A sentence for a person, e.g. "workspace is too small". Never NULL; an
 * unknown code gives "unknown fluxcal status". */
FLUXCAL_API const char *fluxcal_strerror(int status);
/* The enumerator's name, e.g. "FLUXCAL_ERR_UNOBSERVABLE", or NULL when unknown. */
FLUXCAL_API const char *fluxcal_status_name(int status);

#ifdef __cplusplus
}
#endif

#endif
