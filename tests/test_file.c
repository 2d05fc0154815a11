/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libfluxcal-file: calibration files of every fluxcal since 1.0 load and
 * correct as their own apply did; records of every kind write and read back
 * as the same record; hostile files get the messages every front end shows
 * (tests/data/calfiles/hostile/messages.tsv); the words, the exports and
 * whole-file publishing keep their contracts. */
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "support.h"

#include "options_problems.h"

#include <fluxcal/file.h>

#include "scenario.h"

#define DATA FLUXCAL_TEST_DATA_DIR "/calfiles/"

/* ---- Helpers ---- */

static char *slurp(const char *path, size_t *length)
{
    FILE *fp = fopen(path, "rb");
    char *text;
    long size;
    assert_non_null(fp);
    fseek(fp, 0, SEEK_END);
    size = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    text = malloc((size_t)size + 1);
    assert_non_null(text);
    *length = fread(text, 1, (size_t)size, fp);
    text[*length] = '\0';
    fclose(fp);
    return text;
}

/* A sample file of t,bx,by,bz[,temp] rows (a header first): up to max rows
 * into raw (3 each) and temp. */
static size_t read_rows(const char *path, double *raw, double *temp, size_t max)
{
    char line[512];
    size_t n = 0;
    FILE *fp = fopen(path, "r");
    assert_non_null(fp);
    assert_non_null(fgets(line, sizeof line, fp)); /* the header */
    while (n < max && fgets(line, sizeof line, fp) != NULL) {
        char *p = line;
        int i;
        strtod(p, &p); /* t */
        for (i = 0; i < 3; i++)
            raw[3 * n + i] = strtod(p + 1, &p);
        temp[n] = *p == ',' ? strtod(p + 1, &p) : 0.0;
        n++;
    }
    fclose(fp);
    return n;
}

/* The text a two-call writer gives (malloc'd). */
static char *written(const fluxcal_calibration *c)
{
    size_t needed = 0;
    char *text;
    assert_status(fluxcal_calibration_write(c, NULL, 0, &needed), FLUXCAL_ERR_BUFFER_TOO_SMALL);
    text = malloc(needed);
    assert_non_null(text);
    assert_status(fluxcal_calibration_write(c, text, needed, &needed), FLUXCAL_OK);
    assert_int_equal(strlen(text) + 1, needed);
    return text;
}

/* Two records the same but for the angles' rounding on their trip through
 * degrees (the file's unit). */
static void assert_same_record(const fluxcal_calibration *a, const fluxcal_calibration *b)
{
    fluxcal_calibration x = *a, y = *b;
    double *pairs[][2] = {{x.params.nonorth_rad, y.params.nonorth_rad},
                          {x.stddev + 6, y.stddev + 6},
                          {x.rotation_rad, y.rotation_rad},
                          {x.rotation_stddev_rad, y.rotation_stddev_rad},
                          {x.halves_difference + 6, y.halves_difference + 6}};
    size_t i, j, k;
    for (i = 0; i < sizeof pairs / sizeof pairs[0]; i++)
        for (k = 0; k < 3; k++) {
            assert_near(pairs[i][0][k], pairs[i][1][k], 4e-16 * fabs(pairs[i][0][k]));
            pairs[i][0][k] = pairs[i][1][k] = 0.0;
        }
    for (i = 0; i < 15; i++)
        for (j = 0; j < 15; j++) {
            int angle = (i >= 6 && i < 9) || (j >= 6 && j < 9);
            if (i < 9 && j < 9 && angle) {
                assert_near(x.covariance[9 * i + j], y.covariance[9 * i + j],
                            1e-15 * fabs(x.covariance[9 * i + j]));
                x.covariance[9 * i + j] = y.covariance[9 * i + j] = 0.0;
            }
            if (angle) {
                assert_near(x.thermal_covariance[15 * i + j], y.thermal_covariance[15 * i + j],
                            1e-15 * fabs(x.thermal_covariance[15 * i + j]));
                x.thermal_covariance[15 * i + j] = y.thermal_covariance[15 * i + j] = 0.0;
            }
        }
    x.outliers = y.outliers = NULL;
    assert_memory_equal(&x, &y, sizeof x);
}

/* ---- Files of earlier versions ---- */

static const char *const golden[] = {
    "v1.0-batch",         "v1.0-ekf",        "v1.1-batch",    "v1.1-ekf",     "v1.1-relative",
    "v1.2-batch",         "v1.2-ekf",        "v1.2-outliers", "v1.3-batch",   "v1.3-ekf",
    "v1.4.0-batch",       "v1.4.0-ekf",      "v1.4.0-igrf",   "v1.4-batch",   "v1.4-ekf",
    "v1.4-relative",      "v1.4-outliers",   "v1.4-igrf",     "v1.4-thermal", "v1.4-vector",
    "v1.4-log",           "v1.4-ref-column", "v1.4-diagonal", "v1.4-unit-uT", "v1.4-python-batch",
    "v1.4-python-manual",
};

/* Each golden file, loaded, corrects the readings as that version's apply
 * did (its own output, kept beside it), to 1e-12 relative: readings in the
 * calibration's unit are taken to nT and back as apply takes them. */
