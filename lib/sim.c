/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "internal.h"

#define DEG (3.14159265358979323846 / 180.0)
#define SIM_OPTIONS_V1_SIZE offsetof(fluxcal_sim_options, temperature_low_C)

struct fluxcal_sim {
    uint32_t tag;
    fluxcal_sim_options options;
    size_t produced;
    /* GSL's generator object, its state kept in this workspace right after
     * the struct; the state pointer is re-derived on every call so the
     * handle never holds a pointer of its own. */
    gsl_rng rng;
};

static size_t sim_header_size(void)
{
    return FLUXCAL_ALIGN_UP(sizeof(struct fluxcal_sim));
}

void fluxcal_params_paper_table1(fluxcal_params *params)
{
    if (params == NULL)
        return;
    params->bias_nT[0] = 53.0;
    params->bias_nT[1] = 26.0;
    params->bias_nT[2] = 81.0;
    params->scale[0] = 1.002;
    params->scale[1] = 1.001;
    params->scale[2] = 0.998;
    params->nonorth_rad[0] = 0.15 * DEG;
    params->nonorth_rad[1] = 0.08 * DEG;
    params->nonorth_rad[2] = -0.03 * DEG;
}

int fluxcal_sim_options_init(fluxcal_sim_options *options, unsigned int version)
{
    if (options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != 1 && version != FLUXCAL_SIM_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(options, 0, version == 1 ? SIM_OPTIONS_V1_SIZE : sizeof *options);
    options->version = version;
    options->seed = 1;
    options->count = 80;
    options->rate_hz = 10.0;
    options->field_nT = 50000.0;
    options->drift_nT = 0.0;
    options->noise_nT = 1.0;
    fluxcal_params_paper_table1(&options->truth);
    options->reference_noise_nT = 0.0;
    if (version >= 2) {
        options->temperature_low_C = 25.0;
        options->temperature_high_C = 25.0;
        options->t0_C = 25.0;
    }
    return FLUXCAL_OK;
}

size_t fluxcal_sim_workspace_size(void)
{
    return sim_header_size() + FLUXCAL_ALIGN_UP(gsl_rng_mt19937->size);
}

/* The caller's options, of version 1 or 2, as a version 2 struct. */
static int read_options(const fluxcal_sim_options *given, fluxcal_sim_options *o)
{
    if (given->version != 1 && given->version != FLUXCAL_SIM_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_sim_options_init(o, FLUXCAL_SIM_OPTIONS_VERSION);
    memcpy(o, given, given->version == 1 ? SIM_OPTIONS_V1_SIZE : sizeof *o);
    o->version = FLUXCAL_SIM_OPTIONS_VERSION;
    return FLUXCAL_OK;
}

static fluxcal_thermal_params sim_thermal(const fluxcal_sim_options *o)
{
    fluxcal_thermal_params t;
    t.at_t0 = o->truth;
    t.t0_C = o->t0_C;
    memcpy(t.bias_tempco_nT_per_K, o->bias_tempco_nT_per_K, sizeof t.bias_tempco_nT_per_K);
    memcpy(t.scale_tempco_per_K, o->scale_tempco_per_K, sizeof t.scale_tempco_per_K);
    return t;
}

/* Up from low to high over the first half of the run, down over the
 * second; the middle reading (the earlier of two) is at high, the first and
 * the last at low. */
static double sim_temperature(const fluxcal_sim_options *o, size_t index)
{
    size_t peak = (o->count - 1) / 2;
    double rise;
    if (index <= peak)
        rise = peak > 0 ? (double)index / (double)peak : 0.0;
    else
        rise = (double)(o->count - 1 - index) / (double)(o->count - 1 - peak);
    return o->temperature_low_C + (o->temperature_high_C - o->temperature_low_C) * rise;
}

static int check_options(const fluxcal_sim_options *o)
{
    fluxcal_thermal_params thermal = sim_thermal(o);
    fluxcal_params at;
    int i;
    if (!isfinite(o->rate_hz) || !isfinite(o->field_nT) || !isfinite(o->drift_nT) ||
        !isfinite(o->noise_nT) || !isfinite(o->reference_noise_nT) ||
        !isfinite(o->temperature_low_C) || !isfinite(o->temperature_high_C) || !isfinite(o->t0_C))
        return FLUXCAL_ERR_NONFINITE;
    for (i = 0; i < 3; i++)
        if (!isfinite(o->bias_tempco_nT_per_K[i]) || !isfinite(o->scale_tempco_per_K[i]))
            return FLUXCAL_ERR_NONFINITE;
    if (o->count == 0 || !(o->rate_hz > 0.0) || !(o->field_nT > 0.0) ||
        !(o->field_nT + o->drift_nT > 0.0) || o->noise_nT < 0.0 || o->reference_noise_nT < 0.0 ||
        fluxcal_check_temperatures(1, &o->temperature_low_C) != FLUXCAL_OK ||
        fluxcal_check_temperatures(1, &o->temperature_high_C) != FLUXCAL_OK)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    /* the sensor must be one at both ends of its temperature range */
    if (fluxcal_thermal_at(&thermal, o->temperature_low_C, &at) != FLUXCAL_OK ||
        fluxcal_thermal_at(&thermal, o->temperature_high_C, &at) != FLUXCAL_OK)
        return FLUXCAL_ERR_BAD_PARAMS;
    return fluxcal_params_check(&o->truth);
}

static gsl_rng *sim_rng(fluxcal_sim *sim)
{
    sim->rng.type = gsl_rng_mt19937;
    sim->rng.state = (char *)sim + sim_header_size();
    return &sim->rng;
}

int fluxcal_sim_init(void *workspace, size_t workspace_size, const fluxcal_sim_options *options,
                     fluxcal_sim **sim)
{
    struct fluxcal_sim *s;
    fluxcal_sim_options own;
    int rc;
    if (sim == NULL || options == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    *sim = NULL;
    rc = read_options(options, &own);
    if (rc == FLUXCAL_OK)
        rc = check_options(&own);
    if (rc != FLUXCAL_OK)
        return rc;
    rc = fluxcal_workspace_claim(workspace, workspace_size, fluxcal_sim_workspace_size());
    if (rc != FLUXCAL_OK)
        return rc;
    s = (struct fluxcal_sim *)workspace;
    s->options = own;
    s->produced = 0;
    gsl_rng_set(sim_rng(s), options->seed);
    s->tag = FLUXCAL_TAG_SIM;
    *sim = s;
    return FLUXCAL_OK;
}

int fluxcal_sim_columns_init(fluxcal_sim_columns *columns, unsigned int version)
{
    if (columns == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_SIM_COLUMNS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(columns, 0, sizeof *columns);
    columns->version = version;
    return FLUXCAL_OK;
}

int fluxcal_sim_read(fluxcal_sim *sim, size_t n, double *raw_nT, double *reference_nT, double *t_s,
                     double *true_nT, size_t *produced)
{
    fluxcal_sim_columns columns;
    fluxcal_sim_columns_init(&columns, FLUXCAL_SIM_COLUMNS_VERSION);
    columns.raw_nT = raw_nT;
    columns.reference_nT = reference_nT;
    columns.t_s = t_s;
    columns.true_nT = true_nT;
    return fluxcal_sim_read_columns(sim, n, &columns, produced);
}

int fluxcal_sim_read_columns(fluxcal_sim *sim, size_t n, const fluxcal_sim_columns *columns,
                             size_t *produced)
{
    const fluxcal_sim_options *o;
    fluxcal_thermal_params thermal;
    gsl_rng *rng;
    size_t k, todo;
    if (produced != NULL)
        *produced = 0;
    if (columns == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (columns->version != FLUXCAL_SIM_COLUMNS_VERSION)
        return FLUXCAL_ERR_VERSION;
    if (sim == NULL || sim->tag != FLUXCAL_TAG_SIM || (n > 0 && columns->raw_nT == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    o = &sim->options;
    thermal = sim_thermal(o);
    rng = sim_rng(sim);
    todo = o->count - sim->produced;
    if (todo > n)
        todo = n;
    for (k = 0; k < todo; k++) {
        size_t index = sim->produced + k;
        double progress = o->count > 1 ? (double)index / (double)(o->count - 1) : 0.0;
        double field = o->field_nT + o->drift_nT * progress;
        double temperature = sim_temperature(o, index);
        double dir[3], b[3], noisy[3], ref_noise;
        fluxcal_params at;
        int i;
        /* A fixed number of draws per sample, whatever the caller asks
         * for, so a seed gives the same readings with or without the
         * optional outputs. */
        gsl_ran_dir_3d(rng, &dir[0], &dir[1], &dir[2]);
        for (i = 0; i < 3; i++) {
            b[i] = field * dir[i];
            noisy[i] = b[i] + gsl_ran_gaussian(rng, 1.0) * o->noise_nT;
        }
        ref_noise = gsl_ran_gaussian(rng, 1.0) * o->reference_noise_nT;
        /* checked at both ends of the range at init, so usable between */
        fluxcal_thermal_at(&thermal, temperature, &at);
        fluxcal_forward(&at, noisy, columns->raw_nT + 3 * k);
        if (columns->reference_nT)
            columns->reference_nT[k] = field + ref_noise;
        if (columns->t_s)
            columns->t_s[k] = (double)index / o->rate_hz;
        if (columns->true_nT)
            for (i = 0; i < 3; i++)
                columns->true_nT[3 * k + i] = b[i];
        if (columns->temperature_C)
            columns->temperature_C[k] = temperature;
    }
    sim->produced += todo;
    if (produced != NULL)
        *produced = todo;
    return FLUXCAL_OK;
}
