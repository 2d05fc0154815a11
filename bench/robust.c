/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Outliers and disturbances, through fluxcal_calibrate(): contamination is
 * injected into simulated readings, which are calibrated by the default
 * (robust) batch fit, by the batch fit that keeps every reading
 * (--keep-outliers) and by the online filter. The figure is the ratio of
 * calibration errors (RMS over seeds of the corrected field's vector error)
 * of an estimator on the contaminated readings to the same estimator on the
 * clean samples: the readings the contamination did not touch (by more than
 * a tenth of the noise), without their contamination. 1 means it did no
 * harm beyond taking those readings away. The clean rows give the robust fit's
 * efficiency (its error over the keep-everything fit's on clean readings)
 * and the share of clean runs that set any reading aside.
 * Usage: bench_robust [SEEDS] (default 200). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include <fluxcal/fluxcal.h>

#include "scenario.h"

typedef struct robust_row {
    const char *name;
    size_t n;
    int order;
    double noise_nT;
    int contamination;
} robust_row;

static const robust_row rows[] = {
    {"clean, paper (80 random, 1 nT)", 80, SCENARIO_RANDOM, 1.0, SCENARIO_CLEAN},
    {"clean, 400 random, 5 nT", 400, SCENARIO_RANDOM, 5.0, SCENARIO_CLEAN},
    {"clean, 800 hand-turned, 20 nT", 800, SCENARIO_WALK, 20.0, SCENARIO_CLEAN},
    {"2 % spikes of 2-20 uT (400 random, 1 nT)", 400, SCENARIO_RANDOM, 1.0, SCENARIO_SPIKES},
    {"2 % spikes of 2-20 uT (400 hand-turned, 1 nT)", 400, SCENARIO_WALK, 1.0, SCENARIO_SPIKES},
    {"20-reading burst of 300 nT (400 hand-turned, 1 nT)", 400, SCENARIO_WALK, 1.0, SCENARIO_BURST},
    {"passing 300 nT disturbance (400 hand-turned, 1 nT)", 400, SCENARIO_WALK, 1.0,
     SCENARIO_PASSING},
};

enum { ROBUST = 0, KEEP = 1, FILTER = 2, ESTIMATORS = 3 };

typedef struct tally {
    double clean_sq, dirty_sq;
    size_t runs, refused, flagged, outliers;
} tally;

static int run_estimator(int which, size_t n, const double *raw, void *ws, size_t ws_size,
                         fluxcal_calibrate_result *r)
{
    fluxcal_calibrate_options o;
    fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
    o.field_nT = 50000.0;
    o.method = which == FILTER ? FLUXCAL_METHOD_EKF : FLUXCAL_METHOD_BATCH;
    o.keep_outliers = which == KEEP;
    fluxcal_calibrate_result_init(r, FLUXCAL_CALIBRATE_RESULT_VERSION);
    return fluxcal_calibrate(&o, n, raw, NULL, ws, ws_size, r);
}

int main(int argc, char **argv)
{
    size_t seeds = argc > 1 ? strtoul(argv[1], NULL, 10) : 200, row, seed;
    size_t ws_size = fluxcal_calibrate_workspace_size();
    void *ws = malloc(ws_size);
    if (ws == NULL || seeds == 0)
        return 2;
    printf("%zu seeds per row; error ratios contaminated / clean, the same estimator\n\n", seeds);
    printf("| acquisition | robust batch | batch keeping outliers | online filter "
           "| runs with readings set aside | mean set aside |\n");
    printf("|---|---|---|---|---|---|\n");
    for (row = 0; row < sizeof rows / sizeof rows[0]; row++) {
        const robust_row *g = &rows[row];
        tally t[ESTIMATORS] = {{0, 0, 0, 0, 0, 0}, {0, 0, 0, 0, 0, 0}, {0, 0, 0, 0, 0, 0}};
        double ratio[ESTIMATORS];
        int e;
        for (seed = 1; seed <= seeds; seed++) {
            scenario s;
            scenario_rng rng;
            scenario_run run;
            double *dirty, *untouched;
            unsigned char *touched;
            size_t k, kept;
            scenario_rng_seed(&rng, 7000 * (row + 1) + seed);
            s.n = g->n;
            s.order = g->order;
            s.field_nT = 50000.0;
            s.drift_nT = 0.0;
            s.noise_nT = g->noise_nT;
            s.reference_noise_nT = 0.0;
            scenario_random_truth(&rng, 3000.0, 0.05, 1.0 * 3.14159265358979 / 180.0, &s.truth);
            if (scenario_make(&s, &rng, &run) != 0)
                return 2;
            dirty = malloc(3 * run.n * sizeof *dirty);
            untouched = malloc(3 * run.n * sizeof *untouched);
            touched = calloc(run.n, 1);
            if (dirty == NULL || untouched == NULL || touched == NULL)
                return 2;
            for (k = 0; k < 3 * run.n; k++)
                dirty[k] = run.raw[k];
            scenario_contaminate(g->contamination, &s.truth, g->noise_nT, &rng, run.n, dirty,
                                 touched);
            for (k = 0, kept = 0; k < run.n; k++)
                if (!touched[k]) {
                    for (e = 0; e < 3; e++)
                        untouched[3 * kept + e] = run.raw[3 * k + e];
                    kept++;
                }
            for (e = 0; e < ESTIMATORS; e++) {
                fluxcal_calibrate_result clean, contaminated;
                int rc_clean = run_estimator(e, kept, untouched, ws, ws_size, &clean);
                int rc_dirty = run_estimator(e, run.n, dirty, ws, ws_size, &contaminated);
                t[e].runs++;
                if (rc_clean != FLUXCAL_OK || rc_dirty != FLUXCAL_OK) {
                    t[e].refused++;
                    continue;
                }
                t[e].clean_sq += pow(scenario_field_error(&s.truth, &clean.params, 50000.0), 2);
                t[e].dirty_sq +=
                    pow(scenario_field_error(&s.truth, &contaminated.params, 50000.0), 2);
                t[e].flagged += contaminated.outliers > 0;
                t[e].outliers += contaminated.outliers;
            }
            free(untouched);
            free(touched);
            free(dirty);
            scenario_run_free(&run);
        }
        for (e = 0; e < ESTIMATORS; e++)
            ratio[e] = sqrt(t[e].dirty_sq / t[e].clean_sq);
        if (g->contamination == SCENARIO_CLEAN)
            printf("| %s | efficiency %.4f (error %.4g nT) | (error %.4g nT) | (error %.4g nT) "
                   "| %zu of %zu | %.3f |\n",
                   g->name, sqrt(t[ROBUST].clean_sq / t[KEEP].clean_sq),
                   sqrt(t[ROBUST].clean_sq / (double)(t[ROBUST].runs - t[ROBUST].refused)),
                   sqrt(t[KEEP].clean_sq / (double)(t[KEEP].runs - t[KEEP].refused)),
                   sqrt(t[FILTER].clean_sq / (double)(t[FILTER].runs - t[FILTER].refused)),
                   t[ROBUST].flagged, t[ROBUST].runs,
                   (double)t[ROBUST].outliers / (double)t[ROBUST].runs);
        else
            printf("| %s | %.3f | %.3g | %.3f | %zu of %zu | %.2f |\n", g->name, ratio[ROBUST],
                   ratio[KEEP], ratio[FILTER], t[ROBUST].flagged, t[ROBUST].runs,
                   (double)t[ROBUST].outliers / (double)t[ROBUST].runs);
        for (e = 0; e < ESTIMATORS; e++)
            if (t[e].refused > 0)
                printf("|   (%s refused %zu runs) | | | | | |\n",
                       e == ROBUST ? "robust batch"
                       : e == KEEP ? "keeping batch"
                                   : "filter",
                       t[e].refused);
        fflush(stdout);
    }
    free(ws);
    return 0;
}
