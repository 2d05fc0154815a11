/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The calibration record (calibration.h) and fluxcal_calibrate()'s
 * version 4 stages: every kind corrected by its one function, each stage
 * giving what the front ends used to compose from the pieces (temperature
 * terms after the nine, the vector fit, the reference log, the model's
 * field), the combinations it refuses, and older callers untouched. */
#include "support.h"

#include "scenario.h"

/* A workspace for these options and n readings, and the call. */
static fluxcal_calibrate_options batch(double field)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = field;
    return o;
}

static void test_record_contract(void **state)
{
    fluxcal_calibration c;
    double raw[6] = {1000, 2000, 3000, -400, 500, 47000}, out[6], t[2] = {20, 30};
    (void)state;
    assert_status(fluxcal_calibration_init(&c, 0), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_calibration_init(NULL, FLUXCAL_CALIBRATION_VERSION),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_calibration_init(&c, FLUXCAL_CALIBRATION_VERSION), FLUXCAL_OK);
    assert_int_equal(c.kind, FLUXCAL_KIND_SENSOR);
    assert_int_equal(c.method, FLUXCAL_METHOD_MANUAL);
    assert_string_equal(c.unit, "nT");
    assert_string_equal(c.fluxcal_version, fluxcal_version_string());
    assert_status(fluxcal_calibration_check(&c), FLUXCAL_OK);
    /* the identity corrects to the reading itself */
    assert_status(fluxcal_calibration_correct_n(&c, 2, raw, NULL, out), FLUXCAL_OK);
    assert_memory_equal(out, raw, sizeof raw);
    /* a temperature the kind has no use for is refused, not dropped */
    assert_status(fluxcal_calibration_correct_n(&c, 2, raw, t, out), FLUXCAL_ERR_INVALID_ARGUMENT);
    c.kind = FLUXCAL_KIND_THERMAL;
    c.t0_C = 25.0;
    assert_status(fluxcal_calibration_correct_n(&c, 2, raw, NULL, out), FLUXCAL_ERR_MISSING_COLUMN);
    c.t0_C = NAN;
    assert_status(fluxcal_calibration_check(&c), FLUXCAL_ERR_NONFINITE);
    c.kind = FLUXCAL_KIND_VECTOR;
    c.rotation[1] = 0.5; /* rows no longer orthonormal */
    assert_status(fluxcal_calibration_check(&c), FLUXCAL_ERR_INVALID_ARGUMENT);
    c.rotation[1] = 0.0;
    c.rotation[8] = -1.0; /* a reflection */
    assert_status(fluxcal_calibration_check(&c), FLUXCAL_ERR_INVALID_ARGUMENT);
    c.kind = 9;
    assert_status(fluxcal_calibration_check(&c), FLUXCAL_ERR_INVALID_ARGUMENT);
    c.kind = FLUXCAL_KIND_SENSOR;
    c.params.scale[1] = 0.0;
    assert_status(fluxcal_calibration_correct_n(&c, 2, raw, NULL, out), FLUXCAL_ERR_BAD_PARAMS);
    c.version = FLUXCAL_CALIBRATION_VERSION + 1;
    assert_status(fluxcal_calibration_check(&c), FLUXCAL_ERR_VERSION);
    /* names */
    assert_string_equal(fluxcal_kind_name(FLUXCAL_KIND_THERMAL), "thermal");
    assert_string_equal(fluxcal_method_name(FLUXCAL_METHOD_VECTOR), "vector");
    assert_string_equal(fluxcal_reference_name(FLUXCAL_REFERENCE_PER_SAMPLE), "column");
    assert_string_equal(fluxcal_stop_name(FLUXCAL_STOP_SMALL_STEP), "small step");
    assert_string_equal(fluxcal_param_name(FLUXCAL_P_GAMMA), "gamma");
    assert_null(fluxcal_kind_name(3));
    assert_null(fluxcal_method_name(-1));
    assert_null(fluxcal_param_name(9));
}

