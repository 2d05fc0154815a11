/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The readings no calibration describes, found before the fit: an axis
 * stuck at its extreme (saturation), a temperature far from its
 * neighbours', and readings whose size says they are not in the unit the
 * field is (calibrate.h, options version 5). */
#include "calibrate_stages.h"

/* Readings exactly at an axis's extreme it takes to call that axis stuck:
 * never fewer than this, and never fewer than a share of the readings.
 * Real recordings (../shared/realdata, quantised MEMS included) have at
 * most four at an extreme; a clipped axis has a run at each side it clips. */
#define SATURATION_MIN 5
#define SATURATION_SHARE 0.005
/* ...and this many times as many as at the next value inward: a clipped
 * axis piles up at its limit what would have lain beyond, while a coarsely
 * quantised axis that is not clipped has its extreme level about as full
 * as the next (at most 1 + sqrt 2 times, for the arcsine spread of a turn). */
#define SATURATION_PILE_UP 4.0
/* A temperature is its neighbours' median give or take this many times
 * the recording's typical such departure, and never less than the floor. */
#define TEMPERATURE_NEIGHBOURS 4
#define TEMPERATURE_SPREADS 10.0
#define TEMPERATURE_FLOOR_C 2.0
/* The readings' size and the field may differ by this factor before the
 * unit is in doubt (a hard-iron offset of twice the field still passes). */
#define UNIT_FACTOR 3.0

/* Per axis, the value its readings stuck at (0 and no count when none). */
typedef struct stuck_axes {
    double high[3], low[3];
    int stuck_high[3], stuck_low[3];
} stuck_axes;

/* The extreme value seen so far on one side (sign +1 high, -1 low), the
 * next one inward, and how many readings hold each. */
typedef struct extreme {
    double value, inner;
    size_t at_value, at_inner;
} extreme;

static void extreme_add(extreme *e, double v, double sign)
{
    if (sign * v > sign * e->value) {
        e->inner = e->value;
        e->at_inner = e->at_value;
        e->value = v;
        e->at_value = 1;
    } else if (v == e->value) {
        e->at_value++;
    } else if (sign * v > sign * e->inner) {
        e->inner = v;
        e->at_inner = 1;
    } else if (v == e->inner) {
        e->at_inner++;
    }
}

static int piled_up(const extreme *e, double need)
{
    return (double)e->at_value >= need &&
           (double)e->at_value >= SATURATION_PILE_UP * (double)e->at_inner;
}

static void find_stuck_axes(size_t n, const double *raw, stuck_axes *s)
{
    extreme high[3], low[3];
    double need = fmax((double)SATURATION_MIN, SATURATION_SHARE * (double)n);
    size_t k;
    int a;
    for (a = 0; a < 3; a++) {
        high[a].value = high[a].inner = -HUGE_VAL;
        low[a].value = low[a].inner = HUGE_VAL;
        high[a].at_value = high[a].at_inner = low[a].at_value = low[a].at_inner = 0;
    }
    for (k = 0; k < n; k++)
        for (a = 0; a < 3; a++) {
            double v = raw[3 * k + a];
            /* a stale reading logged again repeats all three axes: that is
             * not an axis stuck while the others move (FLUXCAL_WARN_REPEATED) */
            if (!isfinite(v) ||
                (k > 0 && memcmp(raw + 3 * k, raw + 3 * k - 3, 3 * sizeof *raw) == 0))
                continue;
            extreme_add(&high[a], v, 1.0);
            extreme_add(&low[a], v, -1.0);
        }
    for (a = 0; a < 3; a++) {
        s->high[a] = high[a].value;
        s->low[a] = low[a].value;
        s->stuck_high[a] = piled_up(&high[a], need) && s->high[a] > s->low[a];
        s->stuck_low[a] = piled_up(&low[a], need) && s->high[a] > s->low[a];
    }
}

/* Which axes of reading k are stuck, as bits. */
static unsigned int stuck_bits(const stuck_axes *s, const double *r)
{
    unsigned int bits = 0;
    int a;
    for (a = 0; a < 3; a++)
        if ((s->stuck_high[a] && r[a] == s->high[a]) || (s->stuck_low[a] && r[a] == s->low[a]))
            bits |= 1u << a;
    return bits;
}

/* The median of m values (m <= 2 TEMPERATURE_NEIGHBOURS), sorted in place. */
static double small_median(double *v, size_t m)
{
    size_t i, j;
    for (i = 1; i < m; i++)
        for (j = i; j > 0 && v[j - 1] > v[j]; j--) {
            double t = v[j];
            v[j] = v[j - 1];
            v[j - 1] = t;
        }
    return m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
}

/* How far reading k's temperature lies from the median of its neighbours'. */
static double temperature_departure(size_t n, const double *t, size_t k)
{
    double around[2 * TEMPERATURE_NEIGHBOURS];
    size_t m = 0, i;
    for (i = k > TEMPERATURE_NEIGHBOURS ? k - TEMPERATURE_NEIGHBOURS : 0;
         i < n && i <= k + TEMPERATURE_NEIGHBOURS; i++)
        if (i != k)
            around[m++] = t[i];
    return m > 0 ? fabs(t[k] - small_median(around, m)) : 0.0;
}

/* The limit a temperature's departure may reach: the recording's median
 * departure (its noise and its quantisation) times TEMPERATURE_SPREADS. */
static double temperature_limit(size_t n, const double *t)
{
    fluxcal_median departures;
    size_t k;
    fluxcal_median_reset(&departures);
    for (k = 0; k < n; k++)
        fluxcal_median_add(&departures, temperature_departure(n, t, k));
    return fmax(TEMPERATURE_FLOOR_C, TEMPERATURE_SPREADS * fluxcal_median_value(&departures));
}

