/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The words every front end shows: a calibration's warnings, one table in
 * the order they are shown, and why fluxcal_calibrate() refused. */
#include "file_internal.h"

typedef void (*word_fn)(text_out *out, const fluxcal_calibration *c);

typedef struct warning_words {
    unsigned int flag;
    const char *code; /* in the file's "warning_codes" */
    word_fn say;
} warning_words;

/* The parameters of a mask, named: "bz, kz, beta, gamma". */
void file_say_parameters(text_out *out, unsigned int mask)
{
    int i, first = 1;
    for (i = 0; i < 9; i++)
        if (mask & FLUXCAL_PARAM_BIT(i)) {
            text_out_format(out, "%s%s", first ? "" : ", ", fluxcal_param_name(i));
            first = 0;
        }
}

/* The readings a log (what) did not cover, left out. */
static void say_log_gaps(text_out *out, const fluxcal_calibration *c,
                         const fluxcal_reference_log *log, const char *what)
{
    text_out_format(out,
                    "%zu of the %zu samples lie outside the %s or inside its gaps longer than %g "
                    "s; they were not fitted",
                    log->dropped, log->dropped + c->samples, what, log->max_gap_s);
}

static void say_reference_gaps(text_out *out, const fluxcal_calibration *c)
{
    say_log_gaps(out, c, &c->reference_log, "reference log");
}

static void say_attitude_gaps(text_out *out, const fluxcal_calibration *c)
{
    if (c->version >= 4) /* (an older record has no log to read) */
        say_log_gaps(out, c, &c->attitude_log, "attitude log");
}

static void say_sensor_gaps(text_out *out, const fluxcal_calibration *c)
{
    if (c->version >= 4)
        say_log_gaps(out, c, &c->against_log, "other sensor's recording");
}

static void say_field_unused(text_out *out, const fluxcal_calibration *c)
{
    (void)c;
    text_out_str(out, "the readings come with a per-sample reference (a ref column or a log), "
                      "which is used; the constant field given is not");
}

static void say_reference_unused(text_out *out, const fluxcal_calibration *c)
{
    (void)c;
    text_out_str(out, "the readings come with reference vectors, which make the vector "
                      "calibration; the per-sample magnitude beside them (ref) is not used");
}

static void say_temperature_unused(text_out *out, const fluxcal_calibration *c)
{
    if (c->kind == FLUXCAL_KIND_VECTOR)
        text_out_str(out, "the readings have temperatures, but the vector calibration has no "
                          "temperature terms; they are not used");
    else
        text_out_str(out, "the readings have temperatures, but only the batch fit of the full "
                          "model against the field's magnitude has temperature terms; they are "
                          "not used");
}

static void say_temperature_undetermined(text_out *out, const fluxcal_calibration *c)
{
    text_out_format(out,
                    "the temperatures span %.3g K, too little to determine the temperature "
                    "terms (their 1-sigma over it exceeds 1 %% of the field, or under 1 K): the "
                    "nine-parameter model was fitted",
                    c->temperature_range_C[1] - c->temperature_range_C[0]);
}

static void say_temperature_failed(text_out *out, const fluxcal_calibration *c)
{
    text_out_format(out,
                    "the temperature terms could not be fitted (%s): the nine-parameter model "
                    "was fitted",
                    fluxcal_strerror(c->temperature_status));
}

/* The accepted model the comparison puts well before the one fitted, if any. */
static const fluxcal_model_score *better_model(const fluxcal_calibration *c)
{
    const fluxcal_model_score *best = NULL;
    size_t i;
    for (i = 0; c->version >= 2 && i < c->model_candidates && i < FLUXCAL_MODEL_CANDIDATES; i++) {
        const fluxcal_model_score *s = &c->model_selection[i];
        if (s->status == FLUXCAL_OK && s->model != c->model && s->criterion < -10.0 &&
            (best == NULL || s->criterion < best->criterion))
            best = s;
    }
    return best;
}

