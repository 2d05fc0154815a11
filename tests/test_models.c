/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The batch fit's models chosen by evidence (lib/models.c, docs/models.md):
 * auto never returns a model that a simpler or richer accepted one beats on
 * the criterion, a reduced model whose held value the readings reject is
 * refused, naming it, and every comparison is in the record. */
#include "support.h"

/* A sensor turned about its x axis with a 20 degree wobble, 30 uT of the
 * field along x when level, and a 3 uT x offset (a survey aircraft's
 * attitudes, a fraction of the sphere): the offsets model fits it, and
 * planar-x, which holds bx at 0, cannot. */
static void wobbling_turn(size_t n, double bx, double *raw)
{
    size_t k;
    for (k = 0; k < n; k++) {
        double psi = 4.0 * 3.14159265358979 * (double)k / (double)(n - 1);
        double tilt = 20.0 * DEG * sin(7.0 * psi);
        double level[3] = {30000.0, 40000.0 * cos(psi), 40000.0 * sin(psi)};
        raw[3 * k] = cos(tilt) * level[0] + sin(tilt) * level[2] + bx;
        raw[3 * k + 1] = level[1];
        raw[3 * k + 2] = -sin(tilt) * level[0] + cos(tilt) * level[2];
    }
}

static int fit_model(int model, size_t n, const double *raw, fluxcal_calibrate_result *r)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    o.model = model;
    return calibrate_with(&o, n, raw, NULL, r);
}

static const fluxcal_model_score *score_of(const fluxcal_calibration *c, int model)
{
    size_t i;
    for (i = 0; i < c->model_candidates; i++)
        if (c->model_selection[i].model == model)
            return &c->model_selection[i];
    return NULL;
}

/* 1.5 accepted planar-x here, holding bx at 0 where it is 3000 nT, and
 * auto chose it. */
static void test_held_value_the_readings_reject(void **state)
{
    static double raw[3 * 600];
    fluxcal_calibrate_result r;
    const fluxcal_model_score *s;
    (void)state;
    wobbling_turn(600, 3000.0, raw);
    assert_status(fit_model(FLUXCAL_MODEL_PLANAR_X, 600, raw, &r), FLUXCAL_ERR_MODEL_MISMATCH);
    s = score_of(&r.calibration, FLUXCAL_MODEL_PLANAR_X);
    assert_non_null(s);
    assert_int_equal(s->status, FLUXCAL_ERR_MODEL_MISMATCH);
    assert_int_equal(s->held_parameter, FLUXCAL_P_BX);
    assert_int_equal(s->held_judged_by, FLUXCAL_MODEL_OFFSETS);
    assert_near(s->held_estimate, 3000.0, 1.0);
    assert_status(fit_model(FLUXCAL_MODEL_AUTO, 600, raw, &r), FLUXCAL_OK);
    assert_int_equal(r.model, FLUXCAL_MODEL_OFFSETS);
    assert_near(r.params.bias_nT[0], 3000.0, 0.5);
    assert_int_equal(r.calibration.model_selection[0].model, FLUXCAL_MODEL_OFFSETS);
    /* without the offset, planar-x is no mismatch */
    wobbling_turn(600, 0.0, raw);
    assert_status(fit_model(FLUXCAL_MODEL_PLANAR_X, 600, raw, &r), FLUXCAL_OK);
}

/* A turn about z with 52 uT of hard iron along z: the readings along z
 * (92 uT) exceed the field, so planar-z, which holds bz at 0, is refused,
 * saying bz is at least 42 uT (1.5 fitted it, holding bz at 0, and called
 * the in-plane offsets undetermined). */
