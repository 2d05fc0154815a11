/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "sensor_map.h"

void fluxcal_params_identity(fluxcal_params *params)
{
    int i;
    if (params == NULL)
        return;
    for (i = 0; i < 3; i++) {
        params->bias_nT[i] = 0.0;
        params->scale[i] = 1.0;
        params->nonorth_rad[i] = 0.0;
    }
}

int fluxcal_params_check(const fluxcal_params *params)
{
    int i;
    if (params == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (i = 0; i < 3; i++)
        if (!isfinite(params->bias_nT[i]) || !isfinite(params->scale[i]) ||
            !isfinite(params->nonorth_rad[i]))
            return FLUXCAL_ERR_NONFINITE;
    for (i = 0; i < 3; i++) {
        if (!(params->scale[i] > 0.0) || !isfinite(1.0 / params->scale[i]))
            return FLUXCAL_ERR_BAD_PARAMS;
        if (!(fabs(params->nonorth_rad[i]) <= FLUXCAL_MAX_ANGLE_RAD))
            return FLUXCAL_ERR_BAD_PARAMS;
    }
    return FLUXCAL_OK;
}

void fluxcal_params_to_vector(const fluxcal_params *params, double x[9])
{
    int i;
    if (params == NULL || x == NULL)
        return;
    for (i = 0; i < 3; i++) {
        x[i] = params->bias_nT[i];
        x[3 + i] = params->scale[i];
        x[6 + i] = params->nonorth_rad[i];
    }
}

void fluxcal_params_from_vector(fluxcal_params *params, const double x[9])
{
    int i;
    if (params == NULL || x == NULL)
        return;
    for (i = 0; i < 3; i++) {
        params->bias_nT[i] = x[i];
        params->scale[i] = x[3 + i];
        params->nonorth_rad[i] = x[6 + i];
    }
}

static void forward_one(const fluxcal_params *p, const double in[3], double out[3])
{
    double kv0 = p->scale[0] * (in[0] + p->bias_nT[0]);
    double kv1 = p->scale[1] * (in[1] + p->bias_nT[1]);
    double kv2 = p->scale[2] * (in[2] + p->bias_nT[2]);
    out[0] = kv0 + p->nonorth_rad[0] * kv1 + p->nonorth_rad[1] * kv2;
    out[1] = kv1 + p->nonorth_rad[2] * kv2;
    out[2] = kv2;
}

int fluxcal_forward_n(const fluxcal_params *params, size_t n, const double *in, double *out)
{
    size_t k;
    int rc = fluxcal_params_check(params);
    if (rc != FLUXCAL_OK)
        return rc;
    if (n > 0 && (in == NULL || out == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (k = 0; k < n; k++) {
        double v[3];
        v[0] = in[3 * k];
        v[1] = in[3 * k + 1];
        v[2] = in[3 * k + 2];
        forward_one(params, v, out + 3 * k);
    }
    return FLUXCAL_OK;
}

int fluxcal_forward(const fluxcal_params *params, const double true_nT[3], double raw_nT[3])
{
    if (true_nT == NULL || raw_nT == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    return fluxcal_forward_n(params, 1, true_nT, raw_nT);
}

int fluxcal_correct_n(const fluxcal_params *params, size_t n, const double *in, double *out)
{
    sensor_map m;
    size_t k;
    int rc = fluxcal_params_check(params);
    if (rc != FLUXCAL_OK)
        return rc;
    if (n > 0 && (in == NULL || out == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    sensor_map_from_params(&m, params);
    for (k = 0; k < n; k++) {
        double raw[3], w[3];
        raw[0] = in[3 * k];
        raw[1] = in[3 * k + 1];
        raw[2] = in[3 * k + 2];
        sensor_map_correct(&m, raw, w, out + 3 * k);
    }
    return FLUXCAL_OK;
}

int fluxcal_correct(const fluxcal_params *params, const double raw_nT[3], double true_nT[3])
{
    if (raw_nT == NULL || true_nT == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    return fluxcal_correct_n(params, 1, raw_nT, true_nT);
}