static void say_reduced(text_out *out, const fluxcal_calibration *c)
{
    const fluxcal_model_score *better = better_model(c);
    text_out_format(out, "the %s model was fitted: ", fluxcal_model_name(c->model));
    file_say_parameters(out, c->held);
    text_out_str(out, " held at nominal values (bias 0, scale 1, angle 0), not calibrated");
    if (better != NULL)
        text_out_format(out,
                        "; the %s model describes these readings better (its criterion is %.4g "
                        "lower: the models compared)",
                        fluxcal_model_name(better->model), -better->criterion);
    if (c->model >= FLUXCAL_MODEL_PLANAR_X && c->model <= FLUXCAL_MODEL_PLANAR_Z)
        text_out_format(out,
                        "; the in-plane terms take up what the held ones do in this plane, so it "
                        "corrects readings of the sensor turned about its %c axis, not in other "
                        "attitudes",
                        "xyz"[c->model - FLUXCAL_MODEL_PLANAR_X]);
}

static void say_relative(text_out *out, const fluxcal_calibration *c)
{
    (void)c;
    text_out_str(out, "no field and no reference: relative calibration (|B| taken as the data's "
                      "mean radius; the overall scale is not calibrated)");
}

static void say_low_coverage(text_out *out, const fluxcal_calibration *c)
{
    text_out_format(out,
                    "the readings cover only %.0f %% of the sphere; more attitudes would "
                    "tighten the estimate",
                    100.0 * c->coverage);
}

static void say_noise_above_sigma(text_out *out, const fluxcal_calibration *c)
{
    text_out_format(out,
                    "the residual RMS (%.3g nT) is well above the noise given, %.3g nT: the "
                    "noise, the field or the model is not what was assumed",
                    c->residual_rms_nT, c->noise_nT);
}

static void say_refused(text_out *out, const fluxcal_calibration *c)
{
    text_out_format(out,
                    "the filter refused %zu of %zu samples (not finite, out of the model or "
                    "beyond its innovation gate)",
                    c->refused, c->samples);
}

static void say_inconsistent(text_out *out, const fluxcal_calibration *c)
{
    text_out_format(out,
                    "the filter's innovations are %.3g times the variance its covariance "
                    "predicts (1 is consistent): the noise is not white or not as assumed; the "
                    "1-sigma values may not hold",
                    c->consistency);
}

static void say_repeated(text_out *out, const fluxcal_calibration *c)
{
    text_out_format(out,
                    "%zu readings repeat the one before them exactly (a stale value logged "
                    "again?); they are not counted as information",
                    c->repeated);
}

static void say_outliers(text_out *out, const fluxcal_calibration *c)
{
    double share = c->samples > 0 ? 100.0 * (double)c->outliers_count / (double)c->samples : 0;
    text_out_format(out, "%zu readings (%.2g %%) lie beyond ", c->outliers_count, share);
    if (c->kind == FLUXCAL_KIND_THERMAL)
        text_out_str(out, "the residual level of the temperature model and were set aside");
    else if (c->kind == FLUXCAL_KIND_VECTOR)
        text_out_str(out, "the vector residual's level and were set aside");
    else if (c->method == FLUXCAL_METHOD_EKF)
        text_out_str(out, "the filter's gate under its estimate");
    else
        text_out_str(out, "the outlier level and were set aside: spikes or disturbances?");
    text_out_str(out, " (listed in the calibration file)");
}

static void say_correlated(text_out *out, const fluxcal_calibration *c)
{
    text_out_format(out,
                    "the estimate moves with the stretch of the recording it is fitted on more "
                    "than white noise allows (residuals correlated in time, a drifting field or "
                    "sensor, or attitudes the model fits unevenly): the 1-sigma values were "
                    "widened up to %.3gx for it",
                    c->correlation_widening);
}

static void say_no_handover(text_out *out, const fluxcal_calibration *c)
{
    (void)c;
    text_out_str(out, "the readings never surrounded a well-determined centre, so the paper's "
                      "filter did not take over: the estimate is the quadric stage's");
}

static const char kept_words[] = "they were kept (asked, or no room in the workspace to set them "
                                 "aside)";

static void say_saturated(text_out *out, const fluxcal_calibration *c)
{
    int a, first = 1;
    if (c->version < 2)
        return;
    text_out_format(out, "%zu readings (%.2g %%) saturated", c->saturated,
                    c->samples + c->saturated > 0
                        ? 100.0 * (double)c->saturated / (double)(c->samples + c->saturated)
                        : 0.0);
    for (a = 0; a < 3; a++) {
        double low = c->saturation_low_nT[a] / c->unit_nT;
        double high = c->saturation_high_nT[a] / c->unit_nT;
        if (c->saturated_axis[a] == 0)
            continue;
        text_out_format(out, "%s%zu with b%c stuck at ", first ? ": " : ", ", c->saturated_axis[a],
                        "xyz"[a]);
        if (low != 0.0 && high != 0.0)
            text_out_format(out, "%.6g or %.6g", low, high);
        else
            text_out_format(out, "%.6g", low != 0.0 ? low : high);
        first = 0;
    }
    text_out_str(out, first ? " (flagged over range by the device)" : "");
    text_out_format(out, "; %s", c->screened_kept ? kept_words : "they were set aside");
}