static void test_normal_offset_beyond_the_field(void **state)
{
    static double raw[3 * 400];
    fluxcal_calibrate_result r;
    const fluxcal_model_score *s;
    size_t k;
    (void)state;
    for (k = 0; k < 400; k++) {
        double psi = 6.0 * 3.14159265358979 * (double)k / 400.0;
        raw[3 * k] = 30000.0 * cos(psi) + 800.0 + sin(13.0 * (double)k);
        raw[3 * k + 1] = 30000.0 * sin(psi) - 400.0 + cos(7.0 * (double)k);
        raw[3 * k + 2] = 40000.0 + 52000.0 + 0.8 * sin(5.0 * (double)k);
    }
    assert_status(fit_model(FLUXCAL_MODEL_PLANAR_Z, 400, raw, &r), FLUXCAL_ERR_MODEL_MISMATCH);
    s = score_of(&r.calibration, FLUXCAL_MODEL_PLANAR_Z);
    assert_non_null(s);
    assert_int_equal(s->held_parameter, FLUXCAL_P_BZ);
    assert_int_equal(s->held_judged_by, FLUXCAL_MODEL_PLANAR_Z);
    assert_near(s->held_estimate, 42000.0, 1.0);
    /* on a circle (scale factors near 1) the offsets model determines the
     * in-plane offsets and, from the field, the normal one: auto fits it */
    for (k = 0; k < 400; k++) {
        double psi = 6.0 * 3.14159265358979 * (double)k / 400.0;
        raw[3 * k] = 30000.0 * cos(psi) + 800.0 + sin(13.0 * (double)k);
        raw[3 * k + 1] = 30000.0 * sin(psi) - 400.0 + cos(7.0 * (double)k);
    }
    assert_status(fit_model(FLUXCAL_MODEL_AUTO, 400, raw, &r), FLUXCAL_OK);
    assert_int_equal(r.model, FLUXCAL_MODEL_OFFSETS);
    assert_near(r.params.bias_nT[0], 800.0, 4.0 * r.stddev[0] + 0.5);
    assert_near(r.params.bias_nT[1], -400.0, 4.0 * r.stddev[1] + 0.5);
    assert_near(r.params.bias_nT[2], 52000.0, 4.0 * r.stddev[2] + 0.5);
}

/* Over seeds of Table 1's sensor, auto is the full model, and the model it
 * returns has the lowest criterion of the accepted ones, the table sorted
 * that way. */
static void test_auto_takes_the_lowest_criterion(void **state)
{
    unsigned long seed;
    (void)state;
    for (seed = 1; seed <= 5; seed++) {
        fluxcal_sim_options so = sim_defaults(seed, 200);
        sim_run run = sim_run_make(&so);
        fluxcal_calibrate_result r;
        size_t i;
        assert_status(fit_model(FLUXCAL_MODEL_AUTO, run.n, run.raw, &r), FLUXCAL_OK);
        assert_int_equal(r.model, FLUXCAL_MODEL_FULL);
        assert_int_equal(r.calibration.model_candidates, FLUXCAL_MODEL_CANDIDATES);
        assert_near(r.calibration.model_selection[0].criterion, 0.0, 0.0);
        for (i = 1; i < r.calibration.model_candidates; i++) {
            const fluxcal_model_score *s = &r.calibration.model_selection[i];
            if (s->status == FLUXCAL_OK)
                assert_true(s->criterion >= r.calibration.model_selection[i - 1].criterion);
        }
        sim_run_free(&run);
    }
}

/* The full model asked for and accepted: no comparison is run (nor in the
 * record), the result bit for bit the fit's. */
static void test_full_model_compares_nothing(void **state)
{
    fluxcal_sim_options so = sim_defaults(3, 200);
    sim_run run = sim_run_make(&so);
    fluxcal_calibrate_result r;
    (void)state;
    assert_status(fit_model(FLUXCAL_MODEL_FULL, run.n, run.raw, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.model_candidates, 0);
    sim_run_free(&run);
}

/* Readings on a cone of 10 degrees: nothing is determined. The refusal
 * suggests only a model the comparison accepted, or none. */
static void test_refusal_suggests_only_accepted_models(void **state)
{
    static double raw[3 * 300];
    fluxcal_calibrate_result r;
    size_t k;
    (void)state;
    for (k = 0; k < 300; k++) {
        double psi = 2.0 * 3.14159265358979 * (double)k / 300.0, cone = 10.0 * DEG;
        raw[3 * k] = 50000.0 * sin(cone) * cos(psi) + 0.3 * sin(17.0 * psi);
        raw[3 * k + 1] = 50000.0 * sin(cone) * sin(psi);
        raw[3 * k + 2] = 50000.0 * cos(cone) + 0.2 * cos(11.0 * psi);
    }
    assert_status(fit_model(FLUXCAL_MODEL_FULL, 300, raw, &r), FLUXCAL_ERR_UNOBSERVABLE);
    if (r.determinable_model >= 0) {
        const fluxcal_model_score *s = score_of(&r.calibration, r.determinable_model);
        assert_non_null(s);
        assert_int_equal(s->status, FLUXCAL_OK);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_held_value_the_readings_reject),
        cmocka_unit_test(test_normal_offset_beyond_the_field),
        cmocka_unit_test(test_auto_takes_the_lowest_criterion),
        cmocka_unit_test(test_full_model_compares_nothing),
        cmocka_unit_test(test_refusal_suggests_only_accepted_models),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
