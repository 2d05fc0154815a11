/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Model selection by evidence (issue 23, docs/models.md): over 200 seeds of
 * each coverage (planar with a wobble, a narrow cone, a hemisphere, the
 * full sphere), half with Table 1's sensor and half with offsets only, how
 * often --model auto picks the model with the lowest held-out modulus
 * error among those the comparison accepted, and how far its held-out
 * error is from that best one's. The held-out readings are fresh ones of
 * the same coverage, so a reduced model is judged where it is meant to
 * work.
 *   bench_models [SEEDS]   (default 200) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/fluxcal.h>

enum { N = 400, COVERAGES = 4 };
static const char *const coverage_names[COVERAGES] = {"planar+wobble", "cone 30 deg", "hemisphere",
                                                      "full sphere"};

/* A uniform double in [0, 1) from a 64-bit LCG (seeded per run). */
static double uniform(unsigned long long *state)
{
    *state = *state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(*state >> 11) * 0x1p-53;
}

static double gaussian(unsigned long long *state)
{
    double u = uniform(state) + 1e-300, v = uniform(state);
    return sqrt(-2.0 * log(u)) * cos(2.0 * 3.14159265358979 * v);
}

/* n readings of the sensor in attitudes of the coverage, 1 nT noise. */
static void readings(int coverage, const fluxcal_params *sensor, unsigned long long *rng, size_t n,
                     double *raw)
{
    size_t k;
    for (k = 0; k < n; k++) {
        double b[3], th, ph = 2.0 * 3.14159265358979 * uniform(rng);
        int i;
        if (coverage == 0) { /* turned about z, wobbling 10 degrees */
            double tilt = 10.0 * 3.14159265358979 / 180.0 * (2.0 * uniform(rng) - 1.0);
            th = 60.0 * 3.14159265358979 / 180.0 + tilt;
        } else if (coverage == 1) {
            th = acos(1.0 - uniform(rng) * (1.0 - cos(30.0 * 3.14159265358979 / 180.0)));
        } else if (coverage == 2) {
            th = acos(1.0 - uniform(rng));
        } else {
            th = acos(1.0 - 2.0 * uniform(rng));
        }
        b[0] = 50000.0 * sin(th) * cos(ph);
        b[1] = 50000.0 * sin(th) * sin(ph);
        b[2] = 50000.0 * cos(th);
        for (i = 0; i < 3; i++)
            b[i] += gaussian(rng);
        fluxcal_forward(sensor, b, raw + 3 * k);
    }
}

static double held_out_rms(const fluxcal_params *p, size_t n, const double *raw)
{
    double *u = malloc(3 * n * sizeof *u), sum = 0.0;
    size_t k;
    fluxcal_correct_n(p, n, raw, u);
    for (k = 0; k < n; k++) {
        double e =
            sqrt(u[3 * k] * u[3 * k] + u[3 * k + 1] * u[3 * k + 1] + u[3 * k + 2] * u[3 * k + 2]) -
            50000.0;
        sum += e * e;
    }
    free(u);
    return sqrt(sum / (double)n);
}

static int fit_model(int model, const double *raw, fluxcal_calibrate_result *r, void *ws,
                     size_t size)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    o.model = model;
    fluxcal_calibrate_result_init(r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    return fluxcal_calibrate(&o, N, raw, NULL, ws, size, r);
}

int main(int argc, char **argv)
{
    int seeds = argc > 1 ? atoi(argv[1]) : 200, coverage;
    double *train = malloc(3 * N * sizeof *train), *test = malloc(3 * N * sizeof *test);
    fluxcal_calibrate_options o;
    size_t size;
    void *ws;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    size = fluxcal_calibrate_workspace_size_for(&o, N);
    ws = malloc(size);
    if (train == NULL || test == NULL || ws == NULL || seeds < 1)
        return 1;
    printf("%-14s %6s %8s %9s %8s %12s %14s\n", "coverage", "seeds", "accepted", "best pick",
           "lowest", "worst ratio", "median ratio");
    for (coverage = 0; coverage < COVERAGES; coverage++) {
        int seed, accepted = 0, best_pick = 0, lowest = 0;
        double worst = 1.0, *ratios = malloc((size_t)seeds * sizeof *ratios);
        for (seed = 0; seed < seeds; seed++) {
            unsigned long long rng = 0x9E3779B97F4A7C15ULL * (unsigned long long)(seed + 1) +
                                     (unsigned long long)coverage;
            fluxcal_params sensor;
            fluxcal_calibrate_result r, each;
            double best = HUGE_VAL, mine;
            size_t i;
            fluxcal_params_paper_table1(&sensor);
            if (seed % 2) { /* offsets only */
                memset(sensor.nonorth_rad, 0, sizeof sensor.nonorth_rad);
                sensor.scale[0] = sensor.scale[1] = sensor.scale[2] = 1.0;
            }
            readings(coverage, &sensor, &rng, N, train);
            readings(coverage, &sensor, &rng, N, test);
            if (fit_model(FLUXCAL_MODEL_AUTO, train, &r, ws, size) != FLUXCAL_OK)
                continue;
            accepted++;
            mine = held_out_rms(&r.params, N, test);
            for (i = 0; i < r.calibration.model_candidates; i++) {
                const fluxcal_model_score *s = &r.calibration.model_selection[i];
                if (s->status != FLUXCAL_OK ||
                    fit_model(s->model, train, &each, ws, size) != FLUXCAL_OK)
                    continue;
                best = fmin(best, held_out_rms(&each.params, N, test));
            }
            /* "the best": within 2 % of the lowest held-out error (noise
             * alone moves it that much between candidates that fit alike) */
            best_pick += mine <= 1.02 * best;
            lowest += mine <= best * (1.0 + 1e-12);
            ratios[accepted - 1] = mine / best;
            worst = fmax(worst, mine / best);
        }
        {
            int a, b;
            for (a = 1; a < accepted; a++)
                for (b = a; b > 0 && ratios[b - 1] > ratios[b]; b--) {
                    double t = ratios[b];
                    ratios[b] = ratios[b - 1];
                    ratios[b - 1] = t;
                }
        }
        printf("%-14s %6d %8d %8.1f%% %7.1f%% %12.3f %14.3f\n", coverage_names[coverage], seeds,
               accepted, accepted ? 100.0 * best_pick / accepted : 0.0,
               accepted ? 100.0 * lowest / accepted : 0.0, worst,
               accepted ? ratios[accepted / 2] : 0.0);
        free(ratios);
    }
    free(train);
    free(test);
    free(ws);
    return 0;
}