static void say_temperature_outliers(text_out *out, const fluxcal_calibration *c)
{
    if (c->version < 2)
        return;
    text_out_format(out,
                    "%zu readings have a temperature far from their neighbours' (a bad "
                    "temperature reading?); %s",
                    c->temperature_outliers, c->screened_kept ? kept_words : "they were set aside");
}

/* Which unit would make readings ratio times the field's size agree with
 * it, in words ("" when none fits within a factor 1.5). */
static void say_unit_for(text_out *out, double ratio)
{
    static const struct {
        double ratio;
        const char *words;
    } units[] = {{1e-3, "readings in uT"},     {1e-2, "readings in mG"},
                 {1e-5, "readings in G"},      {1e-9, "readings in T"},
                 {1e3, "a field given in uT"}, {1e-6, "readings in uT against a field in mG"}};
    size_t i;
    for (i = 0; i < sizeof units / sizeof units[0]; i++)
        if (ratio > units[i].ratio / 1.5 && ratio < units[i].ratio * 1.5) {
            text_out_format(out, "%s would explain it", units[i].words);
            return;
        }
    if (ratio > 1.0)
        text_out_format(out,
                        "raw counts of %.3g nT, or a field in another unit than nT, would "
                        "explain it",
                        1.0 / ratio);
    else
        text_out_format(out, "raw counts of %.3g nT would explain it", 1.0 / ratio);
}

static void say_unit_mismatch(text_out *out, const fluxcal_calibration *c)
{
    if (c->version < 2)
        return;
    text_out_format(out, "the readings are %.3g times the field's size, though read as %s (",
                    c->radius_ratio, c->unit);
    say_unit_for(out, c->radius_ratio);
    text_out_str(out, "): the scale factors take up the difference");
}

static void say_lag(text_out *out, const fluxcal_calibration *c)
{
    if (c->version < 3)
        return;
    text_out_format(out,
                    "the readings seem to lag the attitude by %.3g s (+- %.2g, from the fit's "
                    "profile over a lag): the mounting and the parameters take that up; fit "
                    "the lag (estimate_lag, --estimate-lag)",
                    c->lag_s, c->lag_stddev_s);
}

static void say_sensors_disagree(text_out *out, const fluxcal_calibration *c)
{
    if (c->version < 3)
        return;
    text_out_format(out,
                    "the two magnetometers disagree after the alignment: up to %.1f deg apart "
                    "(%.1f in x-y, %.0f nT), beyond what ArduPilot (90 deg, 60 deg in x-y, "
                    "200 mG in x-y) or PX4 (60 deg) arm with: interference near one of them, "
                    "or readings that are not of the same moments",
                    angle_deg(c->consistency_angle_max_rad),
                    angle_deg(c->consistency_xy_angle_max_rad), c->consistency_xy_length_max_nT);
}

static void say_drift(text_out *out, const fluxcal_calibration *c)
{
    int i, worst = 0;
    if (c->version < 2)
        return;
    for (i = 1; i < 9; i++)
        if (fabs(c->halves_sigmas[i]) > fabs(c->halves_sigmas[worst]))
            worst = i;
    text_out_format(out,
                    "the recording's first and second halves in time disagree beyond their "
                    "uncertainty (%s moves by %.3g%s, %.1f sigma): the sensor or the field "
                    "drifted during it",
                    fluxcal_param_name(worst),
                    worst >= 6 ? c->halves_difference[worst] * 180.0 / 3.14159265358979323846
                               : c->halves_difference[worst],
                    worst < 3   ? " nT"
                    : worst < 6 ? ""
                                : " deg",
                    c->halves_sigmas[worst]);
}

/* The order every front end shows them in: what happened to the input
 * first, then the fit's findings. */
