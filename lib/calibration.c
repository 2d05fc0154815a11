/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The calibration record: its defaults, its check, the one correction for
 * every kind, and the names every front end spells its fields with. */
#include "internal.h"

#define HELD_ANGLES (FLUXCAL_PARAM_BIT(6) | FLUXCAL_PARAM_BIT(7) | FLUXCAL_PARAM_BIT(8))
#define HELD_SCALES (FLUXCAL_PARAM_BIT(3) | FLUXCAL_PARAM_BIT(4) | FLUXCAL_PARAM_BIT(5))

/* A name from a table, NULL outside it. */
#define NAME_OF(table, i)                                                                          \
    ((i) >= 0 && (size_t)(i) < sizeof(table) / sizeof(table)[0] ? (table)[i] : NULL)

const char *fluxcal_model_name(int model)
{
    static const char *const names[] = {"full",     "diagonal", "offsets", "planar-x",
                                        "planar-y", "planar-z", "auto"};
    return NAME_OF(names, model);
}

const char *fluxcal_kind_name(int kind)
{
    static const char *const names[] = {"sensor", "thermal", "vector"};
    return NAME_OF(names, kind);
}

const char *fluxcal_method_name(int method)
{
    static const char *const names[] = {"batch", "ekf", "vector", "manual", "gyro"};
    return NAME_OF(names, method);
}

/* "column" for a per-sample reference: the sample file's ref column, the
 * calibration file's word since 1.0. */
const char *fluxcal_reference_name(int reference)
{
    static const char *const names[] = {"constant", "column",   "relative",
                                        "vector",   "attitude", "sensor"};
    return NAME_OF(names, reference);
}

const char *fluxcal_stop_name(int stop)
{
    static const char *const names[] = {"none", "small step", "no improvement", "iteration limit"};
    return NAME_OF(names, stop);
}

const char *fluxcal_param_name(int index)
{
    static const char *const names[] = {"bx", "by",    "bz",   "kx",   "ky",
                                        "kz", "alpha", "beta", "gamma"};
    return NAME_OF(names, index);
}

unsigned int fluxcal_model_held(int model)
{
    switch (model) {
    case FLUXCAL_MODEL_FULL:
    case FLUXCAL_MODEL_AUTO:
        return 0;
    case FLUXCAL_MODEL_DIAGONAL:
        return HELD_ANGLES;
    case FLUXCAL_MODEL_OFFSETS:
        return HELD_ANGLES | HELD_SCALES;
    case FLUXCAL_MODEL_PLANAR_X: /* alpha (x-y) and beta (x-z) tie x in */
        return FLUXCAL_PARAM_BIT(FLUXCAL_P_BX) | FLUXCAL_PARAM_BIT(FLUXCAL_P_KX) |
               FLUXCAL_PARAM_BIT(FLUXCAL_P_ALPHA) | FLUXCAL_PARAM_BIT(FLUXCAL_P_BETA);
    case FLUXCAL_MODEL_PLANAR_Y: /* alpha (x-y) and gamma (y-z) */
        return FLUXCAL_PARAM_BIT(FLUXCAL_P_BY) | FLUXCAL_PARAM_BIT(FLUXCAL_P_KY) |
               FLUXCAL_PARAM_BIT(FLUXCAL_P_ALPHA) | FLUXCAL_PARAM_BIT(FLUXCAL_P_GAMMA);
    case FLUXCAL_MODEL_PLANAR_Z: /* beta (x-z) and gamma (y-z) */
        return FLUXCAL_PARAM_BIT(FLUXCAL_P_BZ) | FLUXCAL_PARAM_BIT(FLUXCAL_P_KZ) |
               FLUXCAL_PARAM_BIT(FLUXCAL_P_BETA) | FLUXCAL_PARAM_BIT(FLUXCAL_P_GAMMA);
    default:
        return FLUXCAL_PARAM_ALL;
    }
}

