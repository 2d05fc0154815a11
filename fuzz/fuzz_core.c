/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: any bytes as readings, a field and parameters, through
 * the core's public API (the calibration pipeline by both methods, the
 * filter sample by sample, the model both ways, the figures, IGRF-14 at any
 * place and date, the vector calibration, the temperature terms). Every call
 * must return, and what it calls a success must be finite. The first byte
 * chooses the field's kind and the method; the rest is read as doubles, so
 * NaN, infinities, subnormals and every exponent come up. libFuzzer's
 * -timeout turns a hang into a failure. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <fluxcal/fluxcal.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

enum { MAX_SAMPLES = 256 };

static double calibrate_ws[8192 / sizeof(double) + 2048];
static double ekf_ws[FLUXCAL_EKF_WORKSPACE_MAX / sizeof(double)];

static void require(int ok)
{
    if (!ok)
        __builtin_trap();
}

static int all_finite(const double *v, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static void fuzz_calibrate(int method, double field, size_t n, const double *raw,
                           const double *reference)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    double x[9];
    int rc;
    require(fluxcal_calibrate_workspace_size() <= sizeof calibrate_ws);
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.method = method;
    o.field_nT = field;
    fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    rc = fluxcal_calibrate(&o, n, raw, reference, calibrate_ws, sizeof calibrate_ws, &r);
    if (rc != FLUXCAL_OK)
        return;
    fluxcal_params_to_vector(&r.params, x);
    require(all_finite(x, 9) && fluxcal_params_check(&r.params) == FLUXCAL_OK);
    require(all_finite(r.stddev, 9) && isfinite(r.residual_rms_nT) && isfinite(r.sigma_nT));
    require(r.coverage >= 0.0 && r.coverage <= 1.0);
}

static void fuzz_filter(double field, size_t n, const double *raw, const double *reference)
{
    fluxcal_ekf_options o;
    fluxcal_ekf *ekf;
    fluxcal_ekf_stats stats;
    fluxcal_params p;
    double cov[81], x[9];
    size_t k;
    if (reference == NULL && !(field > 0.0 && isfinite(field)))
        return;
    fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
    o.field_nT = reference != NULL ? 0.0 : field;
    if (fluxcal_ekf_init(ekf_ws, sizeof ekf_ws, &o, &ekf) != FLUXCAL_OK)
        return;
    for (k = 0; k < n; k++)
        fluxcal_ekf_update(ekf, raw + 3 * k, reference != NULL ? reference + k : NULL);
    require(fluxcal_ekf_estimate(ekf, &p) == FLUXCAL_OK);
    require(fluxcal_ekf_covariance(ekf, cov) == FLUXCAL_OK);
    fluxcal_params_to_vector(&p, x);
    require(all_finite(x, 9));
    /* a variance too large for a double is infinite, never NaN (ekf.h) */
    for (k = 0; k < 81; k++)
        require(!isnan(cov[k]) && (k % 10 != 0 || cov[k] >= 0.0));
    fluxcal_ekf_stats_init(&stats, FLUXCAL_EKF_STATS_VERSION);
    require(fluxcal_ekf_get_stats(ekf, &stats) == FLUXCAL_OK);
    require(stats.accepted + stats.refused == n);
}

static void fuzz_model(const double *values, size_t n, const double *raw)
{
    fluxcal_params p;
    fluxcal_figures fig;
    double out[3 * 8];
    size_t m = n < 8 ? n : 8;
    fluxcal_params_from_vector(&p, values);
    if (fluxcal_params_check(&p) != FLUXCAL_OK)
        return;
    fluxcal_correct_n(&p, m, raw, out);
    fluxcal_forward_n(&p, m, raw, out);
    fluxcal_figures_init(&fig, FLUXCAL_FIGURES_VERSION);
    fluxcal_evaluate(&p, m, raw, NULL, 50000.0, &fig);
}

/* The geomagnetic model at the first four values as place and date: a
 * success is finite, and its total is the components' modulus. */
static void fuzz_igrf(const double *values, size_t count)
{
    double field[3], total, year;
    if (count < 4)
        return;
    if (fluxcal_igrf(values[0], values[1], values[2], values[3], field, &total) == FLUXCAL_OK) {
        require(all_finite(field, 3) && isfinite(total) && total > 0.0);
        require(fabs(total - sqrt(field[0] * field[0] + field[1] * field[1] +
                                  field[2] * field[2])) <= 1e-9 * total);
    }
    if (fabs(values[0]) < 1e6 && fabs(values[1]) < 1e6 && fabs(values[2]) < 1e6 &&
        fluxcal_decimal_year((int)values[0], (int)values[1], (int)values[2], &year) == FLUXCAL_OK)
        require(isfinite(year) && year >= 1.0 && year < 10000.0);
}

/* The vector calibration on readings and reference vectors from the same
 * values: a success is finite. */
static void fuzz_vector(const double *values, size_t count)
{
    fluxcal_vector_result r;
    size_t n = count / 6;
    fluxcal_vector_result_init(&r, FLUXCAL_VECTOR_RESULT_VERSION);
    if (fluxcal_vector_fit(NULL, n, values, values + 3 * n, &r) == FLUXCAL_OK)
        require(all_finite(r.rotation, 9) && all_finite(r.covariance, 144) &&
                fluxcal_params_check(&r.params) == FLUXCAL_OK);
}

/* The temperature terms on readings and temperatures from the values, from
 * the identity: a success is finite. */
static void fuzz_thermal(const double *values, size_t count)
{
    fluxcal_thermal_options o;
    fluxcal_thermal_result r;
    fluxcal_params start;
    size_t n = count / 4;
    fluxcal_params_identity(&start);
    fluxcal_thermal_options_init(&o, FLUXCAL_THERMAL_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    fluxcal_thermal_result_init(&r, FLUXCAL_THERMAL_RESULT_VERSION);
    if (fluxcal_thermal_fit(&o, &start, n, values, NULL, values + 3 * n, &r) == FLUXCAL_OK)
        require(all_finite(r.covariance, 225) &&
                fluxcal_params_check(&r.params.at_t0) == FLUXCAL_OK);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    double values[4 * MAX_SAMPLES + 9], field;
    size_t count, n;
    int mode;
    if (size < 1 + sizeof(double))
        return 0;
    mode = data[0];
    count = (size - 1) / sizeof(double);
    if (count > sizeof values / sizeof values[0])
        count = sizeof values / sizeof values[0];
    memcpy(values, data + 1, count * sizeof(double));
    /* a field: the first value, or a plain one */
    field = mode & 1 ? fabs(values[0]) : 50000.0;
    n = (count - 1) / 4; /* 3 per reading, and a reference each */
    if (n == 0)
        return 0;
    fuzz_calibrate(mode & 2 ? FLUXCAL_METHOD_EKF : FLUXCAL_METHOD_BATCH, mode & 4 ? 0.0 : field, n,
                   values + 1, mode & 8 ? values + 1 + 3 * n : NULL);
    fuzz_filter(field, n, values + 1, mode & 8 ? values + 1 + 3 * n : NULL);
    if (count >= 9 + 3)
        fuzz_model(values, (count - 9) / 3, values + 9);
    fuzz_igrf(values, count);
    fuzz_vector(values + 1, count - 1);
    fuzz_thermal(values + 1, count - 1);
    return 0;
}