/* Temperature terms inside the one call: the same numbers as the nine
 * followed by fluxcal_thermal_fit (what the front ends composed), the
 * record of kind THERMAL, and its correction that of thermal.h. */
static void test_thermal_stage(void **state)
{
    static double raw[3 * 600], t[600], out[3 * 600], expect[3 * 600];
    fluxcal_calibrate_options o = batch(50000.0);
    fluxcal_calibrate_result r, nine;
    fluxcal_thermal_options to;
    fluxcal_thermal_result tr;
    const fluxcal_calibration *c = &r.calibration;
    size_t listed[600];
    int i;
    (void)state;
    scenario_thermal_sweep(600, 11, 10.0, 40.0, raw, t);
    assert_status(calibrate_with(&o, 600, raw, NULL, &nine), FLUXCAL_OK);
    o.temperature_C = t;
    o.outlier_indices = listed;
    o.outlier_capacity = 600;
    assert_status(calibrate_with(&o, 600, raw, NULL, &r), FLUXCAL_OK);
    /* the nine-parameter fields are the nine's */
    assert_memory_equal(&r.params, &nine.params, sizeof r.params);
    fluxcal_thermal_options_init(&to, FLUXCAL_THERMAL_OPTIONS_VERSION);
    to.field_nT = 50000.0;
    fluxcal_thermal_result_init(&tr, FLUXCAL_THERMAL_RESULT_VERSION);
    assert_status(fluxcal_thermal_fit(&to, &nine.params, 600, raw, NULL, t, &tr), FLUXCAL_OK);
    assert_int_equal(c->kind, FLUXCAL_KIND_THERMAL);
    assert_memory_equal(&c->params, &tr.params.at_t0, sizeof c->params);
    assert_near(c->t0_C, tr.params.t0_C, 0.0);
    assert_memory_equal(c->bias_tempco_nT_per_K, tr.params.bias_tempco_nT_per_K,
                        sizeof c->bias_tempco_nT_per_K);
    assert_memory_equal(c->thermal_covariance, tr.covariance, sizeof tr.covariance);
    for (i = 0; i < 9; i++)
        assert_near(c->stddev[i], tr.stddev[i], 0.0);
    for (i = 0; i < 6; i++)
        assert_near(c->thermal_stddev[i], tr.stddev[9 + i], 0.0);
    assert_int_equal(c->has_temperature_range, 1);
    assert_near(c->temperature_range_C[0], 10.0, 0.1);
    assert_near(c->temperature_range_C[1], 40.0, 0.1);
    assert_near(c->residual_rms_nT, tr.residual_rms_nT, 0.0);
    assert_near(c->correlation_widening, 0.0, 0.0);
    assert_int_equal(c->warnings & ~FLUXCAL_WARN_LOW_COVERAGE, 0);
    /* one correction for the kind, the temperatures required */
    assert_status(fluxcal_calibration_correct_n(c, 600, raw, t, out), FLUXCAL_OK);
    assert_status(fluxcal_thermal_correct_n(&tr.params, 600, raw, t, expect), FLUXCAL_OK);
    assert_memory_equal(out, expect, sizeof out);
    assert_status(fluxcal_calibration_correct_n(c, 600, raw, NULL, out),
                  FLUXCAL_ERR_MISSING_COLUMN);
    /* the field's uncertainty goes into the fifteen as into the nine */
    o.field_sigma_nT = 150.0;
    assert_status(calibrate_with(&o, 600, raw, NULL, &r), FLUXCAL_OK);
    assert_true(c->stddev[FLUXCAL_P_KX] > 10.0 * tr.stddev[FLUXCAL_P_KX]);
    assert_near(c->stddev[FLUXCAL_P_KX], 150.0 / 50000.0 * c->params.scale[0],
                0.01 * c->stddev[FLUXCAL_P_KX]);
    assert_near(c->thermal_stddev[0], tr.stddev[9], 0.05 * tr.stddev[9] + 1.5e-3);
    assert_near(c->thermal_stddev[3], tr.stddev[12], 0.0); /* k1 is relative: untouched */
}