size_t fluxcal_calibration_size(unsigned int version)
{
    return version == 1   ? FLUXCAL_CALIBRATION_V1_SIZE
           : version == 2 ? FLUXCAL_CALIBRATION_V2_SIZE
           : version == 3 ? FLUXCAL_CALIBRATION_V3_SIZE
                          : sizeof(fluxcal_calibration);
}

int fluxcal_calibration_init(fluxcal_calibration *calibration, unsigned int version)
{
    if (calibration == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version < 1 || version > FLUXCAL_CALIBRATION_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(calibration, 0, fluxcal_calibration_size(version));
    calibration->version = version;
    calibration->kind = FLUXCAL_KIND_SENSOR;
    calibration->method = FLUXCAL_METHOD_MANUAL;
    calibration->reference = FLUXCAL_REFERENCE_RELATIVE;
    calibration->model = FLUXCAL_MODEL_FULL;
    fluxcal_params_identity(&calibration->params);
    calibration->rotation[0] = calibration->rotation[4] = calibration->rotation[8] = 1.0;
    calibration->unit_nT = 1.0;
    memcpy(calibration->unit, "nT", 3);
    fluxcal_copy_name(calibration->fluxcal_version, sizeof calibration->fluxcal_version,
                      fluxcal_version_string());
    return FLUXCAL_OK;
}

int fluxcal_is_rotation(const double r[9])
{
    double det;
    int i, j, k;
    if (!fluxcal_all_finite(r, 9))
        return 0;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double dot = 0.0;
            for (k = 0; k < 3; k++)
                dot += r[3 * i + k] * r[3 * j + k];
            if (!(fabs(dot - (i == j ? 1.0 : 0.0)) <= 1e-9))
                return 0;
        }
    det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
          r[2] * (r[3] * r[7] - r[4] * r[6]);
    return det > 0.0;
}

/* The temperature terms of a THERMAL record as thermal.h has them. */
static void thermal_params_of(const fluxcal_calibration *c, fluxcal_thermal_params *t)
{
    t->at_t0 = c->params;
    t->t0_C = c->t0_C;
    memcpy(t->bias_tempco_nT_per_K, c->bias_tempco_nT_per_K, sizeof t->bias_tempco_nT_per_K);
    memcpy(t->scale_tempco_per_K, c->scale_tempco_per_K, sizeof t->scale_tempco_per_K);
}