static const warning_words table[] = {
    {FLUXCAL_WARN_SATURATED, "saturated", say_saturated},
    {FLUXCAL_WARN_TEMPERATURE_OUTLIERS, "temperature_outliers", say_temperature_outliers},
    {FLUXCAL_WARN_UNIT_MISMATCH, "unit_mismatch", say_unit_mismatch},
    {FLUXCAL_WARN_REFERENCE_GAPS, "reference_gaps", say_reference_gaps},
    {FLUXCAL_WARN_FIELD_UNUSED, "field_unused", say_field_unused},
    {FLUXCAL_WARN_REFERENCE_UNUSED, "reference_unused", say_reference_unused},
    {FLUXCAL_WARN_TEMPERATURE_UNUSED, "temperature_unused", say_temperature_unused},
    {FLUXCAL_WARN_TEMPERATURE_UNDETERMINED, "temperature_undetermined",
     say_temperature_undetermined},
    {FLUXCAL_WARN_TEMPERATURE_FAILED, "temperature_failed", say_temperature_failed},
    {FLUXCAL_WARN_REDUCED, "reduced", say_reduced},
    {FLUXCAL_WARN_RELATIVE, "relative", say_relative},
    {FLUXCAL_WARN_LOW_COVERAGE, "low_coverage", say_low_coverage},
    {FLUXCAL_WARN_NOISE_ABOVE_SIGMA, "noise_above_sigma", say_noise_above_sigma},
    {FLUXCAL_WARN_REFUSED, "refused", say_refused},
    {FLUXCAL_WARN_REPEATED, "repeated", say_repeated},
    {FLUXCAL_WARN_OUTLIERS, "outliers", say_outliers},
    {FLUXCAL_WARN_CORRELATED, "correlated", say_correlated},
    {FLUXCAL_WARN_DRIFT, "drift", say_drift},
    {FLUXCAL_WARN_LAG, "lag", say_lag},
    {FLUXCAL_WARN_SENSORS_DISAGREE, "sensors_disagree", say_sensors_disagree},
    {FLUXCAL_WARN_ATTITUDE_GAPS, "attitude_gaps", say_attitude_gaps},
    {FLUXCAL_WARN_SENSOR_GAPS, "sensor_gaps", say_sensor_gaps},
    {FLUXCAL_WARN_INCONSISTENT, "inconsistent", say_inconsistent},
    {FLUXCAL_WARN_NO_HANDOVER, "no_handover", say_no_handover},
};
#define WARNINGS (sizeof table / sizeof table[0])

const char *fluxcal_warning_code(unsigned int flag)
{
    size_t i;
    for (i = 0; i < WARNINGS; i++)
        if (table[i].flag == flag)
            return table[i].code;
    return NULL;
}

unsigned int file_warning_flag(const char *code)
{
    size_t i;
    for (i = 0; i < WARNINGS; i++)
        if (strcmp(table[i].code, code) == 0)
            return table[i].flag;
    return 0;
}

/* The notes, one per line: where the index-th starts and its length;
 * the count when index is beyond. */
static size_t note_at(const char *notes, size_t index, const char **start, size_t *length)
{
    size_t count = 0;
    const char *p = notes;
    while (*p != '\0') {
        const char *end = strchr(p, '\n');
        size_t n = end != NULL ? (size_t)(end - p) : strlen(p);
        if (count == index) {
            *start = p;
            *length = n;
        }
        count++;
        p += n + (end != NULL);
    }
    return count;
}

size_t fluxcal_calibration_warning_count(const fluxcal_calibration *c)
{
    const char *start;
    size_t i, count = 0, length;
    if (c == NULL || c->version < 1 || c->version > FLUXCAL_CALIBRATION_VERSION)
        return 0;
    for (i = 0; i < WARNINGS; i++)
        count += (c->warnings & table[i].flag) != 0;
    return count + note_at(c->notes, SIZE_MAX, &start, &length);
}

