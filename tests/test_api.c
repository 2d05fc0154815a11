/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Versions, status codes and the workspace contract of every object. */
#include "support.h"

static void test_version(void **state)
{
    char expected[32];
    (void)state;
    assert_int_equal(fluxcal_version_number(), FLUXCAL_VERSION_NUMBER);
    snprintf(expected, sizeof expected, "%d.%d.%d", FLUXCAL_VERSION_MAJOR, FLUXCAL_VERSION_MINOR,
             FLUXCAL_VERSION_PATCH);
    assert_string_equal(fluxcal_version_string(), expected);
    assert_string_equal(FLUXCAL_VERSION_STRING, expected);
}

static void test_status_values_are_fixed(void **state)
{
    (void)state;
    /* These numbers are ABI: a change here is a break. */
    assert_int_equal(FLUXCAL_OK, 0);
    assert_int_equal(FLUXCAL_ERR_INVALID_ARGUMENT, -1);
    assert_int_equal(FLUXCAL_ERR_NONFINITE, -2);
    assert_int_equal(FLUXCAL_ERR_BAD_PARAMS, -3);
    assert_int_equal(FLUXCAL_ERR_WORKSPACE_TOO_SMALL, -4);
    assert_int_equal(FLUXCAL_ERR_WORKSPACE_MISALIGNED, -5);
    assert_int_equal(FLUXCAL_ERR_VERSION, -6);
    assert_int_equal(FLUXCAL_ERR_TOO_FEW_SAMPLES, -7);
    assert_int_equal(FLUXCAL_ERR_UNOBSERVABLE, -8);
    assert_int_equal(FLUXCAL_ERR_NO_CONVERGENCE, -9);
    assert_int_equal(FLUXCAL_ERR_NOT_POSITIVE_DEFINITE, -10);
    assert_int_equal(FLUXCAL_ERR_BAD_REFERENCE, -11);
    assert_int_equal(FLUXCAL_ERR_NUMERICAL, -12);
}

static void test_every_status_has_text(void **state)
{
    int code, other;
    (void)state;
    for (code = 0; code >= FLUXCAL_ERR_NUMERICAL; code--) {
        const char *name = fluxcal_status_name(code);
        assert_non_null(name);
        assert_true(strncmp(name, "FLUXCAL_", 8) == 0);
        assert_true(strlen(fluxcal_strerror(code)) > 5);
        for (other = code - 1; other >= FLUXCAL_ERR_NUMERICAL; other--)
            assert_string_not_equal(fluxcal_strerror(code), fluxcal_strerror(other));
    }
    assert_string_equal(fluxcal_status_name(FLUXCAL_ERR_UNOBSERVABLE), "FLUXCAL_ERR_UNOBSERVABLE");
    assert_null(fluxcal_status_name(-999));
    assert_null(fluxcal_status_name(1));
    assert_string_equal(fluxcal_strerror(-999), "unknown fluxcal status");
}

static void test_options_versions(void **state)
{
    fluxcal_fit_options fo;
    fluxcal_fit_result fr;
    fluxcal_ekf_options eo;
    fluxcal_sim_options so;
    (void)state;
    assert_status(fluxcal_fit_options_init(&fo, 0), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_fit_options_init(&fo, FLUXCAL_FIT_OPTIONS_VERSION + 1),
                  FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_fit_result_init(&fr, FLUXCAL_FIT_RESULT_VERSION + 1),
                  FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_ekf_options_init(&eo, 99), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_sim_options_init(&so, 0), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_fit_options_init(NULL, 1), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_fit_result_init(NULL, 1), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_ekf_options_init(NULL, 1), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_sim_options_init(NULL, 1), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_fit_options_init(&fo, FLUXCAL_FIT_OPTIONS_VERSION), FLUXCAL_OK);
    assert_int_equal(fo.version, FLUXCAL_FIT_OPTIONS_VERSION);
    assert_int_equal(fo.max_iterations, 200);
    assert_status(fluxcal_ekf_options_init(&eo, FLUXCAL_EKF_OPTIONS_VERSION), FLUXCAL_OK);
    assert_near(eo.forgetting, 1.0, 0.0);
    assert_null(eo.initial_covariance);
}

static void test_workspace_macros_agree(void **state)
{
    (void)state;
    assert_true(fluxcal_ekf_workspace_size() <= FLUXCAL_EKF_WORKSPACE_MAX);
    assert_true(fluxcal_ekf_workspace_size() % FLUXCAL_WORKSPACE_ALIGNMENT == 0);
    assert_true(fluxcal_fit_workspace_size() % FLUXCAL_WORKSPACE_ALIGNMENT == 0);
    assert_true(fluxcal_sim_workspace_size() % FLUXCAL_WORKSPACE_ALIGNMENT == 0);
}

