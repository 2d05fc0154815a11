/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Another magnetometer's recording on its own clock: its raw readings at
 * each of this sensor's times, cubic between its own (the field turns as
 * the vehicle does, and a straight line between two readings cuts the
 * turn's corner: 6 nT at 0.3 rad/s and 10 Hz), then corrected by its
 * calibration: the vector reference of calibrate.h's against. */
#include "calibrate_stages.h"

size_t calibrate_against_log_space_per_reading(void)
{
    /* raw (3), the other's raw (3), temperature, beyond the part's 5 and index */
    return 5 * sizeof(double);
}

/* The recording checked: finite, times rising. */
static int check_recording(const fluxcal_calibrate_options *o)
{
    size_t k;
    if (o->against_log_t_s == NULL || o->against_log_raw_nT == NULL || o->against_log_count < 2)
        return FLUXCAL_ERR_INVALID_ARGUMENT;
    if (!fluxcal_all_finite(o->against_log_t_s, o->against_log_count) ||
        !fluxcal_all_finite(o->against_log_raw_nT, 3 * o->against_log_count))
        return FLUXCAL_ERR_NONFINITE;
    for (k = 1; k < o->against_log_count; k++)
        if (!(o->against_log_t_s[k] > o->against_log_t_s[k - 1]))
            return FLUXCAL_ERR_INVALID_ARGUMENT;
    return FLUXCAL_OK;
}

/* The recording's raw reading at x (its clock): a cubic Hermite between
 * entries i and i + 1 with tangents from their neighbours (one-sided at the
 * ends); 0, or -1 when x is outside it or its interval is a gap. */
static int raw_at(const fluxcal_calibrate_options *o, double x, double out[3])
{
    const double *t = o->against_log_t_s, *v = o->against_log_raw_nT;
    size_t n = o->against_log_count, i, lo, hi;
    double h, s, h00, h10, h01, h11;
    int a;
    if (!(x >= t[0] && x <= t[n - 1]))
        return -1;
    i = fluxcal_entry_before(t, n, x);
    if (i + 1 >= n)
        i = n - 2;
    h = t[i + 1] - t[i];
    if (h > o->against_log_max_gap_s)
        return -1;
    s = (x - t[i]) / h;
    h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s);
    h10 = s * (1.0 - s) * (1.0 - s);
    h01 = s * s * (3.0 - 2.0 * s);
    h11 = s * s * (s - 1.0);
    lo = i > 0 ? i - 1 : i;
    hi = i + 2 < n ? i + 2 : i + 1;
    for (a = 0; a < 3; a++) {
        double m0 = (v[3 * (i + 1) + a] - v[3 * lo + a]) / (t[i + 1] - t[lo]);
        double m1 = (v[3 * hi + a] - v[3 * i + a]) / (t[hi] - t[i]);
        out[a] = h00 * v[3 * i + a] + h10 * h * m0 + h01 * v[3 * (i + 1) + a] + h11 * h * m1;
    }
    return 0;
}

int calibrate_against_log(calibrate_job *job, double *refs, fluxcal_calibrate_result *r)
{
    const fluxcal_calibrate_options *o = job->o;
    fluxcal_reference_log *log = &r->calibration.against_log;
    size_t given = job->given, k, kept = 0;
    double *raw = refs + 3 * given, *other = raw + 3 * given, *temperature = other + 3 * given;
    size_t *index = (size_t *)(void *)(temperature + given);
    int thermal = fluxcal_calibration_needs_temperature(o->against), rc = check_recording(o);
    log->used = 1;
    fluxcal_copy_name(log->file, sizeof log->file, o->against_log_name);
    log->entries = o->against_log_count;
    log->offset_s = o->against_log_offset_s;
    log->max_gap_s = o->against_log_max_gap_s;
    log->first_s = o->times_s[0];
    log->last_s = o->times_s[given > 0 ? given - 1 : 0];
    log->log_first_s = o->against_log_t_s[0] + o->against_log_offset_s;
    log->log_last_s = o->against_log_t_s[o->against_log_count - 1] + o->against_log_offset_s;
    if (rc != FLUXCAL_OK)
        return rc;
    if (thermal && job->temperature == NULL)
        return FLUXCAL_ERR_MISSING_COLUMN;
    for (k = 0; k < given; k++) {
        if (!isfinite(o->times_s[k]))
            return FLUXCAL_ERR_NONFINITE;
        if (raw_at(o, o->times_s[k] - o->against_log_offset_s, other + 3 * kept) != 0)
            continue;
        memcpy(raw + 3 * kept, job->raw + 3 * k, 3 * sizeof *raw);
        if (job->temperature != NULL)
            temperature[kept] = job->temperature[k];
        index[kept] = k;
        kept++;
    }
    log->dropped = given - kept;
    if (log->dropped > 0)
        r->warnings |= FLUXCAL_WARN_SENSOR_GAPS;
    rc = fluxcal_calibration_correct_n(o->against, kept, other, thermal ? temperature : NULL, refs);
    if (rc != FLUXCAL_OK)
        return rc;
    job->raw = raw;
    job->n = kept;
    job->kept_index = index;
    job->temperature = job->temperature != NULL ? temperature : NULL;
    job->vectors = refs;
    job->against_raw = other;
    r->samples = kept;
    return kept < FLUXCAL_FIT_MIN_SAMPLES ? FLUXCAL_ERR_TOO_FEW_SAMPLES : FLUXCAL_OK;
}