int fluxcal_calibration_warning(const fluxcal_calibration *c, size_t index, unsigned int *flag,
                                char *buffer, size_t size, size_t *needed)
{
    text_out out;
    const char *start = "";
    size_t i, length = 0;
    if (c == NULL || c->version < 1 || c->version > FLUXCAL_CALIBRATION_VERSION || needed == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    text_out_init(&out, buffer, size);
    for (i = 0; i < WARNINGS; i++) {
        if (!(c->warnings & table[i].flag))
            continue;
        if (index-- == 0) {
            if (flag != NULL)
                *flag = table[i].flag;
            table[i].say(&out, c);
            return file_finish(&out, needed);
        }
    }
    if (index >= note_at(c->notes, index, &start, &length))
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (flag != NULL)
        *flag = 0;
    text_out_bytes(&out, start, length);
    return file_finish(&out, needed);
}

/* ---- Readings about to be corrected ---- */

static const unsigned int readings_findings[] = {FLUXCAL_READINGS_OUTSIDE_TEMPERATURE,
                                                 FLUXCAL_READINGS_OTHER_SIZE};
#define READINGS_FINDINGS (sizeof readings_findings / sizeof readings_findings[0])

size_t fluxcal_readings_warning_count(const fluxcal_calibration *c,
                                      const fluxcal_readings_check *check)
{
    unsigned int found = fluxcal_readings_findings(c, check, NULL);
    size_t i, count = 0;
    for (i = 0; i < READINGS_FINDINGS; i++)
        count += (found & readings_findings[i]) != 0;
    return count;
}

int fluxcal_readings_warning(const fluxcal_calibration *c, const fluxcal_readings_check *check,
                             size_t index, char *buffer, size_t size, size_t *needed)
{
    double ratio;
    unsigned int found = fluxcal_readings_findings(c, check, &ratio), flag = 0;
    size_t i;
    text_out out;
    if (needed == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    for (i = 0; i < READINGS_FINDINGS; i++)
        if ((found & readings_findings[i]) && index-- == 0) {
            flag = readings_findings[i];
            break;
        }
    if (flag == 0)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    text_out_init(&out, buffer, size);
    if (flag == FLUXCAL_READINGS_OUTSIDE_TEMPERATURE)
        text_out_format(&out,
                        "%zu of %zu readings lie outside the temperatures the calibration was "
                        "fitted over (%.4g to %.4g degC; these span %.4g to %.4g degC): its "
                        "temperature terms are extrapolated there",
                        check->outside_temperature, check->readings, c->temperature_range_C[0],
                        c->temperature_range_C[1], check->temperature_low_C,
                        check->temperature_high_C);
    else
        text_out_format(&out,
                        "the readings are %.3g times the size of those the calibration was "
                        "fitted on (read in %s): another unit, or another sensor's calibration?",
                        ratio, c->unit);
    return file_finish(&out, needed);
}

/* ---- The models compared ---- */

/* A parameter's value with its unit, in the file's units. */
static void say_value(text_out *out, int p, double v)
{
    if (p >= 6)
        text_out_format(out, "%.4g deg", angle_deg(v));
    else if (p >= 3)
        text_out_format(out, "%.6g", v);
    else
        text_out_format(out, "%.5g nT", v);
}

int fluxcal_model_selection_line(const fluxcal_calibration *c, size_t index, char *buffer,
                                 size_t size, size_t *needed)
{
    const fluxcal_model_score *s;
    text_out out;
    if (c == NULL || needed == NULL || c->version < 2 || index >= c->model_candidates ||
        index >= FLUXCAL_MODEL_CANDIDATES)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    s = &c->model_selection[index];
    text_out_init(&out, buffer, size);
    {
        const char *name = fluxcal_model_name(s->model) ? fluxcal_model_name(s->model) : "?";
        size_t length = strlen(name);
        text_out_str(&out, name);
        text_out_bytes(&out, "          ", length < 9 ? 10 - length : 1);
        text_out_format(&out, "%u parameters: ", s->free_parameters);
    }
    if (s->status == FLUXCAL_OK) {
        text_out_format(&out, "modulus residual %.4g nT, criterion %+.4g", s->residual_rms_nT,
                        s->criterion);
        if (index == 0 && s->model == c->model)
            text_out_str(&out, " (fitted)");
    } else if (s->status == FLUXCAL_ERR_MODEL_MISMATCH && s->held_parameter >= 0 &&
               s->held_parameter < 3 && s->held_judged_by == s->model) {
        text_out_format(&out,
                        "refused: holds %s at 0 nT, but the readings along %c lie beyond "
                        "the field: it is at least ",
                        fluxcal_param_name(s->held_parameter), "xyz"[s->held_parameter]);
        say_value(&out, s->held_parameter, s->held_estimate);
    } else if (s->status == FLUXCAL_ERR_MODEL_MISMATCH && s->held_parameter >= 0 &&
               s->held_parameter < 9) {
        text_out_format(&out, "refused: holds %s at ", fluxcal_param_name(s->held_parameter));
        say_value(&out, s->held_parameter, s->held_parameter >= 3 && s->held_parameter < 6);
        text_out_format(&out, ", the %s model, which fits better, puts it at ",
                        fluxcal_model_name(s->held_judged_by)
                            ? fluxcal_model_name(s->held_judged_by)
                            : "other");
        say_value(&out, s->held_parameter, s->held_estimate);
        text_out_str(&out, " +- ");
        say_value(&out, s->held_parameter, s->held_stddev);
    } else {
        text_out_format(&out, "refused: %s", fluxcal_strerror(s->status));
    }
    return file_finish(&out, needed);
}

/* ---- Refusals ---- */

static void refuse_few(text_out *out, const fluxcal_calibrate_result *r)
{
    const fluxcal_calibration *c = &r->calibration;
    int attitude = r->version >= 7 && c->attitude_log.used && c->attitude_log.dropped > 0;
    int sensor = r->version >= 7 && c->against_log.used && c->against_log.dropped > 0;
    const fluxcal_reference_log *log = attitude ? &c->attitude_log
                                       : sensor ? &c->against_log
                                                : &c->reference_log;
    if (!log->used || log->dropped == 0) {
        text_out_format(out, "too few samples to fit: %zu (at least %d, from many attitudes)",
                        r->samples, FLUXCAL_FIT_MIN_SAMPLES);
        if (r->version >= 5 && c->saturated > 0 && !c->screened_kept)
            text_out_format(out, ", after %zu saturated readings were set aside", c->saturated);
        if (r->version >= 5 && c->temperature_outliers > 0 && !c->screened_kept)
            text_out_format(out, ", after %zu with stray temperatures were set aside",
                            c->temperature_outliers);
        return;
    }
    text_out_format(out, "%zu of %zu samples lie within the %s", r->samples,
                    r->samples + log->dropped,
                    attitude ? "attitude log"
                    : sensor ? "other sensor's recording"
                             : "reference log");
    if (log->file[0] != '\0')
        text_out_format(out, " %s", log->file);
    text_out_format(out,
                    " (samples from t = %g to %g s; the log from %g to %g s on their clock, %+g s "
                    "offset, gaps above %g s left out): too few to fit",
                    log->first_s, log->last_s, log->log_first_s, log->log_last_s, log->offset_s,
                    log->max_gap_s);
}

/* Readings fewer than this that the nine are refused on are too few to
 * tell more (each of the jackknife's four stretches then has under ten). */
#define FEW_FOR_NINE 40

static void refuse_unobservable(text_out *out, const fluxcal_calibrate_result *r)
{
    unsigned int rotation = r->unobservable >> FLUXCAL_NPARAMS;
    if (r->version >= 6 && r->calibration.accel_status < 0) {
        text_out_format(out,
                        "the accelerometer saw gravity in too few directions to determine its "
                        "alignment to the sensor (%zu readings at rest, within %.1f deg of "
                        "each other): tilt the sensor through more attitudes at rest, or fit "
                        "without its columns",
                        r->calibration.accel_readings, angle_deg(r->calibration.accel_span_rad));
        return;
    }
    if (r->method == FLUXCAL_METHOD_VECTOR &&
        (r->unobservable & FLUXCAL_PARAM_ALL) == FLUXCAL_PARAM_ALL) {
        text_out_str(out, "the reference vectors (ref_x, ref_y, ref_z) do not span space: they "
                          "lie in a plane or on a line, so the sensor's third direction is not "
                          "seen");
        return;
    }
    if (r->method != FLUXCAL_METHOD_VECTOR && r->samples < FEW_FOR_NINE) {
        /* with few, each stretch of the readings holds what the others lack */
        text_out_format(out, "too few readings to determine all parameters: %zu (", r->samples);
        file_say_parameters(out, r->unobservable & FLUXCAL_PARAM_ALL);
        text_out_str(out, " undetermined); take more, turning the sensor through many attitudes");
        return;
    }
    text_out_format(out, "%s (", fluxcal_strerror(FLUXCAL_ERR_UNOBSERVABLE));
    file_say_parameters(out, r->unobservable & FLUXCAL_PARAM_ALL);
    if (r->method == FLUXCAL_METHOD_VECTOR) {
        if (rotation != 0)
            text_out_str(out,
                         (r->unobservable & FLUXCAL_PARAM_ALL) ? ", the rotation" : "the rotation");
        text_out_str(out, "); apply fields in more directions");
        return;
    }
    if (r->method == FLUXCAL_METHOD_EKF)
        text_out_str(out, ": the filter's uncertainty stays above 1 % of the field");
    text_out_format(out,
                    "); the readings cover %.0f %% of the sphere: turn the sensor through more "
                    "attitudes",
                    100.0 * r->coverage);
    if (r->method == FLUXCAL_METHOD_BATCH && r->determinable_model >= 0)
        text_out_format(out, ", or fit what they determine: the %s model",
                        fluxcal_model_name(r->determinable_model));
}

static void refuse_unit(text_out *out, const fluxcal_calibrate_result *r)
{
    const fluxcal_calibration *c = &r->calibration;
    double ratio = r->version >= 5 ? c->radius_ratio : 0.0;
    text_out_format(out,
                    "the readings are %.3g times the size of the field (%.6g nT) they are "
                    "fitted against (",
                    ratio, r->field_nT > 0.0 ? r->field_nT : c->field_nT);
    say_unit_for(out, ratio);
    text_out_str(out, "); give the readings' unit, or the field in nT");
}

static void refuse_model_mismatch(text_out *out, const fluxcal_calibrate_result *r)
{
    const fluxcal_calibration *c = &r->calibration;
    const fluxcal_model_score *s = NULL;
    size_t i;
    for (i = 0; r->version >= 5 && i < c->model_candidates; i++)
        if (c->model_selection[i].model == r->model &&
            c->model_selection[i].status == FLUXCAL_ERR_MODEL_MISMATCH)
            s = &c->model_selection[i];
    text_out_format(out, "the %s model holds ", fluxcal_model_name(r->model));
    if (s == NULL || s->held_parameter < 0) {
        text_out_str(out, "parameters at values the readings reject");
        return;
    }
    if (s->held_judged_by == s->model && s->held_parameter < 3) {
        text_out_format(out,
                        "%s at 0 nT, but the readings along %c lie beyond the field (a planar "
                        "turn cannot determine that offset): it is at least %.6g nT; ",
                        fluxcal_param_name(s->held_parameter), "xyz"[s->held_parameter],
                        s -> held_estimate);
        if (r->determinable_model >= 0)
            text_out_format(out, "fit the %s model, which these readings determine, or ",
                            fluxcal_model_name(r->determinable_model));
        text_out_str(out, "turn the sensor out of the plane as well");
        return;
    }
    {
        int p = s->held_parameter, angle = p >= 6;
        double to = angle ? 180.0 / 3.14159265358979323846 : 1.0;
        text_out_format(
            out,
            "%s at %g%s, but the %s model, which fits the readings better, puts it "
            "at %.6g +- %.2g%s: fit that model, or auto",
            fluxcal_param_name(p), p >= 3 && p < 6 ? 1.0 : 0.0,
            p < 3   ? " nT"
            : angle ? " deg"
                    : "",
            fluxcal_model_name(s->held_judged_by) ? fluxcal_model_name(s->held_judged_by) : "other",
            s->held_estimate * to, s->held_stddev * to,
            p < 3   ? " nT"
            : angle ? " deg"
                    : "");
    }
}

static void refuse_outliers(text_out *out, const fluxcal_calibrate_result *r)
{
    text_out_format(out, "%s: %zu of %zu", fluxcal_strerror(FLUXCAL_ERR_OUTLIERS), r->outliers,
                    r->samples);
    if (r->method == FLUXCAL_METHOD_VECTOR) {
        text_out_str(out, " lie beyond the residual level");
        return;
    }
    text_out_format(out,
                    " (%.0f %%) lie beyond that of the best fit, so no calibration describes the "
                    "recording as a whole (a disturbed site, a second sensor's readings, a field "
                    "that changed?); look at the recording, or fit them all, keeping outliers",
                    r->samples > 0 ? 100.0 * (double)r->outliers / (double)r->samples : 0.0);
}

/* Named by what each option is, not by any front end's spelling of it. */
static const char *const option_problems[] = {
    "",
    "the options' version is not one this library knows",
    "is not a finite number",
    "is negative",
    "the method is batch or ekf",
    "the model is full, diagonal, offsets, planar-x, planar-y, planar-z or auto",
    "the ekf method fits the full model only (or auto)",
    "the consistency limit must be above 1",
    "room for outliers was given without the list to write them into",
    "the field model is not one this library knows (IGRF)",
    "the field is given twice (a magnitude, a model or its vector in NED): give one",
    "|B| is given twice, a per-sample reference and a reference log: give one",
    "a reference log is interpolated to each reading's time: give the readings' times",
    "the readings' times serve a reference log or an attitude's lag: give one",
    "reference vectors and an attitude are two vector references: give one",
    "reference vectors make the vector calibration, which takes no field, reference log, "
    "reduced model or ekf method",
    "an attitude makes the attitude-aided vector calibration, which takes no reference log, "
    "reduced model or ekf method",
    "the field's vector in NED is the field an attitude sees: give the attitude too",
    "an attitude needs the field's vector in NED: give it, or a field model (IGRF)",
    "the field's 1-sigma (field_sigma) is the uncertainty of a constant field: give the field",
    "the ekf method needs the field: a constant, a model's or a per-sample reference (the "
    "online filter is not relative)",
    "a lag is the readings' behind an attitude: give the attitude",
    "a lag is taken over the readings' times: give them",
    "another sensor is its calibration and its raw readings: give both",
    "another sensor's field is the reference: it takes no field, other reference, reference "
    "log, attitude, reduced model or ekf method",
    "a gyro's rates turn the field over the readings' times: give them",
    "a gyro's kinematics are the reference: they take no other reference, reference log, "
    "attitude, other sensor, lag, reduced model or ekf method",
    "the attitude comes per reading or from a log, not both",
    "an attitude log is joined to the readings by their times: give them",
    "the other sensor's recording takes its calibration and the readings' times, and no raw "
    "readings of it beside"};

int fluxcal_calibrate_options_words(const fluxcal_calibrate_options *options, int with_reference,
                                    char *buffer, size_t size, size_t *needed)
{
    text_out out;
    const char *member;
    int problem = fluxcal_calibrate_options_problem(options, with_reference, &member);
    if (needed == NULL)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    text_out_init(&out, buffer, size);
    if (problem < 0 || (size_t)problem >= sizeof option_problems / sizeof option_problems[0])
        text_out_format(&out, "option problem %d", problem);
    else if (member != NULL)
        text_out_format(&out, "%s %s", member, option_problems[problem]);
    else
        text_out_str(&out, option_problems[problem]);
    return file_finish(&out, needed);
}

int fluxcal_calibrate_refusal(const fluxcal_calibrate_result *r, int status, char *buffer,
                              size_t size, size_t *needed)
{
    text_out out;
    if (r == NULL || needed == NULL || r->version < 4)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    text_out_init(&out, buffer, size);
    switch (status) {
    case FLUXCAL_ERR_TOO_FEW_SAMPLES:
        refuse_few(&out, r);
        break;
    case FLUXCAL_ERR_UNOBSERVABLE:
        refuse_unobservable(&out, r);
        break;
    case FLUXCAL_ERR_OUTLIERS:
        refuse_outliers(&out, r);
        break;
    case FLUXCAL_ERR_UNIT_MISMATCH:
        refuse_unit(&out, r);
        break;
    case FLUXCAL_ERR_MODEL_MISMATCH:
        refuse_model_mismatch(&out, r);
        break;
    case FLUXCAL_ERR_INVALID_ARGUMENT:
    case FLUXCAL_ERR_NONFINITE:
        if (r->version >= 6 && r->calibration.has_lag < 0) {
            text_out_str(&out, "the readings' times do not rise (or are not numbers) everywhere, "
                               "so no lag can be taken over them");
            break;
        }
        text_out_str(&out, fluxcal_strerror(status));
        break;
    case FLUXCAL_ERR_BAD_PARAMS:
        if (r->method == FLUXCAL_METHOD_VECTOR) {
            text_out_str(&out, "the readings are not a sensor of this model against the "
                               "reference: a mirror image of it (an axis wired reversed?) or "
                               "angles beyond 28.6 degrees");
            break;
        }
        /* fall through */
    default:
        text_out_str(&out, fluxcal_strerror(status));
        if (status == FLUXCAL_ERR_NO_FIELD)
            text_out_str(&out, " (the online filter is not relative)");
        break;
    }
    return file_finish(&out, needed);
}
