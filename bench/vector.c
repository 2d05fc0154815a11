/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The vector calibration (fit with ref_x, ref_y, ref_z; fluxcal_vector_fit)
 * against the plain linear least-squares fit of the twelve parameters of
 * B2 = M B_ref + c, in the same run, on a coil facility's applied fields:
 * the held-out vector error RMS over seeds (500 fresh noise-free readings
 * per seed), the target 1.25 at most; and RMS(error / stated
 * sigma) over the nine parameters and the three mounting angles.
 * Usage: bench_vector [SEEDS] (default 200). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include <fluxcal/fluxcal.h>

#include "scenario.h"

typedef struct vector_row {
    const char *name;
    size_t n;
    double noise_nT;
    int spikes; /* readings knocked by 2 uT on one axis */
} vector_row;

static const vector_row rows[] = {
    {"30 applied fields, 1 nT", 30, 1.0, 0},
    {"120 applied fields, 1 nT", 120, 1.0, 0},
    {"120 applied fields, 10 nT (a cheap sensor)", 120, 10.0, 0},
    {"120 applied fields, 1 nT, 3 knocked by 2 uT", 120, 1.0, 3},
};

int main(int argc, char **argv)
{
    unsigned long seeds = argc > 1 ? strtoul(argv[1], NULL, 10) : 200, seed;
    double test_raw[3 * 500], test_ref[3 * 500], truth[12];
    fluxcal_params paper;
    size_t r;
    int i;
    fluxcal_params_paper_table1(&paper);
    fluxcal_params_to_vector(&paper, truth);
    for (i = 0; i < 3; i++)
        truth[9 + i] = scenario_mount_deg[i] * 3.14159265358979323846 / 180.0;
    printf("%lu seeds per row; held-out vector error RMS over 500 fresh readings\n\n", seeds);
    printf("| case | fluxcal (ML) | linear least squares | ratio (target <= 1.25) | RMS(error / "
           "sigma) | set aside per run |\n|---|---|---|---|---|---|\n");
    for (r = 0; r < sizeof rows / sizeof rows[0]; r++) {
        double ours = 0.0, theirs = 0.0, z = 0.0, aside = 0.0;
        unsigned long refused = 0;
        for (seed = 1; seed <= seeds; seed++) {
            double *raw = malloc(3 * rows[r].n * sizeof *raw);
            double *ref = malloc(3 * rows[r].n * sizeof *ref), x[9], *out = NULL;
            fluxcal_vector_result res;
            size_t k;
            if (raw == NULL || ref == NULL) {
                fprintf(stderr, "bench_vector: out of memory\n");
                return 1;
            }
            scenario_coil(rows[r].n, seed, rows[r].noise_nT, raw, ref);
            scenario_coil(500, 100000 + seed, 0.0, test_raw, test_ref);
            for (k = 0; k < (size_t)rows[r].spikes; k++)
                raw[3 * (7 + 31 * k) + k % 3] += 2000.0;
            fluxcal_vector_result_init(&res, FLUXCAL_VECTOR_RESULT_VERSION);
            if (fluxcal_vector_fit(NULL, rows[r].n, raw, ref, &res) != FLUXCAL_OK) {
                refused++;
                free(raw);
                free(ref);
                continue;
            }
            out = malloc(3 * 500 * sizeof *out);
            if (out == NULL)
                return 1;
            fluxcal_vector_correct_n(&res.params, res.rotation, 500, test_raw, out);
            for (k = 0; k < 3 * 500; k++)
                ours += (out[k] - test_ref[k]) * (out[k] - test_ref[k]) / 500.0;
            theirs += scenario_linear_vector_error(rows[r].n, raw, ref, 500, test_raw, test_ref);
            fluxcal_params_to_vector(&res.params, x);
            for (i = 0; i < 12; i++) {
                double e = ((i < 9 ? x[i] : res.rotation_rad[i - 9]) - truth[i]) / res.stddev[i];
                z += e * e / 12.0;
            }
            aside += (double)res.outliers;
            free(out);
            free(raw);
            free(ref);
        }
        seed = seeds - refused;
        printf("| %s | %.4f nT | %.4f nT | %.3f | %.3f | %.2f |%s\n", rows[r].name,
               sqrt(ours / (double)seed), sqrt(theirs / (double)seed), sqrt(ours / theirs),
               sqrt(z / (double)seed), aside / (double)seed, refused ? " (some refused)" : "");
    }
    return 0;
}
