/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The online filter against the batch fit over a grid of acquisitions, both
 * through fluxcal_calibrate(): the calibration error (RMS over seeds of the
 * corrected field's vector error, nT) and the honesty of each estimator's
 * stated 1-sigma (RMS over seeds and the nine parameters of error / sigma;
 * 1 is honest). Usage: bench_ekf_grid [SEEDS] (default 200). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include <fluxcal/fluxcal.h>

#include "scenario.h"

#define PI 3.14159265358979323846

typedef struct grid_row {
    const char *name;
    size_t n;
    int order;
    double field_nT, drift_nT, noise_nT, reference_noise_nT;
    int with_reference;
    double max_offset_nT, max_scale_error, max_angle_deg; /* 0: the paper's Table 1 */
} grid_row;

static const grid_row rows[] = {
    {"paper (80 random, 1 nT, Table 1)", 80, SCENARIO_RANDOM, 50000, 0, 1, 0, 0, 0, 0, 0},
    {"MEMS-class (400 random, 5 nT, 2000 nT, 5 %)", 400, SCENARIO_RANDOM, 50000, 0, 5, 0, 0, 3464,
     0.05, 1.0},
    {"hand-turned walk (800, 20 nT, 1500 nT, 3 %)", 800, SCENARIO_WALK, 50000, 0, 20, 0, 0, 1500,
     0.03, 1.0},
    {"turntable + reference, drifting field (400)", 400, SCENARIO_RASTER, 50000, 300, 1, 0.1, 1,
     500, 0.01, 0.5},
    {"extreme: 10x offsets, 20 %, 10 deg, 5 % noise, random (3000)", 3000, SCENARIO_RANDOM, 50000,
     0, 2500, 0, 0, 500000, 0.2, 10.0},
    {"extreme: the same, hand-turned walk (3000)", 3000, SCENARIO_WALK, 50000, 0, 2500, 0, 0,
     500000, 0.2, 10.0},
    {"extreme: the same, turntable raster (3000)", 3000, SCENARIO_RASTER, 50000, 0, 2500, 0, 0,
     500000, 0.2, 10.0},
};

typedef struct tally {
    double error_sq, z_sq;
    size_t runs, refused_runs, warned_runs, z_count;
} tally;

static void add(tally *t, int rc, const fluxcal_calibrate_result *r, const fluxcal_params *truth,
                double field)
{
    double x[9], xt[9];
    int i;
    t->runs++;
    if (rc != FLUXCAL_OK) {
        t->refused_runs++;
        return;
    }
    if (r->warnings & ~(unsigned)FLUXCAL_WARN_REFUSED)
        t->warned_runs++;
    t->error_sq += pow(scenario_field_error(truth, &r->params, field), 2);
    fluxcal_params_to_vector(&r->params, x);
    fluxcal_params_to_vector(truth, xt);
    for (i = 0; i < 9; i++) {
        t->z_sq += pow((x[i] - xt[i]) / r->stddev[i], 2);
        t->z_count++;
    }
}

int main(int argc, char **argv)
{
    size_t seeds = argc > 1 ? strtoul(argv[1], NULL, 10) : 200, row, seed;
    size_t ws_size = fluxcal_calibrate_workspace_size();
    void *ws = malloc(ws_size);
    if (ws == NULL || seeds == 0)
        return 2;
    printf("%zu seeds per row\n\n", seeds);
    printf("| acquisition | batch error (nT) | EKF error (nT) | EKF / batch | batch RMS(err/sigma) "
           "| EKF RMS(err/sigma) | EKF refused / warned runs |\n");
    printf("|---|---|---|---|---|---|---|\n");
    for (row = 0; row < sizeof rows / sizeof rows[0]; row++) {
        const grid_row *g = &rows[row];
        tally batch = {0, 0, 0, 0, 0, 0}, ekf = {0, 0, 0, 0, 0, 0};
        double eb, ee;
        for (seed = 1; seed <= seeds; seed++) {
            scenario s;
            scenario_rng rng;
            scenario_run run;
            fluxcal_calibrate_options o;
            fluxcal_calibrate_result r;
            int rc, m;
            scenario_rng_seed(&rng, 1000 * row + seed);
            s.n = g->n;
            s.order = g->order;
            s.field_nT = g->field_nT;
            s.drift_nT = g->drift_nT;
            s.noise_nT = g->noise_nT;
            s.reference_noise_nT = g->reference_noise_nT;
            if (g->max_offset_nT > 0.0)
                scenario_random_truth(&rng, g->max_offset_nT, g->max_scale_error,
                                      g->max_angle_deg * PI / 180.0, &s.truth);
            else
                fluxcal_params_paper_table1(&s.truth);
            if (scenario_make(&s, &rng, &run) != 0)
                return 2;
            for (m = 0; m < 2; m++) {
                fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
                o.method = m == 0 ? FLUXCAL_METHOD_BATCH : FLUXCAL_METHOD_EKF;
                o.field_nT = g->with_reference ? 0.0 : g->field_nT;
                o.reference_noise_nT = g->with_reference ? g->reference_noise_nT : 0.0;
                fluxcal_calibrate_result_init(&r, FLUXCAL_CALIBRATE_RESULT_VERSION);
                rc = fluxcal_calibrate(&o, run.n, run.raw, g->with_reference ? run.reference : NULL,
                                       ws, ws_size, &r);
                add(m == 0 ? &batch : &ekf, rc, &r, &s.truth, g->field_nT);
            }
            scenario_run_free(&run);
        }
        eb = sqrt(batch.error_sq / (double)(batch.runs - batch.refused_runs));
        ee = sqrt(ekf.error_sq / (double)(ekf.runs - ekf.refused_runs));
        printf("| %s | %.4g | %.4g | %.2f | %.2f | %.2f | %zu / %zu |\n", g->name, eb, ee, ee / eb,
               sqrt(batch.z_sq / (double)batch.z_count), sqrt(ekf.z_sq / (double)ekf.z_count),
               ekf.refused_runs, ekf.warned_runs);
        if (batch.refused_runs > 0)
            printf("|   (batch refused %zu runs) | | | | | | |\n", batch.refused_runs);
        fflush(stdout);
    }
    free(ws);
    return 0;
}