int fluxcal_calibration_check(const fluxcal_calibration *c)
{
    int rc;
    if (c == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (c->version < 1 || c->version > FLUXCAL_CALIBRATION_VERSION)
        return FLUXCAL_ERR_VERSION;
    if (fluxcal_kind_name(c->kind) == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    rc = fluxcal_params_check(&c->params);
    if (rc != FLUXCAL_OK)
        return rc;
    if (c->kind == FLUXCAL_KIND_THERMAL &&
        !(isfinite(c->t0_C) && fluxcal_all_finite(c->bias_tempco_nT_per_K, 3) &&
          fluxcal_all_finite(c->scale_tempco_per_K, 3)))
        return FLUXCAL_ERR_NONFINITE;
    if (c->kind == FLUXCAL_KIND_VECTOR && !fluxcal_is_rotation(c->rotation))
        return fluxcal_all_finite(c->rotation, 9) ? FLUXCAL_ERR_INVALID_ARGUMENT
                                                  : FLUXCAL_ERR_NONFINITE;
    return FLUXCAL_OK;
}

int fluxcal_calibration_needs_temperature(const fluxcal_calibration *c)
{
    return c != NULL && c->kind == FLUXCAL_KIND_THERMAL;
}

int fluxcal_calibration_correct_n(const fluxcal_calibration *c, size_t n, const double *raw_nT,
                                  const double *temperature_C, double *out_nT)
{
    fluxcal_thermal_params thermal;
    int rc = fluxcal_calibration_check(c);
    if (rc != FLUXCAL_OK)
        return rc;
    if (n > 0 && (raw_nT == NULL || out_nT == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!fluxcal_calibration_needs_temperature(c) && temperature_C != NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    switch (c->kind) {
    case FLUXCAL_KIND_THERMAL:
        if (temperature_C == NULL)
            return FLUXCAL_ERR_MISSING_COLUMN;
        rc = fluxcal_check_temperatures(n, temperature_C);
        if (rc != FLUXCAL_OK)
            return rc;
        thermal_params_of(c, &thermal);
        return fluxcal_thermal_correct_n(&thermal, n, raw_nT, temperature_C, out_nT);
    case FLUXCAL_KIND_VECTOR:
        return fluxcal_vector_correct_n(&c->params, c->rotation, n, raw_nT, out_nT);
    default:
        return fluxcal_correct_n(&c->params, n, raw_nT, out_nT);
    }
}

int fluxcal_check_temperatures(size_t n, const double *t_C)
{
    size_t k;
    for (k = 0; k < n; k++) {
        if (!isfinite(t_C[k]))
            return FLUXCAL_ERR_NONFINITE;
        if (!(t_C[k] > FLUXCAL_TEMPERATURE_MIN_C && t_C[k] < FLUXCAL_TEMPERATURE_MAX_C))
            return FLUXCAL_ERR_INVALID_ARGUMENT;
    }
    return FLUXCAL_OK;
}

void fluxcal_copy_name(char *to, size_t size, const char *from)
{
    size_t length = 0;
    if (size == 0)
        return;
    if (from != NULL) {
        length = strlen(from);
        if (length >= size) {
            /* cut before the byte that does not fit, and back to the start
             * of a UTF-8 sequence, so the name stays valid text */
            length = size - 1;
            while (length > 0 && ((unsigned char)from[length] & 0xC0) == 0x80)
                length--;
        }
        memcpy(to, from, length);
    }
    to[length] = '\0';
}

int fluxcal_readings_check_init(fluxcal_readings_check *check, unsigned int version)
{
    if (check == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (version != FLUXCAL_READINGS_CHECK_VERSION)
        return FLUXCAL_ERR_VERSION;
    memset(check, 0, sizeof *check);
    check->version = version;
    check->temperature_low_C = HUGE_VAL;
    check->temperature_high_C = -HUGE_VAL;
    return FLUXCAL_OK;
}

int fluxcal_calibration_check_readings(const fluxcal_calibration *c, size_t n, const double *raw_nT,
                                       const double *temperature_C, fluxcal_readings_check *check)
{
    size_t k;
    if (c == NULL || check == NULL || (n > 0 && raw_nT == NULL))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (check->version != FLUXCAL_READINGS_CHECK_VERSION)
        return FLUXCAL_ERR_VERSION;
    for (k = 0; k < n; k++) {
        const double *r = raw_nT + 3 * k;
        double m = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
        if (isfinite(m)) {
            check->modulus_sum_nT += m;
            check->moduli++;
        }
        if (temperature_C != NULL && isfinite(temperature_C[k])) {
            double t = temperature_C[k];
            check->temperature_low_C = fmin(check->temperature_low_C, t);
            check->temperature_high_C = fmax(check->temperature_high_C, t);
            if (c->has_temperature_range &&
                (t < c->temperature_range_C[0] || t > c->temperature_range_C[1]))
                check->outside_temperature++;
        }
    }
    check->readings += n;
    return FLUXCAL_OK;
}

int fluxcal_readings_check_add(fluxcal_readings_check *into, const fluxcal_readings_check *part)
{
    if (into == NULL || part == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (into->version != FLUXCAL_READINGS_CHECK_VERSION ||
        part->version != FLUXCAL_READINGS_CHECK_VERSION)
        return FLUXCAL_ERR_VERSION;
    into->readings += part->readings;
    into->outside_temperature += part->outside_temperature;
    into->temperature_low_C = fmin(into->temperature_low_C, part->temperature_low_C);
    into->temperature_high_C = fmax(into->temperature_high_C, part->temperature_high_C);
    into->moduli += part->moduli;
    into->modulus_sum_nT += part->modulus_sum_nT;
    return FLUXCAL_OK;
}

/* The readings' size may differ from the fitted ones' by this factor (a
 * field of 25 to 65 uT over the Earth, a hard-iron offset) before the unit
 * is in doubt. */
#define READINGS_SIZE_FACTOR 3.0

unsigned int fluxcal_readings_findings(const fluxcal_calibration *c,
                                       const fluxcal_readings_check *check, double *ratio)
{
    unsigned int findings = 0;
    double r = 0.0;
    if (c == NULL || check == NULL || check->version != FLUXCAL_READINGS_CHECK_VERSION)
        return 0;
    if (check->outside_temperature > 0)
        findings |= FLUXCAL_READINGS_OUTSIDE_TEMPERATURE;
    if (check->moduli > 0 && c->raw_radius_nT > 0.0) {
        r = check->modulus_sum_nT / (double)check->moduli / c->raw_radius_nT;
        if (r > READINGS_SIZE_FACTOR || r < 1.0 / READINGS_SIZE_FACTOR)
            findings |= FLUXCAL_READINGS_OTHER_SIZE;
    }
    if (ratio != NULL)
        *ratio = r;
    return findings;
}

int fluxcal_calibration_to_ned(const fluxcal_calibration *c, size_t n, const double *body_nT,
                               const double *times_s, size_t track_n, const double *track_t_s,
                               const double *track_q, double max_gap_s, double *out_nT)
{
    size_t k;
    int rc;
    if (c == NULL || (n > 0 && (body_nT == NULL || out_nT == NULL || track_q == NULL)))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if ((rc = fluxcal_calibration_check(c)) != FLUXCAL_OK)
        return rc;
    if (c->reference != FLUXCAL_REFERENCE_ATTITUDE || isnan(max_gap_s))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (times_s == NULL) {
        if (track_n != n)
            return FLUXCAL_ERR_INVALID_ARGUMENT;
        return fluxcal_rotate_by_quaternions(n, track_q, body_nT, out_nT);
    }
    if (track_t_s == NULL || track_n < 2)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (k = 0; k < n; k++) {
        double at = times_s[k] - (c->version >= 3 && c->has_lag > 0 ? c->lag_s : 0.0), q[4];
        double *out = out_nT + 3 * k;
        size_t i;
        if (!isfinite(at))
            return FLUXCAL_ERR_NONFINITE;
        if (!(at >= track_t_s[0] && at <= track_t_s[track_n - 1])) {
            out[0] = out[1] = out[2] = NAN;
            continue;
        }
        i = fluxcal_entry_before(track_t_s, track_n, at);
        if (i + 1 == track_n)
            i--;
        /* (on an entry's time it is that entry's, whatever the gaps beside) */
        if (at != track_t_s[i] && at != track_t_s[i + 1] &&
            track_t_s[i + 1] - track_t_s[i] > max_gap_s) {
            out[0] = out[1] = out[2] = NAN;
            continue;
        }
        /* the entries the cubic takes, around the reading's interval: the
         * same answer as the whole track's, without reading all of it for
         * each reading */
        {
            size_t from = i > 0 ? i - 1 : 0, to = i + 2 < track_n ? i + 2 : track_n - 1;
            rc = fluxcal_attitudes_at(to - from + 1, track_t_s + from, track_q + 4 * from, 1, &at,
                                      q);
        }
        if (rc != FLUXCAL_OK ||
            (rc = fluxcal_rotate_by_quaternions(1, q, body_nT + 3 * k, out)) != FLUXCAL_OK)
            return rc;
    }
    return FLUXCAL_OK;
}
