/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Accuracy at the paper's conditions over many seeds: 80 uniformly random
 * attitudes, |B| = 50000 nT, sigma = 1 nT, the Table 1 presets. Reports, per
 * parameter, the RMS error of the batch fit and of the one-pass EKF, the
 * Cramer-Rao bound (the batch covariance with sigma fixed at its true
 * value, averaged over seeds), and the RMS of error / reported sigma, which
 * is 1 for honest standard deviations.
 *
 * usage: bench_accuracy [SEEDS] [--json] */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fluxcal/fluxcal.h>

#define RAD2DEG (180.0 / 3.14159265358979323846)
#define SAMPLES 80

struct stats {
    double sq_err[9], sq_norm[9], crb_var[9];
};

static const char *names[9] = {"bx", "by", "bz", "kx", "ky", "kz", "alpha", "beta", "gamma"};

static void accumulate(struct stats *s, const double *truth, const double *est, const double *var,
                       const double *crb_var)
{
    int i;
    for (i = 0; i < 9; i++) {
        double e = est[i] - truth[i];
        s->sq_err[i] += e * e;
        s->sq_norm[i] += e * e / var[i];
        if (crb_var)
            s->crb_var[i] += crb_var[i];
    }
}

int main(int argc, char **argv)
{
    static double fit_ws[8192], ekf_ws[FLUXCAL_EKF_WORKSPACE_MAX / sizeof(double)], sim_ws[1024];
    struct stats batch, ekf;
    int seeds = 500, json = 0, seed, i, failures = 0;
    double truth[9];
    double bias_rms_batch = 0.0, bias_rms_ekf = 0.0;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--json") == 0)
            json = 1;
        else
            seeds = atoi(argv[i]);
    }
    if (seeds < 1 || sizeof fit_ws < fluxcal_fit_workspace_size() ||
        sizeof sim_ws < fluxcal_sim_workspace_size()) {
        fprintf(stderr, "bench_accuracy: bad arguments or workspace\n");
        return 2;
    }
    memset(&batch, 0, sizeof batch);
    memset(&ekf, 0, sizeof ekf);

    for (seed = 1; seed <= seeds; seed++) {
        fluxcal_sim_options so;
        fluxcal_fit_options fo;
        fluxcal_fit_result fr, crb;
        fluxcal_ekf_options eo;
        fluxcal_params ep;
        fluxcal_sim *sim;
        fluxcal_ekf *filter;
        double raw[SAMPLES * 3], est[9], cov[81], var[9], crb_var[9];
        size_t got;

        fluxcal_sim_options_init(&so, FLUXCAL_SIM_OPTIONS_VERSION);
        so.seed = (unsigned long)seed;
        so.count = SAMPLES;
        fluxcal_params_to_vector(&so.truth, truth);
        if (fluxcal_sim_init(sim_ws, sizeof sim_ws, &so, &sim) != FLUXCAL_OK ||
            fluxcal_sim_read(sim, SAMPLES, raw, NULL, NULL, NULL, &got) != FLUXCAL_OK)
            return 1;

        fluxcal_fit_options_init(&fo, FLUXCAL_FIT_OPTIONS_VERSION);
        fo.field_nT = so.field_nT;
        fluxcal_fit_result_init(&fr, FLUXCAL_FIT_RESULT_VERSION);
        fluxcal_fit_result_init(&crb, FLUXCAL_FIT_RESULT_VERSION);
        if (fluxcal_fit(&fo, got, raw, NULL, fit_ws, sizeof fit_ws, &fr) != FLUXCAL_OK) {
            failures++;
            continue;
        }
        fo.noise_nT = so.noise_nT;
        if (fluxcal_fit(&fo, got, raw, NULL, fit_ws, sizeof fit_ws, &crb) != FLUXCAL_OK) {
            failures++;
            continue;
        }
        fluxcal_params_to_vector(&fr.params, est);
        for (i = 0; i < 9; i++) {
            var[i] = fr.stddev[i] * fr.stddev[i];
            crb_var[i] = crb.stddev[i] * crb.stddev[i];
        }
        accumulate(&batch, truth, est, var, crb_var);

        fluxcal_ekf_options_init(&eo, FLUXCAL_EKF_OPTIONS_VERSION);
        eo.field_nT = so.field_nT;
        for (i = 0; i < 3; i++)
            eo.noise_nT[i] = so.noise_nT;
        if (fluxcal_ekf_init(ekf_ws, sizeof ekf_ws, &eo, &filter) != FLUXCAL_OK ||
            fluxcal_ekf_update_n(filter, got, raw, NULL, NULL) != FLUXCAL_OK) {
            failures++;
            continue;
        }
        fluxcal_ekf_estimate(filter, &ep);
        fluxcal_ekf_covariance(filter, cov);
        fluxcal_params_to_vector(&ep, est);
        for (i = 0; i < 9; i++)
            var[i] = cov[i * 9 + i];
        accumulate(&ekf, truth, est, var, NULL);
    }

    seeds -= failures;
    for (i = 0; i < 3; i++) {
        bias_rms_batch += batch.sq_err[i] / seeds / 3.0;
        bias_rms_ekf += ekf.sq_err[i] / seeds / 3.0;
    }
    bias_rms_batch = sqrt(bias_rms_batch);
    bias_rms_ekf = sqrt(bias_rms_ekf);

    if (json) {
        printf("{\"seeds\": %d, \"failures\": %d, \"params\": {", seeds, failures);
        for (i = 0; i < 9; i++)
            printf("%s\"%s\": {\"batch_rms\": %.6g, \"crb\": %.6g, \"ekf_rms\": %.6g, "
                   "\"batch_norm_rms\": %.4f, \"ekf_norm_rms\": %.4f}",
                   i ? ", " : "", names[i], sqrt(batch.sq_err[i] / seeds),
                   sqrt(batch.crb_var[i] / seeds), sqrt(ekf.sq_err[i] / seeds),
                   sqrt(batch.sq_norm[i] / seeds), sqrt(ekf.sq_norm[i] / seeds));
        printf("}, \"bias_rms_batch\": %.6g, \"bias_rms_ekf\": %.6g}\n", bias_rms_batch,
               bias_rms_ekf);
        return failures ? 1 : 0;
    }
    printf("accuracy at the paper's conditions: %d seeds, %d attitudes, 50000 nT, sigma 1 nT "
           "(failures: %d)\n\n",
           seeds, SAMPLES, failures);
    printf("%-6s %-7s %12s %12s %12s %10s %10s\n", "param", "unit", "batch RMS", "CRB", "EKF RMS",
           "batch z", "EKF z");
    for (i = 0; i < 9; i++) {
        double k = i < 3 ? 1.0 : i < 6 ? 1e6 : RAD2DEG;
        const char *unit = i < 3 ? "nT" : i < 6 ? "ppm" : "deg";
        printf("%-6s %-7s %12.5g %12.5g %12.5g %10.3f %10.3f\n", names[i], unit,
               k * sqrt(batch.sq_err[i] / seeds), k * sqrt(batch.crb_var[i] / seeds),
               k * sqrt(ekf.sq_err[i] / seeds), sqrt(batch.sq_norm[i] / seeds),
               sqrt(ekf.sq_norm[i] / seeds));
    }
    printf("\nbias error RMS per axis: batch %.4f nT, EKF %.4f nT (ratio %.2f)\n", bias_rms_batch,
           bias_rms_ekf, bias_rms_ekf / bias_rms_batch);
    printf("z = RMS of error / reported 1-sigma (honest: 0.8 .. 1.25)\n");
    return failures ? 1 : 0;
}
