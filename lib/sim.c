/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "internal.h"

#define DEG (3.14159265358979323846 / 180.0)
#define SIM_OPTIONS_V1_SIZE offsetof(fluxcal_sim_options, temperature_low_C)
#define SIM_OPTIONS_V2_SIZE offsetof(fluxcal_sim_options, vehicle)
#define SIM_OPTIONS_V3_SIZE offsetof(fluxcal_sim_options, second)
#define STANDARD_GRAVITY_M_S2 9.80665
#define TWO_PI (2.0 * 3.14159265358979323846)
#define SIM_COLUMNS_V1_SIZE offsetof(fluxcal_sim_columns, attitude_q)
#define SIM_COLUMNS_V2_SIZE offsetof(fluxcal_sim_columns, raw2_nT)

struct fluxcal_sim {
    uint32_t tag;
    fluxcal_sim_options options;
    size_t produced;
    double phase[3]; /* a vehicle's: where its roll, pitch and yaw start */
    /* GSL's generator object, its state kept in this workspace right after
     * the struct; the state pointer is re-derived on every call so the
     * handle never holds a pointer of its own. */
    gsl_rng rng;
    /* The second magnetometer's noise comes from a generator of its own so
     * that the first's readings do not change with it; a second MT19937
     * would double the workspace that callers have sized, so it is a
     * SplitMix64 (Steele, Lea and Flood 2014) in the struct. */
    uint64_t second_state;
};

static size_t sim_header_size(void)
{
    return FLUXCAL_ALIGN_UP(sizeof(struct fluxcal_sim));
}