/* Exactly the reported size works; one byte less and a misaligned start are
 * refused with their own codes, and the handle stays NULL. The buffers are
 * malloc'd to the exact size so AddressSanitizer sees any overrun. */
static void test_ekf_workspace_contract(void **state)
{
    fluxcal_ekf_options o;
    fluxcal_ekf *ekf = (fluxcal_ekf *)&o;
    size_t size = fluxcal_ekf_workspace_size();
    char *exact = malloc(size), *big = malloc(size + 16);
    double raw[3] = {50000.0, 0.0, 0.0};
    (void)state;
    fluxcal_ekf_options_init(&o, FLUXCAL_EKF_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    assert_status(fluxcal_ekf_init(exact, size - 1, &o, &ekf), FLUXCAL_ERR_WORKSPACE_TOO_SMALL);
    assert_null(ekf);
    assert_status(fluxcal_ekf_init(big + 1, size, &o, &ekf), FLUXCAL_ERR_WORKSPACE_MISALIGNED);
    assert_status(fluxcal_ekf_init(NULL, size, &o, &ekf), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_ekf_init(exact, size, &o, &ekf), FLUXCAL_OK);
    assert_ptr_equal(ekf, exact);
    assert_status(fluxcal_ekf_update(ekf, raw, NULL), FLUXCAL_OK);
    free(exact);
    free(big);
}

static void test_fit_workspace_contract(void **state)
{
    fluxcal_sim_options so = sim_defaults(3, 80);
    sim_run run = sim_run_make(&so);
    fluxcal_fit_options o;
    fluxcal_fit_result r;
    size_t size = fluxcal_fit_workspace_size();
    char *exact = malloc(size), *big = malloc(size + 16);
    (void)state;
    fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    fluxcal_fit_result_init(&r, FLUXCAL_FIT_RESULT_VERSION);
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, exact, size - 1, &r),
                  FLUXCAL_ERR_WORKSPACE_TOO_SMALL);
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, big + 4, size, &r),
                  FLUXCAL_ERR_WORKSPACE_MISALIGNED);
    assert_status(fluxcal_fit(&o, run.n, run.raw, NULL, exact, size, &r), FLUXCAL_OK);
    free(exact);
    free(big);
    sim_run_free(&run);
}

static void test_sim_workspace_contract(void **state)
{
    fluxcal_sim_options o = sim_defaults(1, 10);
    fluxcal_sim *sim = (fluxcal_sim *)&o;
    size_t size = fluxcal_sim_workspace_size(), got;
    char *exact = malloc(size), *big = malloc(size + 16);
    double raw[30];
    (void)state;
    assert_status(fluxcal_sim_init(exact, size - 1, &o, &sim), FLUXCAL_ERR_WORKSPACE_TOO_SMALL);
    assert_null(sim);
    assert_status(fluxcal_sim_init(big + 2, size, &o, &sim), FLUXCAL_ERR_WORKSPACE_MISALIGNED);
    assert_status(fluxcal_sim_init(exact, size, &o, &sim), FLUXCAL_OK);
    assert_status(fluxcal_sim_read(sim, 10, raw, NULL, NULL, NULL, &got), FLUXCAL_OK);
    assert_int_equal(got, 10);
    free(exact);
    free(big);
}

/* A handle that was never initialised is refused, not trusted. */
static void test_foreign_handles_refused(void **state)
{
    double junk[FLUXCAL_EKF_WORKSPACE_MAX / sizeof(double)];
    double raw[3] = {1.0, 2.0, 3.0}, cov[81];
    fluxcal_params p;
    size_t got;
    (void)state;
    memset(junk, 0x5a, sizeof junk);
    assert_status(fluxcal_ekf_update((fluxcal_ekf *)junk, raw, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_ekf_estimate((fluxcal_ekf *)junk, &p), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_ekf_covariance(NULL, cov), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_int_equal(fluxcal_ekf_count(NULL), 0);
    assert_status(fluxcal_sim_read((fluxcal_sim *)junk, 1, raw, NULL, NULL, NULL, &got),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_int_equal(got, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_version),
        cmocka_unit_test(test_status_values_are_fixed),
        cmocka_unit_test(test_every_status_has_text),
        cmocka_unit_test(test_options_versions),
        cmocka_unit_test(test_workspace_macros_agree),
        cmocka_unit_test(test_ekf_workspace_contract),
        cmocka_unit_test(test_fit_workspace_contract),
        cmocka_unit_test(test_sim_workspace_contract),
        cmocka_unit_test(test_foreign_handles_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
