/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "scenario.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

static uint64_t mix(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* The seed is mixed before it starts the sequence: a state of seed times
 * the step would make seed s + 1's draws seed s's shifted by one, and runs
 * of consecutive seeds nearly the same data. */
void scenario_rng_seed(scenario_rng *rng, uint64_t seed)
{
    rng->state = mix(seed + 0x1234567ull);
}

static uint64_t next(scenario_rng *rng)
{
    return mix(rng->state += 0x9E3779B97F4A7C15ull);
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

void log_scenario_survey(log_scenario *s)
{
    memset(s, 0, sizeof *s);
    s->n = 3000;
    s->rate_hz = 10.0;
    s->log_hz = 1.0;
    s->offset_s = 2.5;
    s->field_nT = 50000.0;
    s->amplitude_nT = 20.0;
    s->period_s = 300.0;
    s->noise_nT = 1.0;
    s->log_noise_nT = 0.05;
    s->gap_from_s = 100.0;
    s->gap_to_s = 110.0;
    fluxcal_params_paper_table1(&s->truth);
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

const double scenario_mount_deg[3] = {2.0, -1.0, 30.0};

void scenario_rotation(const double rpy[3], double r[9])
{
    double cr = cos(rpy[0]), sr = sin(rpy[0]), cp = cos(rpy[1]), sp = sin(rpy[1]);
    double cy = cos(rpy[2]), sy = sin(rpy[2]);
    r[0] = cy * cp;
    r[1] = cy * sp * sr - sy * cr;
    r[2] = cy * sp * cr + sy * sr;
    r[3] = sy * cp;
    r[4] = sy * sp * sr + cy * cr;
    r[5] = sy * sp * cr - cy * sr;
    r[6] = -sp;
    r[7] = cp * sr;
    r[8] = cp * cr;
}

/* n applied fields of 20 to 80 uT in uniform directions and the readings of
 * the sensor mounted at mount_deg, noise per axis. */
void scenario_coil(size_t n, uint64_t seed, double noise, double *raw, double *ref)
{
    fluxcal_params truth;
    scenario_rng rng;
    double rpy[3], r[9];
    size_t k;
    int i, j;
    fluxcal_params_paper_table1(&truth);
    for (i = 0; i < 3; i++)
        rpy[i] = scenario_mount_deg[i] * PI / 180.0;
    scenario_rotation(rpy, r);
    scenario_rng_seed(&rng, seed);
    for (k = 0; k < n; k++) {
        double d[3], b[3], magnitude = 20000.0 + 60000.0 * scenario_uniform(&rng);
        scenario_direction(&rng, d);
        for (i = 0; i < 3; i++)
            ref[3 * k + i] = magnitude * d[i];
        for (i = 0; i < 3; i++) {
            b[i] = noise * scenario_gaussian(&rng);
            for (j = 0; j < 3; j++)
                b[i] += r[3 * i + j] * ref[3 * k + j];
        }
        fluxcal_forward(&truth, b, raw + 3 * k);
    }
}

/* a x = b for a 4 x 4 system, by Gaussian elimination with partial pivoting. */
static void solve4(const double *a_in, const double *b_in, double *x)
{
    double a[16], b[4];
    int i, j, k;
    memcpy(a, a_in, sizeof a);
    memcpy(b, b_in, sizeof b);
    for (k = 0; k < 4; k++) {
        int p = k;
        for (i = k + 1; i < 4; i++)
            if (fabs(a[4 * i + k]) > fabs(a[4 * p + k]))
                p = i;
        for (j = 0; j < 4; j++) {
            double t = a[4 * k + j];
            a[4 * k + j] = a[4 * p + j];
            a[4 * p + j] = t;
        }
        {
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        for (i = k + 1; i < 4; i++) {
            double f = a[4 * i + k] / a[4 * k + k];
            for (j = k; j < 4; j++)
                a[4 * i + j] -= f * a[4 * k + j];
            b[i] -= f * b[k];
        }
    }
    for (i = 3; i >= 0; i--) {
        double s = b[i];
        for (j = i + 1; j < 4; j++)
            s -= a[4 * i + j] * x[j];
        x[i] = s / a[4 * i + i];
    }
}

/* The plain linear least-squares fit B2 = M B_ref + c, as a peer would
 * write it; its held-out error: |M^-1 (B2 - c) - B_ref|. */
double scenario_linear_vector_error(size_t n, const double *raw, const double *ref, size_t m,
                                    const double *test_raw, const double *test_ref)
{
    double a[16] = {0}, rhs[3][4] = {{0}}, sol[3][4], inv[9], sum = 0.0, det;
    size_t k;
    int i, j;
    for (k = 0; k < n; k++) {
        double g[4] = {ref[3 * k], ref[3 * k + 1], ref[3 * k + 2], 1.0};
        for (i = 0; i < 4; i++) {
            for (j = 0; j < 4; j++)
                a[4 * i + j] += g[i] * g[j];
            for (j = 0; j < 3; j++)
                rhs[j][i] += raw[3 * k + j] * g[i];
        }
    }
    for (j = 0; j < 3; j++)
        solve4(a, rhs[j], sol[j]);
    det = sol[0][0] * (sol[1][1] * sol[2][2] - sol[1][2] * sol[2][1]) -
          sol[0][1] * (sol[1][0] * sol[2][2] - sol[1][2] * sol[2][0]) +
          sol[0][2] * (sol[1][0] * sol[2][1] - sol[1][1] * sol[2][0]);
    inv[0] = (sol[1][1] * sol[2][2] - sol[1][2] * sol[2][1]) / det;
    inv[1] = (sol[0][2] * sol[2][1] - sol[0][1] * sol[2][2]) / det;
    inv[2] = (sol[0][1] * sol[1][2] - sol[0][2] * sol[1][1]) / det;
    inv[3] = (sol[1][2] * sol[2][0] - sol[1][0] * sol[2][2]) / det;
    inv[4] = (sol[0][0] * sol[2][2] - sol[0][2] * sol[2][0]) / det;
    inv[5] = (sol[0][2] * sol[1][0] - sol[0][0] * sol[1][2]) / det;
    inv[6] = (sol[1][0] * sol[2][1] - sol[1][1] * sol[2][0]) / det;
    inv[7] = (sol[0][1] * sol[2][0] - sol[0][0] * sol[2][1]) / det;
    inv[8] = (sol[0][0] * sol[1][1] - sol[0][1] * sol[1][0]) / det;
    for (k = 0; k < m; k++) {
        double d[3], e = 0.0;
        for (i = 0; i < 3; i++)
            d[i] = test_raw[3 * k + i] - sol[i][3];
        for (i = 0; i < 3; i++) {
            double v = inv[3 * i] * d[0] + inv[3 * i + 1] * d[1] + inv[3 * i + 2] * d[2];
            e += (v - test_ref[3 * k + i]) * (v - test_ref[3 * k + i]);
        }
        sum += e;
    }
    return sum / (double)m;
}

void scenario_thermal_truth(fluxcal_thermal_params *truth)
{
    static const double bias_tempco[3] = {1.0, -0.6, 0.8}, scale_tempco[3] = {2e-5, -1e-5, 3e-5};
    memset(truth, 0, sizeof *truth);
    fluxcal_params_paper_table1(&truth->at_t0);
    truth->t0_C = 25.0;
    memcpy(truth->bias_tempco_nT_per_K, bias_tempco, sizeof bias_tempco);
    memcpy(truth->scale_tempco_per_K, scale_tempco, sizeof scale_tempco);
}

void scenario_thermal_sweep(size_t n, uint64_t seed, double t_lo, double t_hi, double *raw,
                            double *t)
{
    fluxcal_thermal_params truth;
    scenario_rng rng;
    size_t k;
    int i;
    scenario_thermal_truth(&truth);
    scenario_rng_seed(&rng, seed);
    for (k = 0; k < n; k++) {
        double d[3], b[3], phase = 2.0 * (double)k / (double)n;
        fluxcal_params at;
        t[k] = t_lo + (t_hi - t_lo) * (phase < 1.0 ? phase : 2.0 - phase);
        scenario_direction(&rng, d);
        for (i = 0; i < 3; i++)
            b[i] = 50000.0 * d[i] + scenario_gaussian(&rng);
        fluxcal_thermal_at(&truth, t[k], &at);
        fluxcal_forward(&at, b, raw + 3 * k);
    }
}

int scenario_flight(const fluxcal_sim_options *options, const fluxcal_sim_columns *columns)
{
    size_t size = fluxcal_sim_workspace_size(), got = 0;
    void *ws = malloc(size);
    fluxcal_sim *sim;
    int ok;
    if (ws == NULL)
        return -1;
    ok = fluxcal_sim_init(ws, size, options, &sim) == FLUXCAL_OK &&
         fluxcal_sim_read_columns(sim, options->count, columns, &got) == FLUXCAL_OK &&
         got == options->count;
    free(ws);
    return ok ? 0 : -1;
}