static size_t options_size(unsigned int version)
{
    return version == 1   ? SIM_OPTIONS_V1_SIZE
           : version == 2 ? SIM_OPTIONS_V2_SIZE
           : version == 3 ? SIM_OPTIONS_V3_SIZE
                          : sizeof(fluxcal_sim_options);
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
    if (version < 1 || version > FLUXCAL_SIM_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(options, 0, options_size(version));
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
    if (version >= 3) {
        options->accel_noise_m_s2 = 0.01;
        options->gyro_noise_rad_s = 0.001;
    }
    if (version >= 4) {
        static const fluxcal_params second = {
            {-40.0, 60.0, 25.0}, {0.998, 1.003, 1.001}, {-0.1 * DEG, 0.05 * DEG, 0.12 * DEG}};
        options->second_truth = second;
        options->second_noise_nT = 1.0;
    }
    return FLUXCAL_OK;
}

size_t fluxcal_sim_workspace_size(void)
{
    return sim_header_size() + FLUXCAL_ALIGN_UP(gsl_rng_mt19937->size);
}

/* The caller's options, of any version, as a current struct. */
static int read_options(const fluxcal_sim_options *given, fluxcal_sim_options *o)
{
    if (given->version < 1 || given->version > FLUXCAL_SIM_OPTIONS_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_sim_options_init(o, FLUXCAL_SIM_OPTIONS_VERSION);
    memcpy(o, given, options_size(given->version));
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

/* A vehicle's numbers; without one, none of its choices. */
static int check_vehicle(const fluxcal_sim_options *o)
{
    const double numbers[] = {o->field_ned_nT[0],
                              o->field_ned_nT[1],
                              o->field_ned_nT[2],
                              o->mount_rad[0],
                              o->mount_rad[1],
                              o->mount_rad[2],
                              o->lag_s,
                              o->attitude_noise_rad,
                              o->accel_mount_rad[0],
                              o->accel_mount_rad[1],
                              o->accel_mount_rad[2],
                              o->accel_noise_m_s2,
                              o->gyro_noise_rad_s};
    size_t i, given = 0;
    for (i = 0; i < sizeof numbers / sizeof numbers[0]; i++) {
        if (!isfinite(numbers[i]))
            return FLUXCAL_ERR_NONFINITE;
        given += i < 11 && numbers[i] != 0.0;
    }
    if (o->vehicle == FLUXCAL_SIM_NO_VEHICLE)
        return given > 0 ? FLUXCAL_ERR_INVALID_ARGUMENT : FLUXCAL_OK;
    if ((o->vehicle != FLUXCAL_SIM_TUMBLE && o->vehicle != FLUXCAL_SIM_AIRCRAFT) ||
        o->attitude_noise_rad < 0.0 || o->accel_noise_m_s2 < 0.0 || o->gyro_noise_rad_s < 0.0 ||
        fabs(o->lag_s) > 1e6)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    return FLUXCAL_OK;
}

static int check_options(const fluxcal_sim_options *o)
{
    fluxcal_thermal_params thermal = sim_thermal(o);
    fluxcal_params at;
    int i, rc = check_vehicle(o);
    if (rc != FLUXCAL_OK)
        return rc;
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
    /* a second magnetometer rides a vehicle */
    if ((o->second != 0 && o->second != 1) || (o->second && o->vehicle == FLUXCAL_SIM_NO_VEHICLE) ||
        !isfinite(o->second_mount_rad[0] + o->second_mount_rad[1] + o->second_mount_rad[2]) ||
        !(o->second_noise_nT >= 0.0) || !isfinite(o->second_noise_nT))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (o->second && fluxcal_params_check(&o->second_truth) != FLUXCAL_OK)
        return FLUXCAL_ERR_BAD_PARAMS;
    return fluxcal_params_check(&o->truth);
}

static gsl_rng *sim_rng(fluxcal_sim *sim)
{
    sim->rng.type = gsl_rng_mt19937;
    sim->rng.state = (char *)sim + sim_header_size();
    return &sim->rng;
}

/* A uniform draw in (0, 1) from the second magnetometer's generator. */
static double second_uniform(fluxcal_sim *sim)
{
    uint64_t z = (sim->second_state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return ((double)(z >> 11) + 0.5) / 9007199254740992.0;
}

/* Three standard normal draws from it (Box-Muller, the fourth unused). */
static void second_gaussians(fluxcal_sim *sim, double out[3])
{
    double r1 = sqrt(-2.0 * log(second_uniform(sim))), a1 = TWO_PI * second_uniform(sim);
    double r2 = sqrt(-2.0 * log(second_uniform(sim))), a2 = TWO_PI * second_uniform(sim);
    out[0] = r1 * cos(a1);
    out[1] = r1 * sin(a1);
    out[2] = r2 * cos(a2);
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
    s->second_state = (uint64_t)options->seed ^ 0x5EC0D5EC0DULL;
    if (own.vehicle != FLUXCAL_SIM_NO_VEHICLE) {
        int i;
        for (i = 0; i < 3; i++)
            s->phase[i] = TWO_PI * gsl_rng_uniform(sim_rng(s));
    }
    s->tag = FLUXCAL_TAG_SIM;
    *sim = s;
    return FLUXCAL_OK;
}

int fluxcal_sim_columns_init(fluxcal_sim_columns *columns, unsigned int version)
{
    if (columns == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version < 1 || version > FLUXCAL_SIM_COLUMNS_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(columns, 0,
           version == 1   ? SIM_COLUMNS_V1_SIZE
           : version == 2 ? SIM_COLUMNS_V2_SIZE
                          : sizeof *columns);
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

/* A vehicle's attitude (roll, pitch, yaw) and its rate at time t: smooth,
 * periods that share no factor, so the attitudes do not repeat. */
static void vehicle_attitude(const struct fluxcal_sim *sim, double t, double euler[3],
                             double rate[3])
{
    int tumble = sim->options.vehicle == FLUXCAL_SIM_TUMBLE;
    const double roll_amp = tumble ? 180.0 * DEG : 30.0 * DEG;
    const double pitch_mid = tumble ? 0.0 : 2.5 * DEG, pitch_amp = tumble ? 80.0 * DEG : 7.5 * DEG;
    const double roll_w = TWO_PI / (tumble ? 41.0 : 23.0),
                 pitch_w = TWO_PI / (tumble ? 29.0 : 17.0);
    const double yaw_rate = (tumble ? 20.0 : 6.0) * DEG;
    euler[0] = roll_amp * sin(roll_w * t + sim->phase[0]);
    euler[1] = pitch_mid + pitch_amp * sin(pitch_w * t + sim->phase[1]);
    euler[2] = fmod(sim->phase[2] + yaw_rate * t, TWO_PI);
    rate[0] = roll_amp * roll_w * cos(roll_w * t + sim->phase[0]);
    rate[1] = pitch_amp * pitch_w * cos(pitch_w * t + sim->phase[1]);
    rate[2] = yaw_rate;
}

/* One vehicle reading: the field the sensor sees (b, sensor frame), and
 * what the vehicle's own instruments say. 9 draws, after the sensor's 4. */
static void vehicle_reading(struct fluxcal_sim *sim, size_t index, double scale, double b[3],
                            double b2[3], double attitude_q[4], double accel[3], double gyro[3],
                            double field_ned[3])
{
    const fluxcal_sim_options *o = &sim->options;
    gsl_rng *rng = sim_rng(sim);
    double t = (double)index / o->rate_hz, euler[3], rate[3], seen[3], unused[3], q[4], body[3];
    double mount[4], accel_mount[4], sp, cp, sr, cr;
    const double down[3] = {0.0, 0.0, -STANDARD_GRAVITY_M_S2};
    int i;
    double inclination_field[3] = {0.5 * o->field_nT, 0.0, 0.8660254037844386 * o->field_nT};
    const double *ned =
        o->field_ned_nT[0] != 0.0 || o->field_ned_nT[1] != 0.0 || o->field_ned_nT[2] != 0.0
            ? o->field_ned_nT
            : inclination_field;
    for (i = 0; i < 3; i++)
        field_ned[i] = ned[i] * scale;
    /* the sensor sees the attitude lag_s before its reading's time */
    vehicle_attitude(sim, t - o->lag_s, seen, unused);
    fluxcal_quaternion_from_euler(seen[0], seen[1], seen[2], q);
    q[1] = -q[1], q[2] = -q[2], q[3] = -q[3];
    fluxcal_rotate_by_quaternions(1, q, field_ned, body);
    fluxcal_quaternion_from_euler(o->mount_rad[0], o->mount_rad[1], o->mount_rad[2], mount);
    fluxcal_rotate_by_quaternions(1, mount, body, b);
    fluxcal_quaternion_from_euler(o->second_mount_rad[0], o->second_mount_rad[1],
                                  o->second_mount_rad[2], mount);
    fluxcal_rotate_by_quaternions(1, mount, body, b2);
    /* what the vehicle reports at the reading's time */
    vehicle_attitude(sim, t, euler, rate);
    for (i = 0; i < 3; i++)
        euler[i] += gsl_ran_gaussian(rng, 1.0) * o->attitude_noise_rad;
    fluxcal_quaternion_from_euler(euler[0], euler[1], euler[2], attitude_q);
    vehicle_attitude(sim, t, euler, rate);
    fluxcal_quaternion_from_euler(euler[0], euler[1], euler[2], q);
    q[1] = -q[1], q[2] = -q[2], q[3] = -q[3];
    fluxcal_rotate_by_quaternions(1, q, down, body);
    fluxcal_quaternion_from_euler(o->accel_mount_rad[0], o->accel_mount_rad[1],
                                  o->accel_mount_rad[2], accel_mount);
    fluxcal_rotate_by_quaternions(1, accel_mount, body, accel);
    sp = sin(euler[1]), cp = cos(euler[1]), sr = sin(euler[0]), cr = cos(euler[0]);
    gyro[0] = rate[0] - rate[2] * sp;
    gyro[1] = rate[1] * cr + rate[2] * sr * cp;
    gyro[2] = -rate[1] * sr + rate[2] * cr * cp;
    for (i = 0; i < 3; i++)
        accel[i] += gsl_ran_gaussian(rng, 1.0) * o->accel_noise_m_s2;
    for (i = 0; i < 3; i++)
        gyro[i] += gsl_ran_gaussian(rng, 1.0) * o->gyro_noise_rad_s;
}

static void put_nan(double *column, size_t k, size_t width)
{
    size_t i;
    if (column != NULL)
        for (i = 0; i < width; i++)
            column[width * k + i] = NAN;
}

int fluxcal_sim_read_columns(fluxcal_sim *sim, size_t n, const fluxcal_sim_columns *given,
                             size_t *produced)
{
    const fluxcal_sim_options *o;
    fluxcal_sim_columns own, *columns = &own;
    fluxcal_thermal_params thermal;
    gsl_rng *rng;
    size_t k, todo;
    if (produced != NULL)
        *produced = 0;
    if (given == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (given->version < 1 || given->version > FLUXCAL_SIM_COLUMNS_VERSION)
        return FLUXCAL_ERR_VERSION;
    fluxcal_sim_columns_init(&own, FLUXCAL_SIM_COLUMNS_VERSION);
    memcpy(&own, given,
           given->version == 1   ? SIM_COLUMNS_V1_SIZE
           : given->version == 2 ? SIM_COLUMNS_V2_SIZE
                                 : sizeof own);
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
        double dir[3], b[3], b2[3], noisy[3], ref_noise, q[4], accel[3], gyro[3], ned[3];
        fluxcal_params at;
        int i;
        /* A fixed number of draws per sample, whatever the caller asks
         * for, so a seed gives the same readings with or without the
         * optional outputs. */
        if (o->vehicle == FLUXCAL_SIM_NO_VEHICLE) {
            gsl_ran_dir_3d(rng, &dir[0], &dir[1], &dir[2]);
            for (i = 0; i < 3; i++)
                b[i] = field * dir[i];
        }
        for (i = 0; i < 3; i++)
            noisy[i] = gsl_ran_gaussian(rng, 1.0) * o->noise_nT;
        ref_noise = gsl_ran_gaussian(rng, 1.0) * o->reference_noise_nT;
        if (o->vehicle != FLUXCAL_SIM_NO_VEHICLE) {
            vehicle_reading(sim, index, field / o->field_nT, b, b2, q, accel, gyro, ned);
            field = sqrt(ned[0] * ned[0] + ned[1] * ned[1] + ned[2] * ned[2]);
        }
        for (i = 0; i < 3; i++)
            noisy[i] += b[i];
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
        if (o->second) {
            double draw[3];
            second_gaussians(sim, draw);
            for (i = 0; i < 3; i++)
                b2[i] += draw[i] * o->second_noise_nT;
            if (columns->raw2_nT)
                fluxcal_forward(&o->second_truth, b2, columns->raw2_nT + 3 * k);
        } else
            put_nan(columns->raw2_nT, k, 3);
        if (o->vehicle == FLUXCAL_SIM_NO_VEHICLE) {
            put_nan(columns->attitude_q, k, 4);
            put_nan(columns->accel_m_s2, k, 3);
            put_nan(columns->gyro_rad_s, k, 3);
            put_nan(columns->field_ned_nT, k, 3);
            continue;
        }
        if (columns->attitude_q)
            memcpy(columns->attitude_q + 4 * k, q, sizeof q);
        if (columns->accel_m_s2)
            memcpy(columns->accel_m_s2 + 3 * k, accel, sizeof accel);
        if (columns->gyro_rad_s)
            memcpy(columns->gyro_rad_s + 3 * k, gyro, sizeof gyro);
        if (columns->field_ned_nT)
            memcpy(columns->field_ned_nT + 3 * k, ned, sizeof ned);
    }
    sim->produced += todo;
    if (produced != NULL)
        *produced = todo;
    return FLUXCAL_OK;
}
