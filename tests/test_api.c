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

static size_t element_size(const fluxcal_member *m)
{
    size_t size = 0, count;
    switch (m->type) {
    case FLUXCAL_MEMBER_DOUBLE:
        return sizeof(double);
    case FLUXCAL_MEMBER_INT:
        return sizeof(int);
    case FLUXCAL_MEMBER_UINT:
        return sizeof(unsigned int);
    case FLUXCAL_MEMBER_SIZE:
        return sizeof(size_t);
    case FLUXCAL_MEMBER_ULONG:
        return sizeof(unsigned long);
    case FLUXCAL_MEMBER_CHAR:
        return 1;
    case FLUXCAL_MEMBER_POINTER:
        return sizeof(void *);
    case FLUXCAL_MEMBER_TEXT:
        return sizeof(const char *);
    case FLUXCAL_MEMBER_STRUCT:
        assert_non_null(fluxcal_struct_layout(m->struct_name, &count, &size));
        return size;
    default:
        fail_msg("member %s: unknown type %c", m->name, m->type);
    }
    return 0;
}

/* Each table accounts for its struct: the C sizes, members in order with
 * no gap wider than alignment padding, and the offsets of members the
 * test names itself. The Python tests hold every offset to a probe. */
static void test_struct_layouts(void **state)
{
    static const struct {
        const char *name;
        size_t size;
    } structs[] = {
        {"fluxcal_params", sizeof(fluxcal_params)},
        {"fluxcal_affine", sizeof(fluxcal_affine)},
        {"fluxcal_model_score", sizeof(fluxcal_model_score)},
        {"fluxcal_field_model", sizeof(fluxcal_field_model)},
        {"fluxcal_reference_log", sizeof(fluxcal_reference_log)},
        {"fluxcal_calibration", sizeof(fluxcal_calibration)},
        {"fluxcal_readings_check", sizeof(fluxcal_readings_check)},
        {"fluxcal_calibrate_options", sizeof(fluxcal_calibrate_options)},
        {"fluxcal_calibrate_result", sizeof(fluxcal_calibrate_result)},
        {"fluxcal_figures", sizeof(fluxcal_figures)},
        {"fluxcal_ekf_options", sizeof(fluxcal_ekf_options)},
        {"fluxcal_ekf_stats", sizeof(fluxcal_ekf_stats)},
        {"fluxcal_fit_options", sizeof(fluxcal_fit_options)},
        {"fluxcal_fit_result", sizeof(fluxcal_fit_result)},
        {"fluxcal_sim_options", sizeof(fluxcal_sim_options)},
        {"fluxcal_sim_columns", sizeof(fluxcal_sim_columns)},
        {"fluxcal_thermal_params", sizeof(fluxcal_thermal_params)},
        {"fluxcal_thermal_options", sizeof(fluxcal_thermal_options)},
        {"fluxcal_thermal_result", sizeof(fluxcal_thermal_result)},
        {"fluxcal_vector_options", sizeof(fluxcal_vector_options)},
        {"fluxcal_vector_result", sizeof(fluxcal_vector_result)},
    };
    size_t s, i, count = 99, size = 99;
    const fluxcal_member *m;
    (void)state;
    for (s = 0; s < sizeof structs / sizeof structs[0]; s++) {
        size_t end = 0;
        m = fluxcal_struct_layout(structs[s].name, &count, &size);
        assert_non_null(m);
        assert_int_equal(size, structs[s].size);
        for (i = 0; i < count; i++) {
            size_t width = element_size(&m[i]);
            assert_true(m[i].count >= 1);
            assert_true(m[i].offset >= end);
            assert_true(m[i].offset - end < (width < 8 ? width : 8));
            end = m[i].offset + width * m[i].count;
        }
        assert_true(end <= size && size - end < 8);
    }
    m = fluxcal_struct_layout("fluxcal_calibration", &count, NULL);
    assert_string_equal(m[count - 1].name, "against_log");
    assert_int_equal(m[count - 1].offset, offsetof(fluxcal_calibration, against_log));
    assert_int_equal(m[count - 1].count, 1);
    for (i = 0; strcmp(m[i].name, "model_selection") != 0; i++)
        ;
    assert_int_equal(m[i].type, FLUXCAL_MEMBER_STRUCT);
    assert_string_equal(m[i].struct_name, "fluxcal_model_score");
    assert_int_equal(m[i].count, FLUXCAL_MODEL_CANDIDATES);
    assert_null(fluxcal_struct_layout("fluxcal_ekf", &count, &size));
    assert_int_equal(count, 0);
    assert_int_equal(size, 0);
    assert_null(fluxcal_struct_layout(NULL, NULL, NULL));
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
        cmocka_unit_test(test_struct_layouts),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
