/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The core never allocates and never reaches GSL's error handler (which
 * aborts by default), on good input or bad. This executable interposes the
 * allocator for the whole process, GSL included, and installs a handler
 * that records instead of aborting. */
#include <gsl/gsl_errno.h>

#include "support.h"

extern void *__libc_malloc(size_t size);
extern void *__libc_calloc(size_t n, size_t size);
extern void *__libc_realloc(void *p, size_t size);
extern void __libc_free(void *p);

static int counting;
static size_t allocations;
static int gsl_errors;

void *malloc(size_t size)
{
    allocations += counting;
    return __libc_malloc(size);
}

void *calloc(size_t n, size_t size)
{
    allocations += counting;
    return __libc_calloc(n, size);
}

void *realloc(void *p, size_t size)
{
    allocations += counting;
    return __libc_realloc(p, size);
}

void free(void *p)
{
    allocations += counting && p != NULL;
    __libc_free(p);
}

static void record_gsl_error(const char *reason, const char *file, int line, int code)
{
    (void)reason;
    (void)file;
    (void)line;
    (void)code;
    gsl_errors++;
}

#define N 2000
static double raw[3 * N], reference[N], planar[3 * 400];
static double fit_ws[16384], sim_ws[1024], ekf_ws[FLUXCAL_EKF_WORKSPACE_MAX / sizeof(double)];

static int setup(void **state)
{
    size_t k;
    fluxcal_params truth;
    (void)state;
    gsl_set_error_handler(record_gsl_error);
    fluxcal_params_paper_table1(&truth);
    for (k = 0; k < 400; k++) {
        double b[3] = {50000.0 * cos(0.1 * (double)k), 50000.0 * sin(0.1 * (double)k), 0.0};
        fluxcal_forward(&truth, b, planar + 3 * k);
    }
    return 0;
}

static void begin(void)
{
    allocations = 0;
    gsl_errors = 0;
    counting = 1;
}

static void end(void)
{
    counting = 0;
    assert_int_equal(allocations, 0);
    assert_int_equal(gsl_errors, 0);
}

static void test_sim_and_fit(void **state)
{
    fluxcal_sim_options so;
    fluxcal_fit_options fo;
    fluxcal_fit_result r;
    fluxcal_sim *sim;
    size_t got;
    (void)state;
    assert_true(sizeof fit_ws >= fluxcal_fit_workspace_size());
    fluxcal_sim_options_init(&so, FLUXCAL_SIM_OPTIONS_VERSION);
    so.count = N;
    so.drift_nT = 100.0;
    so.reference_noise_nT = 0.1;
    begin();
    assert_status(fluxcal_sim_init(sim_ws, sizeof sim_ws, &so, &sim), FLUXCAL_OK);
    assert_status(fluxcal_sim_read(sim, N, raw, reference, NULL, NULL, &got), FLUXCAL_OK);
    fluxcal_fit_options_init(&fo, FLUXCAL_FIT_OPTIONS_VERSION);
    fluxcal_fit_result_init(&r, FLUXCAL_FIT_RESULT_VERSION);
    assert_status(fluxcal_fit(&fo, N, raw, reference, fit_ws, sizeof fit_ws, &r), FLUXCAL_OK);
    assert_status(fluxcal_fit(&fo, N, raw, NULL, fit_ws, sizeof fit_ws, &r), FLUXCAL_OK);
    fo.field_nT = 50000.0;
    assert_status(fluxcal_fit(&fo, 80, raw, NULL, fit_ws, sizeof fit_ws, &r), FLUXCAL_OK);
    end();
}

static void test_degenerate_and_bad_fits(void **state)
{
    fluxcal_fit_options fo;
    fluxcal_fit_result r;
    double same[3 * 20], saved = raw[7];
    size_t k;
    (void)state;
    for (k = 0; k < 60; k++)
        same[k] = k % 3 == 0 ? 1000.0 : 2000.0;
    fluxcal_fit_options_init(&fo, FLUXCAL_FIT_OPTIONS_VERSION);
    fo.field_nT = 50000.0;
    fluxcal_fit_result_init(&r, FLUXCAL_FIT_RESULT_VERSION);
    begin();
    assert_status(fluxcal_fit(&fo, 400, planar, NULL, fit_ws, sizeof fit_ws, &r),
                  FLUXCAL_ERR_UNOBSERVABLE);
    assert_status(fluxcal_fit(&fo, 20, same, NULL, fit_ws, sizeof fit_ws, &r),
                  FLUXCAL_ERR_UNOBSERVABLE);
    assert_status(fluxcal_fit(&fo, 5, raw, NULL, fit_ws, sizeof fit_ws, &r),
                  FLUXCAL_ERR_TOO_FEW_SAMPLES);
    raw[7] = NAN;
    assert_status(fluxcal_fit(&fo, N, raw, NULL, fit_ws, sizeof fit_ws, &r), FLUXCAL_ERR_NONFINITE);
    raw[7] = saved;
    end();
}

static void test_ekf_and_model(void **state)
{
    fluxcal_ekf_options eo;
    fluxcal_ekf *ekf;
    fluxcal_params p;
    double cov[81], out[3 * 100], wild[3] = {1e300, -1e300, 1e300};
    double zero = 0.0;
    (void)state;
    fluxcal_ekf_options_init(&eo, FLUXCAL_EKF_OPTIONS_VERSION);
    eo.field_nT = 50000.0;
    begin();
    assert_status(fluxcal_ekf_init(ekf_ws, sizeof ekf_ws, &eo, &ekf), FLUXCAL_OK);
    assert_status(fluxcal_ekf_update_n(ekf, N, raw, NULL, NULL), FLUXCAL_OK);
    fluxcal_ekf_update(ekf, wild, NULL);
    assert_status(fluxcal_ekf_update(ekf, raw, &zero), FLUXCAL_ERR_BAD_REFERENCE);
    assert_status(fluxcal_ekf_estimate(ekf, &p), FLUXCAL_OK);
    assert_status(fluxcal_ekf_covariance(ekf, cov), FLUXCAL_OK);
    assert_status(fluxcal_correct_n(&p, 100, raw, out), FLUXCAL_OK);
    assert_status(fluxcal_forward_n(&p, 100, out, out), FLUXCAL_OK);
    end();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sim_and_fit),
        cmocka_unit_test(test_degenerate_and_bad_fits),
        cmocka_unit_test(test_ekf_and_model),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