static void test_earlier_files_correct_the_same(void **state)
{
    static double raw[3 * 64], temp[64], expect[3 * 64], scratch[64], out[3 * 64];
    size_t g;
    (void)state;
    for (g = 0; g < sizeof golden / sizeof golden[0]; g++) {
        fluxcal_calibration c;
        char path[512], message[1024];
        size_t n, m, k;
        snprintf(path, sizeof path, DATA "%s.json", golden[g]);
        if (fluxcal_calibration_load(path, &c, message, sizeof message) != FLUXCAL_OK) {
            print_error("%s\n", message);
            fail();
        }
        n = read_rows(c.unit_nT != 1.0 ? DATA "readings-uT.csv" : DATA "readings.csv", raw, temp,
                      64);
        snprintf(path, sizeof path, DATA "%s.expected.csv", golden[g]);
        m = read_rows(path, expect, scratch, 64);
        assert_int_equal(n, m);
        assert_true(n == 20);
        for (k = 0; k < 3 * n; k++)
            raw[k] *= c.unit_nT;
        assert_status(fluxcal_calibration_correct_n(
                          &c, n, raw, c.kind == FLUXCAL_KIND_THERMAL ? temp : NULL, out),
                      FLUXCAL_OK);
        for (k = 0; k < 3 * n; k++)
            assert_near(out[k] / c.unit_nT, expect[k], 1e-12 * fabs(expect[k]));
    }
}

/* What the golden files say besides their parameters: the kind, the
 * method, the warnings (older files' as notes, word for word), and every
 * one of them written and read back as the same record. */
static void test_earlier_files_round_trip(void **state)
{
    size_t g;
    (void)state;
    for (g = 0; g < sizeof golden / sizeof golden[0]; g++) {
        fluxcal_calibration c, back;
        char path[512], message[1024], *text;
        snprintf(path, sizeof path, DATA "%s.json", golden[g]);
        assert_status(fluxcal_calibration_load(path, &c, message, sizeof message), FLUXCAL_OK);
        assert_int_equal(c.warnings, 0); /* flags only from 1.5 on */
        text = written(&c);
        assert_status(fluxcal_calibration_read(text, strlen(text), &back, message, sizeof message),
                      FLUXCAL_OK);
        assert_same_record(&c, &back);
        free(text);
    }
    {
        fluxcal_calibration c;
        char message[256], words[512];
        size_t needed;
        unsigned int flag = 99;
        assert_status(
            fluxcal_calibration_load(DATA "v1.4-thermal.json", &c, message, sizeof message),
            FLUXCAL_OK);
        assert_int_equal(c.kind, FLUXCAL_KIND_THERMAL);
        assert_status(
            fluxcal_calibration_load(DATA "v1.4-vector.json", &c, message, sizeof message),
            FLUXCAL_OK);
        assert_int_equal(c.kind, FLUXCAL_KIND_VECTOR);
        assert_int_equal(c.method, FLUXCAL_METHOD_VECTOR);
        assert_status(fluxcal_calibration_load(DATA "v1.4-log.json", &c, message, sizeof message),
                      FLUXCAL_OK);
        assert_int_equal(c.reference_log.used, 1);
        assert_string_equal(c.reference_log.file, "log.csv");
        assert_int_equal(fluxcal_calibration_warning_count(&c), 1);
        assert_status(fluxcal_calibration_warning(&c, 0, &flag, words, sizeof words, &needed),
                      FLUXCAL_OK);
        assert_int_equal(flag, 0);
        assert_non_null(strstr(words, "lie outside the reference log"));
        assert_status(
            fluxcal_calibration_load(DATA "v1.4-python-manual.json", &c, message, sizeof message),
            FLUXCAL_OK);
        assert_int_equal(c.method, FLUXCAL_METHOD_MANUAL);
        assert_string_equal(c.notes, "a note written by hand, with \"quotes\" and a tab\there");
        assert_status(
            fluxcal_calibration_load(DATA "v1.4-unit-uT.json", &c, message, sizeof message),
            FLUXCAL_OK);
        assert_string_equal(c.unit, "uT");
        assert_near(c.unit_nT, 1000.0, 0.0);
    }
}

/* ---- Records of every kind ---- */

