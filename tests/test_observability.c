/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Attitude sets that cannot determine the parameters are refused, and say
 * which; the coverage figure that guides the person rotating the sensor. */
#include "support.h"

#define PI 3.14159265358979323846

/* Readings of a Table 1 sensor for field directions (theta from +z, phi)
 * drawn by a fixed deterministic sequence inside a cap or on a circle. */
static double *readings(size_t n, double max_theta, int planar, unsigned seed)
{
    fluxcal_params truth;
    double *raw = malloc(3 * n * sizeof(double));
    size_t k;
    assert_non_null(raw);
    fluxcal_params_paper_table1(&truth);
    srand(seed);
    for (k = 0; k < n; k++) {
        double phi = 2.0 * PI * rand() / (double)RAND_MAX;
        double cos_t = planar ? 0.0 : 1.0 - (1.0 - cos(max_theta)) * rand() / (double)RAND_MAX;
        double sin_t = sqrt(1.0 - cos_t * cos_t);
        double b[3];
        int i;
        b[0] = 50000.0 * sin_t * cos(phi);
        b[1] = 50000.0 * sin_t * sin(phi);
        b[2] = 50000.0 * cos_t;
        for (i = 0; i < 3; i++) /* small deterministic noise, about 1 nT */
            b[i] += 1.7 * (rand() / (double)RAND_MAX - 0.5) * 2.0;
        assert_status(fluxcal_forward(&truth, b, raw + 3 * k), FLUXCAL_OK);
    }
    return raw;
}