/* Gather the readings set aside's complement at the front of the workspace
 * region the log's readings use (calibrate_stages.h), keeping each one's
 * place among those given. The log's own copy is compacted in place. */
static void keep_only(calibrate_job *job, const unsigned char *aside)
{
    size_t given = job->given, k, kept = 0;
    double *raw = (double *)(void *)((char *)job->ws + FLUXCAL_ALIGN_UP(job->ws_size));
    double *reference = raw + 3 * given, *temperature = reference + given;
    size_t *index = (size_t *)(void *)(temperature + given);
    for (k = 0; k < job->n; k++) {
        if (aside[k])
            continue;
        memmove(raw + 3 * kept, job->raw + 3 * k, 3 * sizeof *raw);
        if (job->reference != NULL)
            reference[kept] = job->reference[k];
        if (job->temperature != NULL)
            temperature[kept] = job->temperature[k];
        index[kept] = job->kept_index != NULL ? job->kept_index[k] : k;
        kept++;
    }
    job->raw = raw;
    job->reference = job->reference != NULL ? reference : NULL;
    job->temperature = job->temperature != NULL ? temperature : NULL;
    job->kept_index = index;
    job->n = kept;
}

/* One flag per reading given, past the index (calibrate.c sizes it). */
static unsigned char *aside_flags(const calibrate_job *job)
{
    size_t given = job->given;
    double *raw = (double *)(void *)((char *)job->ws + FLUXCAL_ALIGN_UP(job->ws_size));
    return (unsigned char *)(void *)((size_t *)(void *)(raw + 5 * given) + given);
}

/* Saturated readings, counted per axis, flagged in aside unless kept. */
static size_t mark_saturated(const calibrate_job *job, unsigned char *aside, fluxcal_calibration *c)
{
    const fluxcal_calibrate_options *o = job->o;
    stuck_axes s;
    size_t k, count = 0;
    int a;
    c->screened_kept = o->keep_saturated != 0 || !job->room_to_set_aside;
    find_stuck_axes(job->n, job->raw, &s);
    for (k = 0; k < job->n; k++) {
        size_t place = job->kept_index != NULL ? job->kept_index[k] : k;
        unsigned int bits = stuck_bits(&s, job->raw + 3 * k);
        int flagged = o->over_range != NULL && o->over_range[place] != 0;
        if (bits == 0 && !flagged)
            continue;
        for (a = 0; a < 3; a++)
            if (bits & (1u << a)) {
                double v = job->raw[3 * k + a];
                c->saturated_axis[a]++;
                if (v == s.high[a])
                    c->saturation_high_nT[a] = v;
                else
                    c->saturation_low_nT[a] = v;
            }
        count++;
        if (!c->screened_kept)
            aside[k] = 1; /* (aside is NULL only when they are kept) */
    }
    c->saturated = count;
    return c->screened_kept ? 0 : count;
}

static size_t mark_temperature_outliers(const calibrate_job *job, unsigned char *aside,
                                        fluxcal_calibration *c)
{
    size_t k, count = 0;
    double limit;
    if (job->temperature == NULL || job->n < 3)
        return 0;
    limit = temperature_limit(job->n, job->temperature);
    for (k = 0; k < job->n; k++)
        if (temperature_departure(job->n, job->temperature, k) > limit) {
            count += aside == NULL || !aside[k];
            if (aside != NULL)
                aside[k] = 1;
        }
    c->temperature_outliers = count;
    return count;
}

/* The field the readings are fitted against: the constant or the
 * references' mean. */
static double field_of(const calibrate_job *job)
{
    double sum = 0.0;
    size_t k;
    if (job->reference == NULL)
        return job->o->field_nT;
    for (k = 0; k < job->n; k++)
        sum += job->reference[k];
    return job->n > 0 ? sum / (double)job->n : 0.0;
}

int stage_screen(calibrate_job *job, fluxcal_calibrate_result *r)
{
    fluxcal_calibration *c = &r->calibration;
    size_t set_aside;
    double ratio;
    unsigned char *aside;
    /* the workspace's part holds no reference vectors: with them, what is
     * found is kept (and said) */
    if (job->vectors != NULL)
        job->room_to_set_aside = 0;
    aside = job->room_to_set_aside ? aside_flags(job) : NULL;
    if (aside != NULL)
        memset(aside, 0, job->n);
    set_aside = mark_saturated(job, aside, c);
    if (c->saturated > 0)
        r->warnings |= FLUXCAL_WARN_SATURATED;
    set_aside += mark_temperature_outliers(job, aside, c);
    if (c->temperature_outliers > 0)
        r->warnings |= FLUXCAL_WARN_TEMPERATURE_OUTLIERS;
    if (set_aside > 0 && aside != NULL)
        keep_only(job, aside);
    /* kept or set aside, said only of what was found */
    if (c->saturated == 0 && c->temperature_outliers == 0)
        c->screened_kept = 0;
    r->samples = job->n;
    if (job->n < FLUXCAL_FIT_MIN_SAMPLES)
        return FLUXCAL_ERR_TOO_FEW_SAMPLES;
    if (job->vectors != NULL)
        return FLUXCAL_OK;
    r->field_nT = field_of(job);
    ratio = calibrate_radius_ratio(job->n, job->raw, r->field_nT);
    c->radius_ratio = ratio;
    if (ratio > 0.0 && (ratio > UNIT_FACTOR || ratio < 1.0 / UNIT_FACTOR)) {
        if (job->o->unit_name == NULL && !(job->o->unit_nT > 0.0 && job->o->unit_nT != 1.0))
            return FLUXCAL_ERR_UNIT_MISMATCH;
        r->warnings |= FLUXCAL_WARN_UNIT_MISMATCH;
    }
    return FLUXCAL_OK;
}