static void calibrate_into(fluxcal_calibrate_options *o, size_t n, const double *raw,
                           const double *reference, fluxcal_calibrate_result *r)
{
    size_t size = fluxcal_calibrate_workspace_size_for(o, n);
    void *ws = malloc(size);
    assert_non_null(ws);
    fluxcal_calibrate_result_init(r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    assert_status(fluxcal_calibrate(o, n, raw, reference, ws, size, r), FLUXCAL_OK);
    free(ws);
}

/* The record a fit fills, written and read: the same record, its
 * outliers listed, its warnings as flags again. */
static void check_round_trip(const fluxcal_calibration *c)
{
    fluxcal_calibration back;
    char message[512], *text = written(c);
    size_t listed[4096], count, i;
    assert_status(fluxcal_calibration_read(text, strlen(text), &back, message, sizeof message),
                  FLUXCAL_OK);
    assert_same_record(c, &back);
    assert_null(back.outliers);
    assert_status(fluxcal_calibration_read_outliers(text, strlen(text), listed, 4096, &count),
                  FLUXCAL_OK);
    assert_int_equal(count, c->outliers_count);
    for (i = 0; i < count; i++)
        assert_int_equal(listed[i], c->outliers[i]);
    free(text);
}

static void test_every_kind_round_trips(void **state)
{
    static double raw[3 * 600], t[600], ref[3 * 120];
    static size_t outliers[600];
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    fluxcal_sim_options so = sim_defaults(12, 400);
    sim_run sr = sim_run_make(&so);
    size_t k;
    (void)state;
    for (k = 7; k < sr.n; k += 41)
        sr.raw[3 * k + 1] += 3000.0; /* spikes, to be listed */
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    o.outlier_indices = outliers;
    o.outlier_capacity = 600;
    o.input_name = "name with \xc3\xa9 and a \"quote\"";
    calibrate_into(&o, sr.n, sr.raw, NULL, &r);
    assert_true(r.calibration.outliers_count >= 9);
    assert_true(r.calibration.warnings & FLUXCAL_WARN_OUTLIERS);
    check_round_trip(&r.calibration);
    o.method = FLUXCAL_METHOD_EKF;
    calibrate_into(&o, sr.n, sr.raw, NULL, &r);
    check_round_trip(&r.calibration);
    o.method = FLUXCAL_METHOD_BATCH;
    o.field_nT = 0.0;
    o.model = FLUXCAL_MODEL_DIAGONAL;
    calibrate_into(&o, sr.n, sr.raw, NULL, &r);
    assert_true(r.calibration.warnings & FLUXCAL_WARN_RELATIVE);
    check_round_trip(&r.calibration);
    o.model = FLUXCAL_MODEL_FULL;
    o.field_model.source = FLUXCAL_FIELD_IGRF;
    o.field_model.latitude_deg = -33.9;
    o.field_model.longitude_deg = 18.4;
    o.field_model.decimal_year = 2025.5;
    calibrate_into(&o, sr.n, sr.raw, NULL, &r);
    check_round_trip(&r.calibration);
    memset(&o.field_model, 0, sizeof o.field_model);
    scenario_thermal_sweep(600, 4, 10.0, 40.0, raw, t);
    o.field_nT = 50000.0;
    o.temperature_C = t;
    o.unit_name = "counts";
    o.unit_nT = 0.25;
    calibrate_into(&o, 600, raw, NULL, &r);
    assert_int_equal(r.calibration.kind, FLUXCAL_KIND_THERMAL);
    check_round_trip(&r.calibration);
    o.temperature_C = NULL;
    o.field_nT = 0.0;
    scenario_coil(120, 3, 1.0, raw, ref);
    o.reference_vectors_nT = ref;
    calibrate_into(&o, 120, raw, NULL, &r);
    assert_int_equal(r.calibration.kind, FLUXCAL_KIND_VECTOR);
    check_round_trip(&r.calibration);
    sim_run_free(&sr);
}

/* Flags come back from their codes; the words are the table's, in its
 * order, with the notes after them. */
static void test_warnings_and_notes(void **state)
{
    fluxcal_calibration c, back;
    char words[1024], message[256], *text;
    size_t needed, count;
    unsigned int flag;
    (void)state;
    fluxcal_calibration_init(&c, FLUXCAL_CALIBRATION_VERSION);
    c.warnings = FLUXCAL_WARN_LOW_COVERAGE | FLUXCAL_WARN_REDUCED | FLUXCAL_WARN_REFERENCE_GAPS;
    c.model = FLUXCAL_MODEL_OFFSETS;
    c.held = fluxcal_model_held(FLUXCAL_MODEL_OFFSETS);
    c.coverage = 0.25;
    c.samples = 90;
    c.reference_log.dropped = 10;
    c.reference_log.max_gap_s = 5.0;
    strcpy(c.notes, "first note\nsecond note");
    count = fluxcal_calibration_warning_count(&c);
    assert_int_equal(count, 5);
    assert_status(fluxcal_calibration_warning(&c, 0, &flag, words, sizeof words, &needed),
                  FLUXCAL_OK);
    assert_int_equal(flag, FLUXCAL_WARN_REFERENCE_GAPS);
    assert_string_equal(words, "10 of the 100 samples lie outside the reference log or inside its "
                               "gaps longer than 5 s; they were not fitted");
    assert_status(fluxcal_calibration_warning(&c, 1, &flag, words, sizeof words, &needed),
                  FLUXCAL_OK);
    assert_int_equal(flag, FLUXCAL_WARN_REDUCED);
    assert_non_null(strstr(words, "kx, ky, kz, alpha, beta, gamma held"));
    assert_status(fluxcal_calibration_warning(&c, 2, &flag, words, sizeof words, &needed),
                  FLUXCAL_OK);
    assert_string_equal(words, "the readings cover only 25 % of the sphere; more attitudes would "
                               "tighten the estimate");
    assert_status(fluxcal_calibration_warning(&c, 4, &flag, words, sizeof words, &needed),
                  FLUXCAL_OK);
    assert_int_equal(flag, 0);
    assert_string_equal(words, "second note");
    assert_status(fluxcal_calibration_warning(&c, 5, &flag, words, sizeof words, &needed),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    /* too small a buffer: the size it needs, what fits */
    assert_status(fluxcal_calibration_warning(&c, 2, NULL, words, 10, &needed),
                  FLUXCAL_ERR_BUFFER_TOO_SMALL);
    assert_int_equal(needed, strlen("the readings cover only 25 % of the sphere; more attitudes "
                                    "would tighten the estimate") +
                                 1);
    assert_string_equal(words, "the readi");
    assert_string_equal(fluxcal_warning_code(FLUXCAL_WARN_LOW_COVERAGE), "low_coverage");
    assert_null(fluxcal_warning_code(0x40000000u));
    text = written(&c);
    assert_non_null(
        strstr(text, "\"warning_codes\": [\n    \"reference_gaps\",\n    \"reduced\","));
    assert_status(fluxcal_calibration_read(text, strlen(text), &back, message, sizeof message),
                  FLUXCAL_OK);
    assert_int_equal(back.warnings, c.warnings);
    assert_string_equal(back.notes, c.notes);
    free(text);
}

/* ---- Hostile files ---- */

/* Every file of the shared set refused with its message (the same every
 * front end shows after the file's name), through the text reader and the
 * path loader; nothing of it left in the record. */
static void test_hostile_files(void **state)
{
    char line[1024];
    size_t checked = 0;
    FILE *list = fopen(DATA "hostile/messages.tsv", "r");
    (void)state;
    assert_non_null(list);
    while (fgets(line, sizeof line, list) != NULL) {
        fluxcal_calibration c;
        char path[1600], message[1024], expect[2700], *tab = strchr(line, '\t'), *text;
        size_t length;
        if (line[0] == '#' || tab == NULL)
            continue;
        *tab = '\0';
        tab[strcspn(tab + 1, "\n") + 1] = '\0';
        snprintf(path, sizeof path, DATA "hostile/%s", line);
        text = slurp(path, &length);
        assert_status(fluxcal_calibration_read(text, length, &c, message, sizeof message),
                      FLUXCAL_ERR_BAD_FILE);
        assert_string_equal(message, tab + 1);
        assert_near(c.params.scale[0], 1.0, 0.0);
        assert_status(fluxcal_calibration_load(path, &c, message, sizeof message),
                      FLUXCAL_ERR_BAD_FILE);
        snprintf(expect, sizeof expect, "%s: %s", path, tab + 1);
        assert_string_equal(message, expect);
        free(text);
        checked++;
    }
    fclose(list);
    assert_true(checked >= 25);
    {
        fluxcal_calibration c;
        char message[1024];
        assert_status(fluxcal_calibration_load(DATA "no-such.json", &c, message, sizeof message),
                      FLUXCAL_ERR_IO);
        assert_string_equal(message, DATA "no-such.json: No such file or directory");
        assert_status(fluxcal_calibration_load(DATA, &c, message, sizeof message), FLUXCAL_ERR_IO);
        assert_non_null(strstr(message, "is a directory, not a calibration file"));
    }
}

/* ---- Refusals ---- */

static void test_refusals_in_words(void **state)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    double raw[3 * 200];
    char words[1024];
    size_t needed, k, size = fluxcal_calibrate_workspace_size();
    void *ws = malloc(size);
    (void)state;
    assert_non_null(ws);
    for (k = 0; k < 200; k++) { /* a turn about z */
        double a = 2.0 * 3.141592653589793 * (double)k / 200.0;
        raw[3 * k] = 50000.0 * cos(a) + 40.0;
        raw[3 * k + 1] = 50000.0 * sin(a) - 25.0;
        raw[3 * k + 2] = 100.0;
    }
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    assert_status(fluxcal_calibrate(&o, 200, raw, NULL, ws, size, &r), FLUXCAL_ERR_UNOBSERVABLE);
    assert_status(
        fluxcal_calibrate_refusal(&r, FLUXCAL_ERR_UNOBSERVABLE, words, sizeof words, &needed),
        FLUXCAL_OK);
    assert_string_equal(words, "the attitudes do not determine all parameters (bx, by, bz, kz, "
                               "beta, gamma); the readings cover 25 % of the sphere: turn the "
                               "sensor through more attitudes, or fit what they determine: the "
                               "planar-z model");
    assert_non_null(strstr(words, "or fit what they determine: the planar-z model"));
    fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    assert_status(fluxcal_calibrate(&o, 7, raw, NULL, ws, size, &r), FLUXCAL_ERR_TOO_FEW_SAMPLES);
    assert_status(
        fluxcal_calibrate_refusal(&r, FLUXCAL_ERR_TOO_FEW_SAMPLES, words, sizeof words, &needed),
        FLUXCAL_OK);
    assert_string_equal(words, "too few samples to fit: 7 (at least 10, from many attitudes)");
    /* an attitude log that the readings' times do not overlap */
    r.samples = 0;
    r.calibration.attitude_log.used = 1;
    r.calibration.attitude_log.dropped = 2000;
    r.calibration.attitude_log.first_s = 0.0;
    r.calibration.attitude_log.last_s = 199.9;
    r.calibration.attitude_log.log_first_s = 1010.0;
    r.calibration.attitude_log.log_last_s = 1189.8;
    r.calibration.attitude_log.max_gap_s = 1.0;
    assert_status(
        fluxcal_calibrate_refusal(&r, FLUXCAL_ERR_TOO_FEW_SAMPLES, words, sizeof words, &needed),
        FLUXCAL_OK);
    assert_string_equal(words, "0 of 2000 samples lie within the attitude log (samples from t = 0 "
                               "to 199.9 s; the log from 1010 to 1189.8 s on their clock, +0 s "
                               "offset, gaps above 1 s left out): too few to fit");
    for (k = 0; k < 200; k += 3) /* a third of them 5 uT off */
        raw[3 * k] += 5000.0;
    for (k = 0; k < 200; k++)
        raw[3 * k + 2] = 50000.0 * ((double)(k % 20) / 10.0 - 0.95);
    fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    if (fluxcal_calibrate(&o, 200, raw, NULL, ws, size, &r) == FLUXCAL_ERR_OUTLIERS) {
        assert_status(
            fluxcal_calibrate_refusal(&r, FLUXCAL_ERR_OUTLIERS, words, sizeof words, &needed),
            FLUXCAL_OK);
        assert_non_null(strstr(words, "lie beyond that of the best fit"));
    }
    r.version = 3;
    assert_status(fluxcal_calibrate_refusal(&r, FLUXCAL_ERR_OUTLIERS, words, sizeof words, &needed),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    free(ws);
}

/* Each options problem has words of its own; options without one have
 * none, and a bad number is named. */
static void test_options_problems_in_words(void **state)
{
    fluxcal_calibrate_options o;
    char words[FLUXCAL_OPTIONS_AGAINST_LOG + 1][512];
    size_t needed, k;
    int p, q;
    (void)state;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    assert_status(fluxcal_calibrate_options_words(&o, 0, words[0], sizeof words[0], &needed),
                  FLUXCAL_OK);
    assert_string_equal(words[0], "");
    assert_status(fluxcal_calibrate_options_words(&o, 0, words[0], 4, NULL),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    o.field_sigma_nT = 10.0;
    assert_status(fluxcal_calibrate_options_words(&o, 0, words[0], sizeof words[0], &needed),
                  FLUXCAL_OK);
    assert_string_equal(words[0], "the field's 1-sigma (field_sigma) is the uncertainty of a "
                                  "constant field: give the field");
    o.field_sigma_nT = -1.0;
    o.noise_nT = -2.0;
    fluxcal_calibrate_options_words(&o, 0, words[0], sizeof words[0], &needed);
    assert_string_equal(words[0], "noise_nT is negative");
    o.noise_nT = 0.0;
    o.field_nT = 50000.0;
    o.field_ned_nT[1] = 1000.0;
    fluxcal_calibrate_options_words(&o, 0, words[0], 8, &needed);
    assert_int_equal(needed, strlen("the field's vector in NED is the field an attitude sees: "
                                    "give the attitude too") +
                                 1);
    /* one sentence per problem, none the same */
    memset(words, 0, sizeof words);
    for (k = 0; k < OPTIONS_PROBLEM_CASES; k++) {
        double arrays[4] = {0.0};
        p = options_problem_expected[k][0];
        fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
        set_options_problem((int)k, &o, arrays);
        assert_status(
            fluxcal_calibrate_options_words(&o, k == 10, words[p], sizeof words[p], &needed),
            FLUXCAL_OK);
        assert_true(strlen(words[p]) > 10);
    }
    for (p = 2; p <= FLUXCAL_OPTIONS_AGAINST_LOG; p++)
        for (q = 2; q < p; q++)
            assert_string_not_equal(words[p], words[q]);
}

/* Programs built against libfluxcal-file 1.0, and 1.1 or 1.2, hold records
 * of version 1 and 2: read fills them to their end and not a byte past it,
 * 1.3's version 3 with its lag, and the current one version 4. */
static void test_read_fills_each_programs_record(void **state)
{
    typedef int read_fn(const char *, size_t, fluxcal_calibration *, char *, size_t);
    static const struct {
        const char *node;
        unsigned int version;
        size_t size;
    } programs[] = {{"FLUXCAL_FILE_1.0", 1, offsetof(fluxcal_calibration, screened_kept)},
                    {"FLUXCAL_FILE_1.1", 2, offsetof(fluxcal_calibration, has_lag)},
                    {"FLUXCAL_FILE_1.3", 3, offsetof(fluxcal_calibration, attitude_log)},
                    {"FLUXCAL_FILE_1.4", 4, sizeof(fluxcal_calibration)}};
    fluxcal_calibration c;
    char *text, message[256];
    unsigned char *record = malloc(sizeof(fluxcal_calibration) + 64);
    size_t needed, p, k;
    (void)state;
    assert_non_null(record);
    fluxcal_calibration_init(&c, FLUXCAL_CALIBRATION_VERSION);
    c.kind = FLUXCAL_KIND_VECTOR;
    c.method = FLUXCAL_METHOD_VECTOR;
    c.reference = FLUXCAL_REFERENCE_ATTITUDE;
    c.field_nT = 50000.0;
    c.samples = 100;
    c.has_lag = c.lag_estimated = 1;
    c.lag_s = 0.25;
    c.lag_stddev_s = 0.001;
    /* a version 4 warning about a log a version 3 record cannot hold */
    c.attitude_log.used = 1;
    c.attitude_log.dropped = 7;
    c.warnings |= FLUXCAL_WARN_ATTITUDE_GAPS;
    assert_status(fluxcal_calibration_write(&c, NULL, 0, &needed), FLUXCAL_ERR_BUFFER_TOO_SMALL);
    text = malloc(needed);
    assert_non_null(text);
    assert_status(fluxcal_calibration_write(&c, text, needed, &needed), FLUXCAL_OK);
    for (p = 0; p < sizeof programs / sizeof programs[0]; p++) {
        void *found = dlvsym(RTLD_DEFAULT, "fluxcal_calibration_read", programs[p].node);
        read_fn *read;
        assert_non_null(found);
        memcpy(&read, &found, sizeof read); /* (POSIX's way from dlsym to a function) */
        assert_non_null(read);
        memset(record, 0xA5, sizeof(fluxcal_calibration) + 64);
        assert_status(read(text, strlen(text), (fluxcal_calibration *)(void *)record, message,
                           sizeof message),
                      FLUXCAL_OK);
        assert_int_equal(((fluxcal_calibration *)(void *)record)->version, programs[p].version);
        assert_int_equal(((fluxcal_calibration *)(void *)record)->warnings &
                             FLUXCAL_WARN_ATTITUDE_GAPS,
                         programs[p].version >= 4 ? FLUXCAL_WARN_ATTITUDE_GAPS : 0);
        for (k = programs[p].size; k < sizeof(fluxcal_calibration) + 64; k++)
            assert_int_equal(record[k], 0xA5);
    }
    memcpy(&c, record, sizeof c);
    assert_true(c.has_lag && c.lag_estimated);
    assert_near(c.lag_s, 0.25, 0.0);
    assert_near(c.lag_stddev_s, 0.001, 0.0);
    free(text);
    free(record);
}

/* ---- Exports ---- */

/* An attitude-aided calibration of a sensor mounted at roll, pitch, yaw
 * (deg; u = R b, R = Rz(yaw) Ry(pitch) Rx(roll)), from 600 attitudes. */
static void mounted_calibration(const double mount_deg[3], fluxcal_calibration *c, double *raw,
                                size_t n)
{
    const double ned[3] = {17000.0, 1200.0, 46000.0}, bias[3] = {50.0, -20.0, 80.0};
    const double d = 3.14159265358979323846 / 180.0;
    double *q = malloc(4 * n * sizeof *q), mount[4];
    fluxcal_calibrate_options o;
    fluxcal_calibrate_result r;
    size_t k;
    assert_non_null(q);
    fluxcal_quaternion_from_euler(mount_deg[0] * d, mount_deg[1] * d, mount_deg[2] * d, mount);
    for (k = 0; k < n; k++) {
        double a = (double)k, inverse[4], body[3], sensor[3];
        int i;
        fluxcal_quaternion_from_euler(30.0 * d * sin(a * 0.7), d * (2.5 + 7.5 * sin(a * 1.3)),
                                      d * fmod(a * 37.0, 360.0), q + 4 * k);
        inverse[0] = q[4 * k];
        for (i = 1; i < 4; i++)
            inverse[i] = -q[4 * k + i];
        assert_status(fluxcal_rotate_by_quaternions(1, inverse, ned, body), FLUXCAL_OK);
        assert_status(fluxcal_rotate_by_quaternions(1, mount, body, sensor), FLUXCAL_OK);
        for (i = 0; i < 3; i++)
            raw[3 * k + i] = (i == 1 ? 0.999 : 1.002) * (sensor[i] + bias[i]) +
                             0.3 * sin(a * 12.9898 + 78.233 * i);
    }
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.attitude_q = q;
    memcpy(o.field_ned_nT, ned, sizeof ned);
    assert_status(calibrate_with(&o, n, raw, NULL, &r), FLUXCAL_OK);
    *c = r.calibration;
    c->outliers = NULL;
    c->outliers_count = 0;
    free(q);
}

/* A parameter's value in an export ("NAME,value" or "...\tNAME\tvalue"). */
static double export_value(const char *text, const char *name)
{
    char key[72]; /* a name of up to 64 bytes (offsets_and_matrix's) and its marks */
    const char *at;
    snprintf(key, sizeof key, "\n%s,", name);
    at = strstr(text, key);
    if (at == NULL) {
        snprintf(key, sizeof key, "\t%s\t", name);
        at = strstr(text, key);
    }
    assert_non_null(at);
    return strtod(at + strlen(key), NULL);
}

/* An autopilot export's offsets and symmetric matrix, by its names (each
 * with %s for the axis): the diagonal's and the off-diagonal's (xy, xz, yz). */
static void offsets_and_matrix(const char *text, const char *offset_name, const char *diagonal_name,
                               const char *off_diagonal_name, double offset[3], double m[9])
{
    static const char *const axis[3] = {"X", "Y", "Z"};
    static const int above[3] = {1, 2, 5}, below[3] = {3, 6, 7};
    char name[64];
    int i;
    for (i = 0; i < 3; i++) {
        snprintf(name, sizeof name, offset_name, axis[i]);
        offset[i] = export_value(text, name);
        snprintf(name, sizeof name, diagonal_name, axis[i]);
        m[4 * i] = export_value(text, name);
        snprintf(name, sizeof name, off_diagonal_name, axis[i]);
        m[above[i]] = m[below[i]] = export_value(text, name);
    }
}

/* The rotation an autopilot applies for roll, pitch, yaw in degrees. */
static void autopilot_matrix(double roll, double pitch, double yaw, double m[9])
{
    const double d = 3.14159265358979323846 / 180.0, unit[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double q[4], column[9];
    int i, j;
    fluxcal_quaternion_from_euler(roll * d, pitch * d, yaw * d, q);
    for (i = 0; i < 3; i++)
        fluxcal_rotate_by_quaternions(1, q, unit + 3 * i, column + 3 * i);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            m[3 * i + j] = column[3 * j + i];
}

/* The exports' mountings, worked through as ArduPilot (turn, then correct)
 * and PX4 (correct, then turn) apply them, give the field fluxcal's own
 * correction gives in the body frame: to the rounding of the printed
 * numbers when the rotation is held exactly, to the estimate's 3 sigma when
 * a standard rotation stands for it. */
static void test_export_mounting_as_the_autopilots_apply_it(void **state)
{
    static const double mounts[2][3] = {{0.0, 0.0, 90.0}, {1.5, -0.8, 92.0}};
    static const int ardupilot_orient[2] = {6, 101};
    enum { N = 600 };
    static double raw[3 * N], body[3 * N];
    fluxcal_export_options o;
    fluxcal_calibration c;
    char text[8192], words[512];
    size_t needed, k;
    int m, i, j;
    (void)state;
    for (m = 0; m < 2; m++) {
        double ap[9], ofs[3], mat[9], px4[9], off[3], scale[9], worst_ap = 0.0, worst_px4 = 0.0;
        int orient, rot;
        mounted_calibration(mounts[m], &c, raw, N);
        assert_status(fluxcal_calibration_correct_n(&c, N, raw, NULL, body), FLUXCAL_OK);
        fluxcal_export_options_init(&o, FLUXCAL_EXPORT_OPTIONS_VERSION);
        o.format = "ardupilot";
        assert_status(fluxcal_calibration_export(&c, &o, text, sizeof text, &needed), FLUXCAL_OK);
        orient = (int)export_value(text, "COMPASS_ORIENT");
        assert_int_equal(orient, ardupilot_orient[m]);
        assert_int_equal(fluxcal_export_warning_count(&c, &o), m == 1);
        if (orient == 101) {
            assert_true(export_value(text, "CUST_ROT_ENABLE") == 1.0);
            autopilot_matrix(export_value(text, "CUST_ROT1_ROLL"),
                             export_value(text, "CUST_ROT1_PITCH"),
                             export_value(text, "CUST_ROT1_YAW"), ap);
            assert_status(fluxcal_export_warning(&c, &o, 0, words, sizeof words, &needed),
                          FLUXCAL_OK);
            assert_non_null(strstr(words, "custom rotation 1"));
        } else
            autopilot_matrix(0.0, 0.0, 270.0, ap); /* ROTATION_YAW_270 */
        offsets_and_matrix(text, "COMPASS_OFS_%s", "COMPASS_DIA_%s", "COMPASS_ODI_%s", ofs, mat);
        o.format = "px4";
        assert_status(fluxcal_calibration_export(&c, &o, text, sizeof text, &needed), FLUXCAL_OK);
        rot = (int)export_value(text, "CAL_MAG0_ROT");
        assert_int_equal(rot, 6);
        assert_int_equal(fluxcal_export_warning_count(&c, &o), m == 1);
        autopilot_matrix(0.0, 0.0, 270.0, px4);
        offsets_and_matrix(text, "CAL_MAG0_%sOFF", "CAL_MAG0_%sSCALE", "CAL_MAG0_%sODIAG", off,
                           scale);
        for (k = 0; k < N; k++) {
            double turned[3], px4_in[3], px4_mid[3];
            for (i = 0; i < 3; i++) {
                turned[i] = ofs[i];
                px4_in[i] = raw[3 * k + i] / 1e5 - off[i];
                for (j = 0; j < 3; j++)
                    turned[i] += ap[3 * i + j] * raw[3 * k + j] / 100.0;
            }
            for (i = 0; i < 3; i++) {
                double a = 0.0;
                px4_mid[i] = 0.0;
                for (j = 0; j < 3; j++) {
                    a += mat[3 * i + j] * turned[j];
                    px4_mid[i] += scale[3 * i + j] * px4_in[j];
                }
                worst_ap = fmax(worst_ap, fabs(100.0 * a - body[3 * k + i]));
            }
            for (i = 0; i < 3; i++) {
                double p = 0.0;
                for (j = 0; j < 3; j++)
                    p += px4[3 * i + j] * px4_mid[j];
                worst_px4 = fmax(worst_px4, fabs(1e5 * p - body[3 * k + i]));
            }
        }
        print_message("mounting %d: ArduPilot within %.3g nT, PX4 within %.3g nT\n", m, worst_ap,
                      worst_px4);
        if (m == 0) {
            /* the standard rotation stands for an estimate 3 sigma from it */
            double sigma = fmax(c.rotation_stddev_rad[0],
                                fmax(c.rotation_stddev_rad[1], c.rotation_stddev_rad[2]));
            assert_true(worst_ap < 3.0 * sigma * 50000.0 + 1e-6);
            assert_true(worst_px4 < 3.0 * sigma * 50000.0 + 1e-6);
        } else {
            assert_true(worst_ap < 1e-6);    /* the custom rotation holds it */
            assert_true(worst_px4 > 1000.0); /* 2.6 deg of 49 uT PX4 cannot hold */
        }
    }
}

static void test_export_contract(void **state)
{
    fluxcal_calibration c;
    fluxcal_export_options o;
    char text[4096], words[512], message[256];
    size_t needed;
    int i;
    (void)state;
    assert_status(fluxcal_calibration_load(DATA "v1.4-diagonal.json", &c, message, sizeof message),
                  FLUXCAL_OK);
    assert_status(fluxcal_export_options_init(&o, 2), FLUXCAL_ERR_VERSION);
    assert_status(fluxcal_export_options_init(&o, FLUXCAL_EXPORT_OPTIONS_VERSION), FLUXCAL_OK);
    for (i = 0; fluxcal_export_format(i) != NULL; i++) {
        o.format = fluxcal_export_format(i);
        assert_status(fluxcal_calibration_export(&c, &o, NULL, 0, &needed),
                      FLUXCAL_ERR_BUFFER_TOO_SMALL);
        assert_true(needed < sizeof text);
        assert_status(fluxcal_calibration_export(&c, &o, text, sizeof text, &needed), FLUXCAL_OK);
        assert_int_equal(strlen(text) + 1, needed);
        assert_non_null(strstr(text, "a fluxcal calibration"));
    }
    assert_int_equal(i, 5);
    o.format = "ardupilot";
    o.instance = 0; /* ArduPilot's compasses are 1 to 3 */
    assert_status(fluxcal_calibration_export(&c, &o, text, sizeof text, &needed),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    o.instance = 2;
    assert_status(fluxcal_calibration_export(&c, &o, text, sizeof text, &needed), FLUXCAL_OK);
    assert_non_null(strstr(text, "COMPASS_OFS2_X,"));
    o.format = "matlab"; /* instance is not matlab's */
    assert_status(fluxcal_calibration_export(&c, &o, text, sizeof text, &needed),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    o.instance = -1;
    o.format = "c-header";
    o.name = "9lives";
    assert_status(fluxcal_calibration_export(&c, &o, text, sizeof text, &needed),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    o.name = "mag0";
    assert_status(fluxcal_calibration_export(&c, &o, text, sizeof text, &needed), FLUXCAL_OK);
    assert_non_null(strstr(text, "#ifndef MAG0_H\n#define MAG0_H\n"));
    o.format = "yaml";
    assert_status(fluxcal_calibration_export(&c, &o, text, sizeof text, &needed),
                  FLUXCAL_ERR_INVALID_ARGUMENT);
    /* a reduced model says what it did not calibrate */
    o.format = "px4";
    o.name = NULL;
    assert_int_equal(fluxcal_export_warning_count(&c, &o), 1);
    assert_status(fluxcal_export_warning(&c, &o, 0, words, sizeof words, &needed), FLUXCAL_OK);
    assert_non_null(strstr(words, "is the diagonal model: alpha, beta, gamma were held"));
    /* an offset that overflowed is refused, not written */
    c.params.bias_nT[0] = 1.5e308;
    c.params.scale[0] = 1.5;
    assert_status(fluxcal_calibration_export(&c, &o, text, sizeof text, &needed),
                  FLUXCAL_ERR_NONFINITE);
}

/* ---- Publishing ---- */

static void test_publish(void **state)
{
    char dir[] = "/tmp/fluxcal-publish-XXXXXX", path[128], other[128], message[512], *text;
    const char *inputs[2];
    size_t length;
    (void)state;
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/cal.json", dir);
    snprintf(other, sizeof other, "%s/input.csv", dir);
    assert_status(fluxcal_file_publish(path, "first\n", 6, 0, NULL, message, sizeof message),
                  FLUXCAL_OK);
    assert_status(fluxcal_file_publish(path, "second\n", 7, 0, NULL, message, sizeof message),
                  FLUXCAL_ERR_EXISTS);
    assert_non_null(strstr(message, "file exists"));
    text = slurp(path, &length);
    assert_string_equal(text, "first\n");
    free(text);
    assert_status(fluxcal_file_publish(path, "second\n", 7, 1, NULL, message, sizeof message),
                  FLUXCAL_OK);
    text = slurp(path, &length);
    assert_string_equal(text, "second\n");
    free(text);
    /* an input is never an output, by any name */
    assert_int_equal(symlink(path, other), 0);
    inputs[0] = other;
    inputs[1] = NULL;
    assert_status(fluxcal_file_publish(path, "third\n", 6, 1, inputs, message, sizeof message),
                  FLUXCAL_ERR_IO);
    assert_non_null(strstr(message, "input"));
    text = slurp(path, &length);
    assert_string_equal(text, "second\n");
    free(text);
    snprintf(message, sizeof message, "%s/nowhere/cal.json", dir);
    assert_status(fluxcal_file_publish(message, "x", 1, 1, NULL, path, sizeof path),
                  FLUXCAL_ERR_IO);
    unlink(other);
    snprintf(path, sizeof path, "%s/cal.json", dir);
    unlink(path);
    assert_int_equal(rmdir(dir), 0); /* nothing else was left behind */
}

static void test_export_options_layout(void **state)
{
    size_t count = 0, size = 0;
    const fluxcal_member *m = fluxcal_file_struct_layout("fluxcal_export_options", &count, &size);
    (void)state;
    assert_non_null(m);
    assert_int_equal(size, sizeof(fluxcal_export_options));
    assert_int_equal(count, 6);
    assert_string_equal(m[5].name, "source");
    assert_int_equal(m[5].type, FLUXCAL_MEMBER_TEXT);
    assert_int_equal(m[5].offset, offsetof(fluxcal_export_options, source));
    assert_int_equal(m[3].offset, offsetof(fluxcal_export_options, system_id));
    assert_null(fluxcal_file_struct_layout("fluxcal_calibration", &count, &size));
    assert_int_equal(count + size, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_earlier_files_correct_the_same),
        cmocka_unit_test(test_earlier_files_round_trip),
        cmocka_unit_test(test_every_kind_round_trips),
        cmocka_unit_test(test_warnings_and_notes),
        cmocka_unit_test(test_hostile_files),
        cmocka_unit_test(test_refusals_in_words),
        cmocka_unit_test(test_options_problems_in_words),
        cmocka_unit_test(test_read_fills_each_programs_record),
        cmocka_unit_test(test_export_contract),
        cmocka_unit_test(test_export_mounting_as_the_autopilots_apply_it),
        cmocka_unit_test(test_publish),
        cmocka_unit_test(test_export_options_layout),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
