/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The attitude-aided fit (fluxcal_calibrate with an attitude) against the
 * two-step baseline the issue names: the plain linear least-squares fit of
 * the twelve of B2 = M b + c to the readings against the attitude-rotated
 * field vector b, as a peer would write it. A simulated aircraft (roll
 * +-30, pitch -5..10 deg, all headings, 10 Hz, sensor mounted at 2, -1.5,
 * 93 deg): trained on the first half of the flight, judged on the second
 * (the held-out field in the body frame against the truth), as one would
 * train on one survey line and test on the next.
 * Usage: bench_attitude [SEEDS] (default 50). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/fluxcal.h>

#include "scenario.h"

#define N 3000
#define HALF (N / 2)
#define DEG (3.14159265358979323846 / 180.0)

typedef struct attitude_row {
    const char *name;
    double field_error_nT; /* each NED component of the field given off by this much (1-sigma) */
    double spikes;         /* the fraction of readings knocked by 2 uT on one axis */
    double lag_s;          /* the readings' lag behind the attitude */
} attitude_row;

static const attitude_row rows[] = {
    {"exact field", 0.0, 0.0, 0.0},
    {"field from a model, 150 nT per component", 150.0, 0.0, 0.0},
    {"1 % of readings knocked by 2 uT", 0.0, 0.01, 0.0},
    {"readings 0.2 s behind the attitude", 0.0, 0.0, 0.2},
};

static const double mount_deg[3] = {2.0, -1.5, 93.0};

/* x turned by q's inverse */
static void to_body(const double q[4], const double x[3], double out[3])
{
    double inverse[4] = {q[0], -q[1], -q[2], -q[3]};
    fluxcal_rotate_by_quaternions(1, inverse, x, out);
}

int main(int argc, char **argv)
{
    unsigned long seeds = argc > 1 ? strtoul(argv[1], NULL, 10) : 50, seed;
    static double raw[3 * N], q[4 * N], t[N], ned[3 * N], sensor[3 * N], body[3 * N], ref[3 * N];
    static double out[3 * N];
    double mount_q[4];
    size_t r, k;
    void *fit_ws = NULL;
    size_t *outliers = malloc(N * sizeof *outliers);
    int i;
    if (outliers == NULL)
        return 1;
    fluxcal_quaternion_from_euler(mount_deg[0] * DEG, mount_deg[1] * DEG, mount_deg[2] * DEG,
                                  mount_q);
    printf("%lu seeds per row; %d readings, trained on the first %d, the field in the body "
           "frame judged on the rest\n\n",
           seeds, N, HALF);
    printf("| case | fluxcal | linear least squares | ratio | fluxcal's mounting yaw RMS z |\n"
           "|---|---|---|---|---|\n");
    for (r = 0; r < sizeof rows / sizeof rows[0]; r++) {
        double ours = 0.0, theirs = 0.0, yaw_z2 = 0.0;
        unsigned long fitted = 0;
        for (seed = 1; seed <= seeds; seed++) {
            fluxcal_sim_options so;
            fluxcal_sim_columns c;
            fluxcal_calibrate_options o;
            fluxcal_calibrate_result res;
            scenario_rng rng;
            double given[3], inverse_mount[4] = {mount_q[0], -mount_q[1], -mount_q[2], -mount_q[3]};
            double err = 0.0, yaw;
            size_t need;
            fluxcal_sim_options_init(&so, FLUXCAL_SIM_OPTIONS_VERSION);
            so.vehicle = FLUXCAL_SIM_AIRCRAFT;
            so.count = N;
            so.seed = seed;
            so.lag_s = rows[r].lag_s;
            for (i = 0; i < 3; i++)
                so.mount_rad[i] = mount_deg[i] * DEG;
            fluxcal_sim_columns_init(&c, FLUXCAL_SIM_COLUMNS_VERSION);
            c.raw_nT = raw;
            c.attitude_q = q;
            c.t_s = t;
            c.field_ned_nT = ned;
            c.true_nT = sensor;
            if (scenario_flight(&so, &c) != 0)
                return 1;
            scenario_rng_seed(&rng, 7000 + seed);
            for (i = 0; i < 3; i++)
                given[i] = ned[i] + rows[r].field_error_nT * scenario_gaussian(&rng);
            /* in the flight the fit is trained on only: the judged half is clean */
            for (k = 0; k < (size_t)(rows[r].spikes * HALF); k++)
                raw[3 * ((17 + k * (size_t)(1.0 / rows[r].spikes)) % HALF) + k % 3] += 2000.0;
            for (k = 0; k < N; k++) {
                /* the truth in the body frame, and the baseline's reference */
                fluxcal_rotate_by_quaternions(1, inverse_mount, sensor + 3 * k, body + 3 * k);
                to_body(q + 4 * k, given, ref + 3 * k);
            }
            fluxcal_calibrate_options_init(&o, FLUXCAL_CALIBRATE_OPTIONS_VERSION);
            o.attitude_q = q;
            o.times_s = t;
            memcpy(o.field_ned_nT, given, sizeof given);
            o.field_sigma_nT = rows[r].field_error_nT;
            o.estimate_lag = rows[r].lag_s != 0.0;
            o.outlier_indices = outliers;
            o.outlier_capacity = N;
            need = fluxcal_calibrate_workspace_size_for(&o, HALF);
            free(fit_ws);
            fit_ws = malloc(need);
            fluxcal_calibrate_result_init(&res, FLUXCAL_CALIBRATE_RESULT_VERSION);
            theirs += scenario_linear_vector_error(HALF, raw, ref, N - HALF, raw + 3 * HALF,
                                                   body + 3 * HALF);
            if (fit_ws == NULL ||
                fluxcal_calibrate(&o, HALF, raw, NULL, fit_ws, need, &res) != FLUXCAL_OK)
                continue;
            fluxcal_calibration_correct_n(&res.calibration, N - HALF, raw + 3 * HALF, NULL, out);
            for (k = 0; k < 3 * (N - HALF); k++)
                err += (out[k] - body[3 * HALF + k]) * (out[k] - body[3 * HALF + k]);
            ours += err / (double)(N - HALF);
            yaw = (res.calibration.rotation_rad[2] - mount_deg[2] * DEG) /
                  res.calibration.rotation_stddev_rad[2];
            yaw_z2 += yaw * yaw;
            fitted++;
        }
        printf("| %s | %.3f nT | %.3f nT | %.3f | %.2f |%s\n", rows[r].name,
               sqrt(ours / (double)fitted), sqrt(theirs / (double)seeds),
               sqrt((ours / (double)fitted) / (theirs / (double)seeds)),
               sqrt(yaw_z2 / (double)fitted), fitted < seeds ? " (some refused)" : "");
    }
    free(fit_ws);
    free(outliers);
    return 0;
}
