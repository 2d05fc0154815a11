/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "internal.h"

struct status_text {
    int code;
    const char *name;
    const char *message;
};

static const struct status_text status_texts[] = {
    {FLUXCAL_OK, "FLUXCAL_OK", "success"},
    {FLUXCAL_ERR_INVALID_ARGUMENT, "FLUXCAL_ERR_INVALID_ARGUMENT", "invalid argument"},
    {FLUXCAL_ERR_NONFINITE, "FLUXCAL_ERR_NONFINITE", "input is not a finite number"},
    {FLUXCAL_ERR_BAD_PARAMS, "FLUXCAL_ERR_BAD_PARAMS",
     "calibration parameters do not describe an invertible sensor"},
    {FLUXCAL_ERR_WORKSPACE_TOO_SMALL, "FLUXCAL_ERR_WORKSPACE_TOO_SMALL", "workspace is too small"},
    {FLUXCAL_ERR_WORKSPACE_MISALIGNED, "FLUXCAL_ERR_WORKSPACE_MISALIGNED",
     "workspace is not suitably aligned"},
    {FLUXCAL_ERR_VERSION, "FLUXCAL_ERR_VERSION", "unknown options or result struct version"},
    {FLUXCAL_ERR_TOO_FEW_SAMPLES, "FLUXCAL_ERR_TOO_FEW_SAMPLES", "too few samples to fit"},
    {FLUXCAL_ERR_UNOBSERVABLE, "FLUXCAL_ERR_UNOBSERVABLE",
     "the attitudes do not determine all parameters"},
    {FLUXCAL_ERR_NO_CONVERGENCE, "FLUXCAL_ERR_NO_CONVERGENCE", "the fit did not converge"},
    {FLUXCAL_ERR_NOT_POSITIVE_DEFINITE, "FLUXCAL_ERR_NOT_POSITIVE_DEFINITE",
     "covariance is not symmetric positive definite"},
    {FLUXCAL_ERR_BAD_REFERENCE, "FLUXCAL_ERR_BAD_REFERENCE", "reference magnitude is not positive"},
    {FLUXCAL_ERR_NUMERICAL, "FLUXCAL_ERR_NUMERICAL",
     "the update would make the state non-finite or invalid"},
    {FLUXCAL_ERR_GATED, "FLUXCAL_ERR_GATED", "the sample lies beyond the filter's innovation gate"},
    {FLUXCAL_ERR_NO_FIELD, "FLUXCAL_ERR_NO_FIELD",
     "the method needs the field's magnitude: a constant or a per-sample reference"},
    {FLUXCAL_ERR_OUTLIERS, "FLUXCAL_ERR_OUTLIERS",
     "more than a quarter of the readings lie beyond the outlier level"},
    {FLUXCAL_ERR_MISSING_COLUMN, "FLUXCAL_ERR_MISSING_COLUMN",
     "the calibration needs a column of the readings that was not given"},
    {FLUXCAL_ERR_BUFFER_TOO_SMALL, "FLUXCAL_ERR_BUFFER_TOO_SMALL", "the buffer is too small"},
    {FLUXCAL_ERR_BAD_FILE, "FLUXCAL_ERR_BAD_FILE", "not a calibration file this fluxcal reads"},
    {FLUXCAL_ERR_IO, "FLUXCAL_ERR_IO", "the file could not be read or written"},
    {FLUXCAL_ERR_EXISTS, "FLUXCAL_ERR_EXISTS", "the file exists"},
    {FLUXCAL_ERR_OUT_OF_MEMORY, "FLUXCAL_ERR_OUT_OF_MEMORY", "out of memory"},
    {FLUXCAL_ERR_MODEL_MISMATCH, "FLUXCAL_ERR_MODEL_MISMATCH",
     "the model holds a parameter at a value the readings reject"},
    {FLUXCAL_ERR_UNIT_MISMATCH, "FLUXCAL_ERR_UNIT_MISMATCH",
     "the readings and the field differ by more than a factor 3"},
};

static const struct status_text *find_status(int code)
{
    size_t i;
    for (i = 0; i < sizeof status_texts / sizeof status_texts[0]; i++)
        if (status_texts[i].code == code)
            return &status_texts[i];
    return NULL;
}

const char *fluxcal_strerror(int status)
{
    const struct status_text *t = find_status(status);
    return t ? t->message : "unknown fluxcal status";
}

const char *fluxcal_status_name(int status)
{
    const struct status_text *t = find_status(status);
    return t ? t->name : NULL;
}