static int fit(const double *raw, size_t n, fluxcal_fit_result *r)
{
    fluxcal_fit_options o;
    char *ws = malloc(fluxcal_fit_workspace_size());
    int rc;
    fluxcal_fit_options_init(&o, FLUXCAL_FIT_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    fluxcal_fit_result_init(r, FLUXCAL_FIT_RESULT_VERSION);
    rc = fluxcal_fit(&o, n, raw, NULL, ws, fluxcal_fit_workspace_size(), r);
    free(ws);
    return rc;
}

static void assert_refused(int rc, const fluxcal_fit_result *r)
{
    fluxcal_params identity;
    assert_status(rc, FLUXCAL_ERR_UNOBSERVABLE);
    assert_true(r->unobservable != 0);
    assert_true((r->unobservable & ~FLUXCAL_PARAM_ALL) == 0);
    /* no estimate is handed out with a refusal */
    fluxcal_params_identity(&identity);
    assert_memory_equal(&r->params, &identity, sizeof identity);
}

/* The field only ever in the sensor's x-y plane: nothing about z scale or
 * bias can be learnt, and beta, gamma are indistinguishable from x, y offsets. */
static void test_planar_attitudes(void **state)
{
    fluxcal_fit_result r;
    double *raw = readings(400, 0.0, 1, 1);
    unsigned int z_and_coupled = FLUXCAL_PARAM_BIT(FLUXCAL_P_BZ) | FLUXCAL_PARAM_BIT(FLUXCAL_P_KZ) |
                                 FLUXCAL_PARAM_BIT(FLUXCAL_P_BETA) |
                                 FLUXCAL_PARAM_BIT(FLUXCAL_P_GAMMA);
    (void)state;
    assert_refused(fit(raw, 400, &r), &r);
    assert_int_equal(r.unobservable & z_and_coupled, z_and_coupled);
    /* Never seeing a field component along z, the fit cannot tell the
     * in-plane magnitude from |B|: kx and ky share an unknown factor. The
     * in-plane shear alpha stays determined. */
    assert_true(r.unobservable & FLUXCAL_PARAM_BIT(FLUXCAL_P_KX));
    assert_true(r.unobservable & FLUXCAL_PARAM_BIT(FLUXCAL_P_KY));
    assert_int_equal(r.unobservable & FLUXCAL_PARAM_BIT(FLUXCAL_P_ALPHA), 0);
    /* the equator ring only */
    assert_true(r.coverage <= 12.0 / FLUXCAL_COVERAGE_CELLS);
    free(raw);
}

static void test_narrow_cone(void **state)
{
    fluxcal_fit_result r;
    double *raw = readings(1000, 10.0 * DEG, 0, 2);
    (void)state;
    assert_refused(fit(raw, 1000, &r), &r);
    /* along the cone's axis, z bias and z scale trade against each other */
    assert_true(r.unobservable & FLUXCAL_PARAM_BIT(FLUXCAL_P_BZ));
    assert_true(r.condition > 1e4);
    /* a 10 degree cone lies inside the polar cap cell */
    assert_near(r.coverage, 1.0 / FLUXCAL_COVERAGE_CELLS, 1e-12);
    free(raw);
}

static void test_one_attitude(void **state)
{
    fluxcal_fit_result r;
    double *raw = readings(200, 1e-9, 0, 3);
    (void)state;
    assert_refused(fit(raw, 200, &r), &r);
    free(raw);
}

static void test_identical_samples(void **state)
{
    fluxcal_fit_result r;
    double raw[3 * 50];
    size_t k;
    (void)state;
    for (k = 0; k < 50; k++) {
        raw[3 * k] = 10000.0;
        raw[3 * k + 1] = -20000.0;
        raw[3 * k + 2] = 45000.0;
    }
    assert_refused(fit(raw, 50, &r), &r);
    assert_int_equal(r.unobservable, FLUXCAL_PARAM_ALL);
}

static void test_too_few_samples(void **state)
{
    fluxcal_fit_result r;
    double *raw = readings(FLUXCAL_FIT_MIN_SAMPLES - 1, PI, 0, 4);
    (void)state;
    assert_status(fit(raw, FLUXCAL_FIT_MIN_SAMPLES - 1, &r), FLUXCAL_ERR_TOO_FEW_SAMPLES);
    assert_int_equal(r.unobservable, FLUXCAL_PARAM_ALL);
    assert_status(fit(raw, 0, &r), FLUXCAL_ERR_TOO_FEW_SAMPLES);
    free(raw);
}

/* A hemisphere is enough, and the answer is right. */
static void test_hemisphere_is_observable(void **state)
{
    fluxcal_fit_result r;
    fluxcal_params truth;
    double *raw = readings(600, 90.0 * DEG, 0, 5);
    (void)state;
    fluxcal_params_paper_table1(&truth);
    assert_status(fit(raw, 600, &r), FLUXCAL_OK);
    assert_int_equal(r.unobservable, 0);
    assert_within_sigma(&truth, &r.params, r.covariance, 4.5);
    /* the caps, rings above the equator and the equatorial ring: 30 of 48 */
    assert_near(r.coverage, 30.0 / FLUXCAL_COVERAGE_CELLS, 1e-12);
    free(raw);
}

/* Readings whose normal equations hold zeros and subnormals (one reading of
 * 1e9 nT with a 1e-310 component among fifty zero readings; then readings
 * of subnormal size only) once sent GSL's eigensolver into a sweep that
 * never ended. Every such set must come back, refused, by both methods and
 * without and with a field. */
static void test_degenerate_numbers_terminate(void **state)
{
    double raw[3 * 51];
    fluxcal_fit_result r;
    fluxcal_calibrate_options co;
    fluxcal_calibrate_result cr;
    size_t size = fluxcal_calibrate_workspace_size(), k;
    void *ws = malloc(size);
    int set, method;
    (void)state;
    assert_non_null(ws);
    for (set = 0; set < 3; set++) {
        memset(raw, 0, sizeof raw);
        if (set == 0) {
            raw[0] = 1e9;
            raw[1] = 1e-310;
            raw[2] = 1.0;
        } else {
            for (k = 0; k < 51; k++) {
                raw[3 * k] = (set == 1 ? 1e-310 : 4.9e-324) * (double)(k % 7);
                raw[3 * k + 1] = (set == 1 ? -3e-312 : 0.0) * (double)(k % 5);
                raw[3 * k + 2] = 1e-320 * (double)(k % 3);
            }
        }
        assert_status(fit(raw, 51, &r), FLUXCAL_ERR_UNOBSERVABLE);
        for (method = 0; method < 2; method++) {
            fluxcal_calibrate_options_init(&co, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
            co.method = method;
            co.field_nT = method == 0 && set == 1 ? 0.0 : 50000.0;
            fluxcal_calibrate_result_init(&cr, FLUXCAL_CALIBRATE_RESULT_VERSION);
            /* against a field, numbers this small are first of all not of its size */
            assert_status(fluxcal_calibrate(&co, 51, raw, NULL, ws, size, &cr),
                          co.field_nT > 0.0 ? FLUXCAL_ERR_UNIT_MISMATCH : FLUXCAL_ERR_UNOBSERVABLE);
        }
    }
    free(ws);
}

static void test_coverage_cells(void **state)
{
    double up[3] = {0.0, 0.0, 1.0}, down[3] = {0.0, 0.0, -1.0}, px[3] = {1.0, 0.0, 0.0};
    double zero[3] = {0.0, 0.0, 0.0}, bad[3] = {NAN, 1.0, 0.0};
    double z0, z1, p0, p1, area = 0.0;
    int c;
    (void)state;
    assert_int_equal(fluxcal_coverage_cell(down), 0);
    assert_int_equal(fluxcal_coverage_cell(up), FLUXCAL_COVERAGE_CELLS - 1);
    /* the equator ring (12 cells, between z = -1/4 and 1/4) starts at cell 18 */
    assert_int_equal(fluxcal_coverage_cell(px), 18);
    assert_int_equal(fluxcal_coverage_cell(zero), -1);
    assert_int_equal(fluxcal_coverage_cell(bad), -1);
    assert_int_equal(fluxcal_coverage_cell(NULL), -1);
    /* every cell has the same area, and each cell's centre maps to it */
    for (c = 0; c < FLUXCAL_COVERAGE_CELLS; c++) {
        double zc, pc, dir[3];
        assert_status(fluxcal_coverage_cell_bounds(c, &z0, &z1, &p0, &p1), FLUXCAL_OK);
        assert_near((z1 - z0) * (p1 - p0), 4.0 * PI / FLUXCAL_COVERAGE_CELLS, 1e-12);
        area += (z1 - z0) * (p1 - p0);
        zc = 0.5 * (z0 + z1);
        pc = 0.5 * (p0 + p1);
        dir[0] = sqrt(1.0 - zc * zc) * cos(pc);
        dir[1] = sqrt(1.0 - zc * zc) * sin(pc);
        dir[2] = zc;
        assert_int_equal(fluxcal_coverage_cell(dir), c);
    }
    assert_near(area, 4.0 * PI, 1e-12);
    assert_status(fluxcal_coverage_cell_bounds(-1, &z0, &z1, &p0, &p1),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_coverage_cell_bounds(FLUXCAL_COVERAGE_CELLS, &z0, &z1, &p0, &p1),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_coverage_cell_bounds(3, NULL, &z1, &p0, &p1),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
}

/* Equal area: uniformly random directions fill every cell alike. */
/* The cell of a direction, as the first release computed it with atan2:
 * the library's faster path must agree everywhere, on sector edges too. */
static int reference_cell(const double d[3])
{
    static const int ring_cells[] = {1, 6, 11, 12, 11, 6, 1};
    double norm = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    double height = (d[2] / norm + 1.0) * 0.5 * FLUXCAL_COVERAGE_CELLS, phi;
    int ring, first = 0, sector;
    for (ring = 0; ring < 6; ring++) {
        if (height < first + ring_cells[ring])
            break;
        first += ring_cells[ring];
    }
    phi = atan2(d[1], d[0]);
    if (phi < 0.0)
        phi += 2.0 * PI;
    sector = (int)floor(phi / (2.0 * PI) * ring_cells[ring]);
    if (sector < 0)
        sector = 0;
    if (sector >= ring_cells[ring])
        sector = ring_cells[ring] - 1;
    return first + sector;
}

static void test_cells_are_the_atan2_cells(void **state)
{
    static const int ring_cells[] = {1, 6, 11, 12, 11, 6, 1};
    double d[3];
    int k, ring, j;
    (void)state;
    srand(5);
    for (k = 0; k < 200000; k++) {
        int i;
        for (i = 0; i < 3; i++)
            d[i] = 2.0 * rand() / (double)RAND_MAX - 1.0;
        if (d[0] == 0.0 && d[1] == 0.0 && d[2] == 0.0)
            continue;
        assert_int_equal(fluxcal_coverage_cell(d), reference_cell(d));
    }
    /* on and beside every sector edge of every ring */
    for (ring = 1; ring < 6; ring++)
        for (j = 0; j < ring_cells[ring]; j++)
            for (k = -3; k <= 3; k++) {
                double phi = 2.0 * PI * j / ring_cells[ring] + k * 1e-9, z = -0.9 + 0.3 * ring;
                d[0] = sqrt(1.0 - z * z) * cos(phi);
                d[1] = sqrt(1.0 - z * z) * sin(phi);
                d[2] = z;
                assert_int_equal(fluxcal_coverage_cell(d), reference_cell(d));
            }
}

static void test_cells_have_equal_area(void **state)
{
    enum { PER_CELL = 4000, N = PER_CELL * FLUXCAL_COVERAGE_CELLS };
    fluxcal_sim_options so = sim_defaults(77, N);
    int counts[FLUXCAL_COVERAGE_CELLS] = {0};
    sim_run run;
    size_t k;
    int c;
    (void)state;
    run = sim_run_make(&so);
    for (k = 0; k < run.n; k++) {
        c = fluxcal_coverage_cell(run.truth + 3 * k);
        assert_true(c >= 0 && c < FLUXCAL_COVERAGE_CELLS);
        counts[c]++;
    }
    for (c = 0; c < FLUXCAL_COVERAGE_CELLS; c++) /* binomial sd ~63: 5 sd */
        assert_near(counts[c], PER_CELL, 320.0);
    sim_run_free(&run);
}

static void test_coverage_fraction(void **state)
{
    fluxcal_params truth;
    double fraction = -1.0;
    double *cap = readings(2000, 90.0 * DEG, 0, 6), *full = readings(2000, PI, 0, 7);
    (void)state;
    fluxcal_params_paper_table1(&truth);
    assert_status(fluxcal_coverage(&truth, 2000, cap, &fraction), FLUXCAL_OK);
    assert_near(fraction, 30.0 / FLUXCAL_COVERAGE_CELLS, 1e-12);
    assert_status(fluxcal_coverage(&truth, 2000, full, &fraction), FLUXCAL_OK);
    assert_near(fraction, 1.0, 1e-12);
    assert_status(fluxcal_coverage(&truth, 0, NULL, &fraction), FLUXCAL_OK);
    assert_near(fraction, 0.0, 0.0);
    assert_status(fluxcal_coverage(&truth, 10, full, NULL), FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_coverage(NULL, 10, full, &fraction), FLUXCAL_ERR_INVALID_ARGUMENT);
    free(cap);
    free(full);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_planar_attitudes),
        cmocka_unit_test(test_narrow_cone),
        cmocka_unit_test(test_one_attitude),
        cmocka_unit_test(test_identical_samples),
        cmocka_unit_test(test_too_few_samples),
        cmocka_unit_test(test_hemisphere_is_observable),
        cmocka_unit_test(test_degenerate_numbers_terminate),
        cmocka_unit_test(test_coverage_cells),
        cmocka_unit_test(test_cells_have_equal_area),
        cmocka_unit_test(test_cells_are_the_atan2_cells),
        cmocka_unit_test(test_coverage_fraction),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