/* What the temperature stage does when it cannot fit the terms. */
static void test_thermal_stage_declines(void **state)
{
    static double raw[3 * 300], t[300];
    fluxcal_calibrate_options o = batch(50000.0);
    fluxcal_calibrate_result r;
    (void)state;
    scenario_thermal_sweep(300, 3, 24.8, 25.3, raw, t);
    o.temperature_C = t;
    assert_status(calibrate_with(&o, 300, raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.kind, FLUXCAL_KIND_SENSOR);
    assert_true(r.calibration.warnings & FLUXCAL_WARN_TEMPERATURE_UNDETERMINED);
    assert_int_equal(r.calibration.has_temperature_range, 1);
    assert_true(r.calibration.temperature_range_C[1] - r.calibration.temperature_range_C[0] < 0.6);
    /* the filter and reduced models fit none, and say so */
    scenario_thermal_sweep(300, 3, 10.0, 40.0, raw, t);
    o.method = FLUXCAL_METHOD_EKF;
    assert_status(calibrate_with(&o, 300, raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.kind, FLUXCAL_KIND_SENSOR);
    assert_true(r.calibration.warnings & FLUXCAL_WARN_TEMPERATURE_UNUSED);
    o.method = FLUXCAL_METHOD_BATCH;
    o.model = FLUXCAL_MODEL_DIAGONAL;
    assert_status(calibrate_with(&o, 300, raw, NULL, &r), FLUXCAL_OK);
    assert_true(r.calibration.warnings & FLUXCAL_WARN_TEMPERATURE_UNUSED);
    /* a temperature no sensor has, or none at all, is bad input */
    o.model = FLUXCAL_MODEL_FULL;
    t[17] = -300.0;
    assert_status(calibrate_with(&o, 300, raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    t[17] = NAN;
    assert_status(calibrate_with(&o, 300, raw, NULL, &r), FLUXCAL_ERR_NONFINITE);
}

/* The vector calibration inside the one call: fluxcal_vector_fit's numbers,
 * the record of kind VECTOR correcting into the reference frame, and the
 * choices it does not take. */
static void test_vector_stage(void **state)
{
    static double raw[3 * 120], ref[3 * 120], out[3 * 120], expect[3 * 120], mag[120];
    fluxcal_calibrate_options o = batch(0.0);
    fluxcal_calibrate_result r;
    fluxcal_vector_options vo;
    fluxcal_vector_result vr;
    const fluxcal_calibration *c = &r.calibration;
    size_t k;
    int i;
    (void)state;
    scenario_coil(120, 5, 1.0, raw, ref);
    o.reference_vectors_nT = ref;
    assert_status(calibrate_with(&o, 120, raw, NULL, &r), FLUXCAL_OK);
    fluxcal_vector_options_init(&vo, FLUXCAL_VECTOR_OPTIONS_VERSION);
    fluxcal_vector_result_init(&vr, FLUXCAL_VECTOR_RESULT_VERSION);
    assert_status(fluxcal_vector_fit(&vo, 120, raw, ref, &vr), FLUXCAL_OK);
    assert_int_equal(c->kind, FLUXCAL_KIND_VECTOR);
    assert_int_equal(c->method, FLUXCAL_METHOD_VECTOR);
    assert_int_equal(c->reference, FLUXCAL_REFERENCE_VECTOR);
    assert_memory_equal(&c->params, &vr.params, sizeof c->params);
    assert_memory_equal(c->rotation, vr.rotation, sizeof c->rotation);
    for (i = 0; i < 3; i++)
        assert_near(c->rotation_stddev_rad[i], vr.stddev[9 + i], 0.0);
    assert_near(c->field_nT, vr.field_nT, 0.0);
    assert_status(fluxcal_calibration_correct_n(c, 120, raw, NULL, out), FLUXCAL_OK);
    assert_status(fluxcal_vector_correct_n(&vr.params, vr.rotation, 120, raw, expect), FLUXCAL_OK);
    assert_memory_equal(out, expect, sizeof out);
    /* in the reference frame: near the applied fields, to the noise */
    for (k = 0; k < 3 * 120; k++)
        assert_near(out[k], ref[k], 6.0);
    /* a magnitude beside the vectors is not used, and said */
    for (k = 0; k < 120; k++)
        mag[k] = sqrt(ref[3 * k] * ref[3 * k] + ref[3 * k + 1] * ref[3 * k + 1] +
                      ref[3 * k + 2] * ref[3 * k + 2]);
    assert_status(calibrate_with(&o, 120, raw, mag, &r), FLUXCAL_OK);
    assert_true(c->warnings & FLUXCAL_WARN_REFERENCE_UNUSED);
    assert_memory_equal(&c->params, &vr.params, sizeof c->params);
    /* what it does not take */
    o.field_nT = 50000.0;
    assert_status(calibrate_with(&o, 120, raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.field_nT = 0.0;
    o.method = FLUXCAL_METHOD_EKF;
    assert_status(calibrate_with(&o, 120, raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.method = FLUXCAL_METHOD_BATCH;
    o.model = FLUXCAL_MODEL_OFFSETS;
    assert_status(calibrate_with(&o, 120, raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    /* vectors in a plane: refused, naming everything */
    o.model = FLUXCAL_MODEL_FULL;
    for (k = 0; k < 120; k++)
        ref[3 * k + 2] = 0.0;
    assert_status(calibrate_with(&o, 120, raw, NULL, &r), FLUXCAL_ERR_UNOBSERVABLE);
    assert_int_equal(r.unobservable & FLUXCAL_PARAM_ALL, FLUXCAL_PARAM_ALL);
    assert_int_equal(c->kind, FLUXCAL_KIND_VECTOR);
}

/* A log inside the one call: the same fit as fluxcal_reference_at's
 * readings given to it, outliers listed by their place among those given,
 * temperatures carried along with their readings. */
static void test_log_stage(void **state)
{
    log_scenario s;
    log_run lr;
    scenario_rng rng;
    fluxcal_calibrate_options o = batch(0.0);
    fluxcal_calibrate_result r, plain;
    double *raw, *ref;
    size_t *index, kept, listed[3000], plain_listed[3000], k;
    (void)state;
    log_scenario_survey(&s);
    scenario_rng_seed(&rng, 4);
    assert_int_equal(log_scenario_make(&s, &rng, &lr), 0);
    /* spikes, to have outliers to list */
    for (k = 50; k < 3000; k += 300)
        lr.raw[3 * k] += 5000.0;
    raw = malloc(3 * lr.n * sizeof *raw);
    ref = malloc(lr.n * sizeof *ref);
    index = malloc(lr.n * sizeof *index);
    assert_non_null(raw);
    assert_non_null(ref);
    assert_non_null(index);
    assert_status(fluxcal_reference_at(lr.m, lr.log_t, lr.log_nT, s.offset_s, 5.0, lr.n, lr.t,
                                       lr.raw, raw, ref, index, &kept),
                  FLUXCAL_OK);
    assert_status(calibrate_with(&o, kept, raw, ref, &plain), FLUXCAL_OK);
    assert_status(fluxcal_calibrate_outliers(&plain, kept, raw, ref, plain_listed, kept, &k),
                  FLUXCAL_OK);
    o.times_s = lr.t;
    o.log_count = lr.m;
    o.log_t_s = lr.log_t;
    o.log_nT = lr.log_nT;
    o.log_offset_s = s.offset_s;
    o.outlier_indices = listed;
    o.outlier_capacity = 3000;
    o.reference_log_name = "scalar.csv";
    /* the workspace grows with n only with a log */
    assert_true(fluxcal_calibrate_workspace_size_for(&o, lr.n) >
                fluxcal_calibrate_workspace_size() + lr.n * 5 * sizeof(double));
    assert_status(calibrate_with(&o, lr.n, lr.raw, NULL, &r), FLUXCAL_OK);
    assert_memory_equal(&r.calibration.params, &plain.params, sizeof plain.params);
    assert_memory_equal(r.calibration.covariance, plain.covariance, sizeof plain.covariance);
    assert_int_equal(r.calibration.samples, kept);
    assert_int_equal(r.calibration.reference_log.dropped, lr.n - kept);
    assert_int_equal(r.calibration.reference_log.entries, lr.m);
    assert_string_equal(r.calibration.reference_log.file, "scalar.csv");
    assert_true(r.calibration.warnings & FLUXCAL_WARN_REFERENCE_GAPS);
    assert_int_equal(r.calibration.outliers_count, plain.outliers);
    assert_true(plain.outliers >= 10);
    assert_ptr_equal(r.calibration.outliers, listed);
    for (k = 0; k < plain.outliers; k++)
        assert_int_equal(listed[k], index[plain_listed[k]]);
    /* a list shorter than the count gets the first of them */
    o.outlier_capacity = 3;
    assert_status(calibrate_with(&o, lr.n, lr.raw, NULL, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.outliers_count, plain.outliers);
    for (k = 0; k < 3; k++)
        assert_int_equal(listed[k], index[plain_listed[k]]);
    /* the old lister knows nothing of the log's places */
    assert_status(fluxcal_calibrate_outliers(&r, r.samples, lr.raw, NULL, listed, 3000, &k),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    /* what a log does not go with */
    assert_status(calibrate_with(&o, lr.n, lr.raw, lr.field_nT, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    o.times_s = NULL;
    assert_status(calibrate_with(&o, lr.n, lr.raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    /* a log the readings lie outside: too few, with the spans to say so */
    o.times_s = lr.t;
    o.log_offset_s = 1e6;
    assert_status(calibrate_with(&o, lr.n, lr.raw, NULL, &r), FLUXCAL_ERR_TOO_FEW_SAMPLES);
    assert_int_equal(r.calibration.reference_log.dropped, lr.n);
    assert_near(r.calibration.reference_log.log_first_s, lr.log_t[0] + 1e6, 0.0);
    assert_near(r.calibration.reference_log.last_s, lr.t[lr.n - 1], 0.0);
    free(raw);
    free(ref);
    free(index);
    log_run_free(&lr);
}

/* The field from IGRF-14 inside the call: its |B|, 150 nT of uncertainty
 * unless told, the model in the record; a field beside a reference said. */
static void test_field_model_stage(void **state)
{
    fluxcal_sim_options so = sim_defaults(8, 200);
    fluxcal_calibrate_options o = batch(0.0), given;
    fluxcal_calibrate_result r, expect;
    double total;
    sim_run sr;
    (void)state;
    assert_status(fluxcal_igrf(52.52, 13.405, 0.034, 2026.96, NULL, &total), FLUXCAL_OK);
    so.field_nT = total;
    sr = sim_run_make(&so);
    o.field_model.source = FLUXCAL_FIELD_IGRF;
    o.field_model.latitude_deg = 52.52;
    o.field_model.longitude_deg = 13.405;
    o.field_model.altitude_km = 0.034;
    o.field_model.decimal_year = 2026.96;
    memcpy(o.field_model.date, "2026-12-16", 11);
    o.field_model.date_source = FLUXCAL_DATE_GIVEN;
    assert_status(calibrate_with(&o, sr.n, sr.raw, NULL, &r), FLUXCAL_OK);
    given = batch(total);
    given.field_sigma_nT = FLUXCAL_IGRF_TOTAL_SIGMA_NT;
    assert_status(calibrate_with(&given, sr.n, sr.raw, NULL, &expect), FLUXCAL_OK);
    assert_near(r.calibration.field_nT, total, 0.0);
    assert_near(r.calibration.field_sigma_nT, FLUXCAL_IGRF_TOTAL_SIGMA_NT, 0.0);
    assert_memory_equal(r.calibration.covariance, expect.covariance, sizeof expect.covariance);
    assert_int_equal(r.calibration.field_model.source, FLUXCAL_FIELD_IGRF);
    assert_string_equal(r.calibration.field_model.date, "2026-12-16");
    assert_int_equal(expect.calibration.field_model.source, FLUXCAL_FIELD_GIVEN);
    /* a model and a number at once is no choice */
    o.field_nT = 50000.0;
    assert_status(calibrate_with(&o, sr.n, sr.raw, NULL, &r), FLUXCAL_ERR_INVALID_ARGUMENT);
    /* a field beside a per-sample reference: the reference, and a word */
    assert_status(calibrate_with(&given, sr.n, sr.raw, sr.reference, &r), FLUXCAL_OK);
    assert_int_equal(r.calibration.reference, FLUXCAL_REFERENCE_PER_SAMPLE);
    assert_true(r.calibration.warnings & FLUXCAL_WARN_FIELD_UNUSED);
    assert_near(r.calibration.field_sigma_nT, 0.0, 0.0);
    sim_run_free(&sr);
}

/* What the record carries from the call: names, unit, the radius, the
 * nine's figures; and a refusal's record. */
static void test_record_of_the_call(void **state)
{
    fluxcal_sim_options so = sim_defaults(2, 80);
    fluxcal_calibrate_options o = batch(50000.0);
    fluxcal_calibrate_result r;
    const fluxcal_calibration *c = &r.calibration;
    sim_run sr = sim_run_make(&so);
    double sum = 0.0;
    size_t k;
    (void)state;
    o.input_name = "samples.csv";
    o.unit_name = "uT";
    o.unit_nT = 1000.0;
    assert_status(calibrate_with(&o, sr.n, sr.raw, NULL, &r), FLUXCAL_OK);
    assert_string_equal(c->input, "samples.csv");
    assert_string_equal(c->unit, "uT");
    assert_near(c->unit_nT, 1000.0, 0.0);
    for (k = 0; k < sr.n; k++)
        sum += sqrt(sr.raw[3 * k] * sr.raw[3 * k] + sr.raw[3 * k + 1] * sr.raw[3 * k + 1] +
                    sr.raw[3 * k + 2] * sr.raw[3 * k + 2]);
    assert_near(c->raw_radius_nT, sum / (double)sr.n, 1e-9 * 50000.0);
    assert_int_equal(c->kind, FLUXCAL_KIND_SENSOR);
    assert_int_equal(c->method, FLUXCAL_METHOD_BATCH);
    assert_memory_equal(&c->params, &r.params, sizeof r.params);
    assert_memory_equal(c->covariance, r.covariance, sizeof r.covariance);
    assert_int_equal(c->stop, r.stop);
    assert_near(c->condition, r.condition, 0.0);
    assert_near(c->correlation_widening, r.correlation_widening, 0.0);
    assert_int_equal(c->warnings, r.warnings);
    assert_null(c->outliers);
    /* a long name is cut at a character, not inside one */
    {
        static char name[FLUXCAL_NAME_MAX + 8];
        size_t i;
        for (i = 0; i + 2 < sizeof name; i += 2)
            memcpy(name + i, "\xc3\xa9", 2); /* U+00E9 */
        name[i] = '\0';
        o.input_name = name;
        assert_status(calibrate_with(&o, sr.n, sr.raw, NULL, &r), FLUXCAL_OK);
        assert_int_equal(strlen(c->input), FLUXCAL_NAME_MAX - 2);
    }
    /* a refusal keeps what was tried, without parameters */
    assert_status(calibrate_with(&o, 9, sr.raw, NULL, &r), FLUXCAL_ERR_TOO_FEW_SAMPLES);
    assert_int_equal(c->samples, 9);
    assert_near(c->params.scale[0], 1.0, 0.0);
    sim_run_free(&sr);
}

/* A version 3 result is filled as version 3 did, and nothing past it is
 * touched. */
static void test_older_result(void **state)
{
    fluxcal_sim_options so = sim_defaults(6, 80);
    fluxcal_calibrate_options o = batch(50000.0);
    fluxcal_calibrate_result current;
    static union {
        fluxcal_calibrate_result r;
        unsigned char bytes[sizeof(fluxcal_calibrate_result)];
    } old;
    size_t size = fluxcal_calibrate_workspace_size(),
           v3 = offsetof(fluxcal_calibrate_result, calibration), i;
    void *ws = malloc(size);
    sim_run sr = sim_run_make(&so);
    (void)state;
    assert_non_null(ws);
    assert_status(calibrate_with(&o, sr.n, sr.raw, NULL, &current), FLUXCAL_OK);
    memset(old.bytes, 0xA5, sizeof old.bytes);
    assert_status(fluxcal_calibrate_result_init(&old.r, 3), FLUXCAL_OK);
    assert_status(fluxcal_calibrate(&o, sr.n, sr.raw, NULL, ws, size, &old.r), FLUXCAL_OK);
    assert_int_equal(old.r.version, 3);
    assert_memory_equal((const char *)&old.r + sizeof(unsigned int),
                        (const char *)&current + sizeof(unsigned int), v3 - sizeof(unsigned int));
    for (i = v3; i < sizeof old.bytes; i++)
        assert_int_equal(old.bytes[i], 0xA5);
    /* version 4 (1.5): its record is of version 1, which ends before
     * screened_kept, and it hears of no warning 1.5 did not know */
    memset(old.bytes, 0xA5, sizeof old.bytes);
    assert_status(fluxcal_calibrate_result_init(&old.r, 4), FLUXCAL_OK);
    assert_int_equal(old.r.calibration.version, 1);
    o.version = 4;
    assert_status(fluxcal_calibrate(&o, sr.n, sr.raw, NULL, ws, size, &old.r), FLUXCAL_OK);
    assert_int_equal(old.r.version, 4);
    assert_int_equal(old.r.calibration.version, 1);
    assert_int_equal(old.r.warnings & ~0xFFFFu, 0);
    assert_near(old.r.params.bias_nT[0], current.params.bias_nT[0], 0.0);
    for (i = v3 + offsetof(fluxcal_calibration, screened_kept); i < sizeof old.bytes; i++)
        assert_int_equal(old.bytes[i], 0xA5);
    free(ws);
    sim_run_free(&sr);
}

/* A record's figures on readings: fluxcal_evaluate()'s with its
 * parameters, the reference switched to what they were evaluated against,
 * and nothing changed on a refusal. */
static void test_evaluate(void **state)
{
    fluxcal_sim_options so = sim_defaults(5, 200);
    sim_run run;
    fluxcal_calibration c, before;
    fluxcal_figures f;
    (void)state;
    so.reference_noise_nT = 0.1;
    run = sim_run_make(&so);
    fluxcal_calibration_init(&c, FLUXCAL_CALIBRATION_VERSION);
    fluxcal_params_paper_table1(&c.params);
    c.reference = FLUXCAL_REFERENCE_CONSTANT;
    c.field_nT = 50000.0;
    fluxcal_figures_init(&f, FLUXCAL_FIGURES_VERSION);
    assert_status(fluxcal_evaluate(&c.params, run.n, run.raw, run.reference, 0.0, &f), FLUXCAL_OK);
    assert_status(fluxcal_calibration_evaluate(&c, run.n, run.raw, run.reference, 0.0), FLUXCAL_OK);
    assert_int_equal(c.samples, run.n);
    assert_int_equal(c.reference, FLUXCAL_REFERENCE_PER_SAMPLE);
    assert_true(c.field_nT == f.field_nT && c.raw_rms_nT == f.raw_rms_nT &&
                c.residual_rms_nT == f.residual_rms_nT && c.coverage == f.coverage &&
                c.coverage_raw == f.coverage_raw && c.raw_radius_nT == f.raw_radius_nT);
    assert_status(fluxcal_calibration_evaluate(&c, run.n, run.raw, NULL, 48000.0), FLUXCAL_OK);
    assert_int_equal(c.reference, FLUXCAL_REFERENCE_CONSTANT);
    assert_true(c.field_nT == 48000.0 && c.residual_rms_nT > 100.0);
    before = c;
    assert_status(fluxcal_calibration_evaluate(&c, run.n, run.raw, NULL, 0.0),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    assert_status(fluxcal_calibration_evaluate(&c, 0, run.raw, NULL, 50000.0),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    run.raw[4] = NAN;
    assert_status(fluxcal_calibration_evaluate(&c, run.n, run.raw, NULL, 50000.0),
                  FLUXCAL_ERR_NONFINITE);
    assert_memory_equal(&c, &before, sizeof c);
    c.version = 7;
    assert_status(fluxcal_calibration_evaluate(&c, run.n, run.raw, NULL, 50000.0),
                  FLUXCAL_ERR_VERSION);
    sim_run_free(&run);
}

/* Readings judged against a record before they are corrected: counted in
 * chunks and merged as one stream, temperatures outside the fitted range
 * and a size a factor 3 off found, nothing found for the readings it was
 * fitted on. */
static void test_readings_check(void **state)
{
    fluxcal_calibration c;
    fluxcal_readings_check all, part;
    double raw[3 * 4] = {50000, 0, 0, 0, 50000, 0, 0, 0, 50000, 30000, 40000, 0};
    double t[4] = {20.0, 30.0, 45.0, -5.0}, ratio;
    size_t k;
    (void)state;
    fluxcal_calibration_init(&c, FLUXCAL_CALIBRATION_VERSION);
    c.has_temperature_range = 1;
    c.temperature_range_C[0] = 10.0;
    c.temperature_range_C[1] = 40.0;
    c.raw_radius_nT = 50000.0;
    assert_status(fluxcal_readings_check_init(&all, 2), FLUXCAL_ERR_VERSION);
    fluxcal_readings_check_init(&all, FLUXCAL_READINGS_CHECK_VERSION);
    for (k = 0; k < 4; k += 2) {
        fluxcal_readings_check_init(&part, FLUXCAL_READINGS_CHECK_VERSION);
        assert_status(fluxcal_calibration_check_readings(&c, 2, raw + 3 * k, t + k, &part),
                      FLUXCAL_OK);
        assert_status(fluxcal_readings_check_add(&all, &part), FLUXCAL_OK);
    }
    assert_int_equal(all.readings, 4);
    assert_int_equal(all.outside_temperature, 2);
    assert_near(all.temperature_low_C, -5.0, 0.0);
    assert_near(all.temperature_high_C, 45.0, 0.0);
    assert_int_equal(fluxcal_readings_findings(&c, &all, &ratio),
                     FLUXCAL_READINGS_OUTSIDE_TEMPERATURE);
    assert_near(ratio, 1.0, 1e-12);
    for (k = 0; k < 12; k++)
        raw[k] /= 1000.0;
    fluxcal_readings_check_init(&all, FLUXCAL_READINGS_CHECK_VERSION);
    fluxcal_calibration_check_readings(&c, 4, raw, NULL, &all);
    assert_int_equal(fluxcal_readings_findings(&c, &all, &ratio), FLUXCAL_READINGS_OTHER_SIZE);
    assert_near(ratio, 1e-3, 1e-12);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_record_contract),
        cmocka_unit_test(test_thermal_stage),
        cmocka_unit_test(test_thermal_stage_declines),
        cmocka_unit_test(test_vector_stage),
        cmocka_unit_test(test_log_stage),
        cmocka_unit_test(test_field_model_stage),
        cmocka_unit_test(test_record_of_the_call),
        cmocka_unit_test(test_older_result),
        cmocka_unit_test(test_evaluate),
        cmocka_unit_test(test_readings_check),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
