/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "scenario.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

void scenario_rng_seed(scenario_rng *rng, uint64_t seed)
{
    rng->state = seed * 0x9E3779B97F4A7C15ull + 0x1234567ull;
}

static uint64_t next(scenario_rng *rng)
{
    uint64_t z = (rng->state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double scenario_uniform(scenario_rng *rng)
{
    return (double)(next(rng) >> 11) * (1.0 / 9007199254740992.0);
}

double scenario_gaussian(scenario_rng *rng)
{
    double u = 1.0 - scenario_uniform(rng), v = scenario_uniform(rng);
    return sqrt(-2.0 * log(u)) * cos(2.0 * PI * v);
}

void scenario_direction(scenario_rng *rng, double d[3])
{
    double z = 2.0 * scenario_uniform(rng) - 1.0, phi = 2.0 * PI * scenario_uniform(rng);
    double r = sqrt(1.0 - z * z);
    d[0] = r * cos(phi);
    d[1] = r * sin(phi);
    d[2] = z;
}

void scenario_random_truth(scenario_rng *rng, double max_offset_nT, double max_scale_error,
                           double max_angle_rad, fluxcal_params *truth)
{
    double d[3], magnitude;
    int i;
    scenario_direction(rng, d);
    magnitude = max_offset_nT * scenario_uniform(rng);
    for (i = 0; i < 3; i++) {
        truth->bias_nT[i] = magnitude * d[i];
        truth->scale[i] = 1.0 + max_scale_error * (2.0 * scenario_uniform(rng) - 1.0);
        truth->nonorth_rad[i] = max_angle_rad * (2.0 * scenario_uniform(rng) - 1.0);
    }
}

static void normalise(double d[3])
{
    double r = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    d[0] /= r;
    d[1] /= r;
    d[2] /= r;
}

/* The direction of sample k. A hand turns the sensor with some momentum:
 * the angular velocity is itself a slow random walk, scaled so that the run
 * wanders over the whole sphere. */
static void direction_at(const scenario *s, scenario_rng *rng, size_t k, double d[3],
                         double velocity[3])
{
    size_t i;
    if (s->order == SCENARIO_RANDOM) {
        scenario_direction(rng, d);
    } else if (s->order == SCENARIO_WALK) {
        double step = 6.0 / sqrt((double)s->n), dot;
        if (k == 0) {
            scenario_direction(rng, d);
            memset(velocity, 0, 3 * sizeof *velocity);
            return;
        }
        for (i = 0; i < 3; i++)
            velocity[i] = 0.9 * velocity[i] + 0.3 * step * scenario_gaussian(rng);
        dot = velocity[0] * d[0] + velocity[1] * d[1] + velocity[2] * d[2];
        for (i = 0; i < 3; i++) {
            velocity[i] -= dot * d[i];
            d[i] += velocity[i];
        }
        normalise(d);
    } else {
        size_t rows = (size_t)floor(sqrt((double)s->n / 2.0) + 0.5), cols, row, col;
        double elevation, azimuth;
        if (rows < 2)
            rows = 2;
        cols = (s->n + rows - 1) / rows;
        row = k / cols;
        col = k % cols;
        elevation = -80.0 + 160.0 * (double)row / (double)(rows - 1);
        azimuth = 360.0 * (double)col / (double)cols;
        d[0] = cos(elevation * PI / 180.0) * cos(azimuth * PI / 180.0);
        d[1] = cos(elevation * PI / 180.0) * sin(azimuth * PI / 180.0);
        d[2] = sin(elevation * PI / 180.0);
    }
}

int scenario_make(const scenario *s, scenario_rng *rng, scenario_run *run)
{
    double d[3] = {0.0, 0.0, 1.0}, velocity[3] = {0.0, 0.0, 0.0};
    size_t k;
    int i;
    run->n = s->n;
    run->raw = malloc(3 * s->n * sizeof(double));
    run->reference = malloc(s->n * sizeof(double));
    run->field = malloc(3 * s->n * sizeof(double));
    if (run->raw == NULL || run->reference == NULL || run->field == NULL) {
        scenario_run_free(run);
        return -1;
    }
    for (k = 0; k < s->n; k++) {
        double magnitude =
            s->field_nT + (s->n > 1 ? s->drift_nT * (double)k / (double)(s->n - 1) : 0.0);
        double noisy[3];
        direction_at(s, rng, k, d, velocity);
        for (i = 0; i < 3; i++) {
            run->field[3 * k + i] = magnitude * d[i];
            noisy[i] = run->field[3 * k + i] + s->noise_nT * scenario_gaussian(rng);
        }
        fluxcal_forward(&s->truth, noisy, run->raw + 3 * k);
        run->reference[k] = magnitude + s->reference_noise_nT * scenario_gaussian(rng);
    }
    return 0;
}

void scenario_run_free(scenario_run *run)
{
    free(run->raw);
    free(run->reference);
    free(run->field);
    run->raw = run->reference = run->field = NULL;
}

static double log_field(const log_scenario *s, double t)
{
    return s->field_nT + s->amplitude_nT * sin(2.0 * PI * t / s->period_s);
}

int log_scenario_make(const log_scenario *s, scenario_rng *rng, log_run *run)
{
    double duration = (double)s->n / s->rate_hz;
    size_t k, entries = (size_t)ceil((duration + 2.0 * fabs(s->offset_s) + 2.0) * s->log_hz) + 2;
    int i;
    memset(run, 0, sizeof *run);
    run->t = malloc(s->n * sizeof(double));
    run->raw = malloc(3 * s->n * sizeof(double));
    run->field_nT = malloc(s->n * sizeof(double));
    run->log_t = malloc(entries * sizeof(double));
    run->log_nT = malloc(entries * sizeof(double));
    if (!run->t || !run->raw || !run->field_nT || !run->log_t || !run->log_nT) {
        log_run_free(run);
        return -1;
    }
    run->n = s->n;
    for (k = 0; k < s->n; k++) {
        double d[3], noisy[3];
        run->t[k] = (double)k / s->rate_hz;
        run->field_nT[k] = log_field(s, run->t[k]);
        scenario_direction(rng, d);
        for (i = 0; i < 3; i++)
            noisy[i] = run->field_nT[k] * d[i] + s->noise_nT * scenario_gaussian(rng);
        fluxcal_forward(&s->truth, noisy, run->raw + 3 * k);
    }
    /* from a second before the first reading to a second after the last,
     * on the log's clock, at a phase of its own */
    for (k = 0; k < entries; k++) {
        double t_log = -1.0 - fabs(s->offset_s) + 0.37 / s->log_hz + (double)k / s->log_hz;
        double t = t_log + s->offset_s;
        if (t > s->gap_from_s && t < s->gap_to_s)
            continue;
        run->log_t[run->m] = t_log;
        run->log_nT[run->m] = log_field(s, t) + s->log_noise_nT * scenario_gaussian(rng);
        run->m++;
    }
    return 0;
}

void log_run_free(log_run *run)
{
    free(run->t);
    free(run->raw);
    free(run->field_nT);
    free(run->log_t);
    free(run->log_nT);
    memset(run, 0, sizeof *run);
}

double scenario_field_error(const fluxcal_params *truth, const fluxcal_params *params,
                            double field_nT)
{
    /* a fixed Fibonacci lattice: the same directions for every call */
    enum { DIRECTIONS = 200 };
    double sum = 0.0;
    int k, i;
    for (k = 0; k < DIRECTIONS; k++) {
        double z = 1.0 - (2.0 * k + 1.0) / DIRECTIONS, r = sqrt(1.0 - z * z);
        double phi = k * PI * (3.0 - sqrt(5.0)), b[3], raw[3], u[3];
        b[0] = field_nT * r * cos(phi);
        b[1] = field_nT * r * sin(phi);
        b[2] = field_nT * z;
        fluxcal_forward(truth, b, raw);
        fluxcal_correct(params, raw, u);
        for (i = 0; i < 3; i++)
            sum += (u[i] - b[i]) * (u[i] - b[i]);
    }
    return sqrt(sum / DIRECTIONS);
}

/* Add the reading of field disturbance d to raw (the sensor sees B + d). */
static void disturb(const fluxcal_params *truth, const double d[3], double raw[3])
{
    double zero[3] = {0.0, 0.0, 0.0}, at_zero[3], at_d[3];
    int i;
    fluxcal_forward(truth, zero, at_zero);
    fluxcal_forward(truth, d, at_d);
    for (i = 0; i < 3; i++)
        raw[i] += at_d[i] - at_zero[i];
}

void scenario_contaminate(int kind, const fluxcal_params *truth, double noise, scenario_rng *rng,
                          size_t n, double *raw, unsigned char *touched)
{
    double d[3];
    size_t k, start;
    if (kind == SCENARIO_SPIKES) {
        for (k = 0; k < n / 50; k++) {
            size_t at = (size_t)(scenario_uniform(rng) * (double)n);
            int axis = (int)(scenario_uniform(rng) * 3.0);
            double size = 2000.0 + 18000.0 * scenario_uniform(rng);
            raw[3 * at + axis] += scenario_uniform(rng) < 0.5 ? -size : size;
            touched[at] = 1;
        }
    } else if (kind == SCENARIO_BURST) {
        scenario_direction(rng, d);
        start = (size_t)(scenario_uniform(rng) * (double)(n - 20));
        for (k = 0; k < 3; k++)
            d[k] *= 300.0;
        for (k = start; k < start + 20; k++) {
            disturb(truth, d, raw + 3 * k);
            touched[k] = 1;
        }
    } else if (kind == SCENARIO_PASSING) {
        double direction[3], centre = 50.0 + scenario_uniform(rng) * (double)(n - 100);
        int i;
        scenario_direction(rng, direction);
        for (k = 0; k < n; k++) {
            double t = ((double)k - centre) / 15.0, size = 300.0 * exp(-t * t);
            for (i = 0; i < 3; i++)
                d[i] = size * direction[i];
            disturb(truth, d, raw + 3 * k);
            touched[k] = size > 0.1 * noise;
        }
    }
}
