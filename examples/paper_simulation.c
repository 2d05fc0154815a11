/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The paper's simulation: 80 random attitudes of a sensor with the Table 1
 * errors, calibrated by the batch fit and by the EKF. */
#include <stdio.h>
#include <stdlib.h>

#include <fluxcal/fluxcal.h>

#define RAD2DEG (180.0 / 3.14159265358979323846)

static void print_row(const char *label, const fluxcal_params *p)
{
    printf("%-22s %8.4f %8.4f %8.4f  %8.5f %8.5f %8.5f  %8.3f %8.3f %8.3f\n", label,
           p->nonorth_rad[0] * RAD2DEG, p->nonorth_rad[1] * RAD2DEG, p->nonorth_rad[2] * RAD2DEG,
           p->scale[0], p->scale[1], p->scale[2], p->bias_nT[0], p->bias_nT[1], p->bias_nT[2]);
}

int main(int argc, char **argv)
{
    fluxcal_sim_options so;
    fluxcal_fit_options fo;
    fluxcal_fit_result fr;
    fluxcal_ekf_options eo;
    fluxcal_params ekf_params;
    fluxcal_sim *sim;
    fluxcal_ekf *ekf;
    double raw[80 * 3];
    size_t got;
    void *sim_ws, *fit_ws, *ekf_ws;
    int rc;

    fluxcal_sim_options_init(&so, FLUXCAL_SIM_OPTIONS_VERSION);
    if (argc > 1)
        so.seed = strtoul(argv[1], NULL, 10);
    sim_ws = malloc(fluxcal_sim_workspace_size());
    fit_ws = malloc(fluxcal_fit_workspace_size());
    ekf_ws = malloc(fluxcal_ekf_workspace_size());
    if (!sim_ws || !fit_ws || !ekf_ws)
        return 1;
    rc = fluxcal_sim_init(sim_ws, fluxcal_sim_workspace_size(), &so, &sim);
    if (rc == FLUXCAL_OK)
        rc = fluxcal_sim_read(sim, 80, raw, NULL, NULL, NULL, &got);
    if (rc != FLUXCAL_OK) {
        fprintf(stderr, "paper_simulation: %s\n", fluxcal_strerror(rc));
        return 1;
    }

    fluxcal_fit_options_init(&fo, FLUXCAL_FIT_OPTIONS_VERSION);
    fo.field_nT = so.field_nT;
    fluxcal_fit_result_init(&fr, FLUXCAL_FIT_RESULT_VERSION);
    rc = fluxcal_fit(&fo, got, raw, NULL, fit_ws, fluxcal_fit_workspace_size(), &fr);
    if (rc != FLUXCAL_OK) {
        fprintf(stderr, "paper_simulation: fit: %s\n", fluxcal_strerror(rc));
        return 1;
    }

    fluxcal_ekf_options_init(&eo, FLUXCAL_EKF_OPTIONS_VERSION);
    eo.field_nT = so.field_nT;
    rc = fluxcal_ekf_init(ekf_ws, fluxcal_ekf_workspace_size(), &eo, &ekf);
    if (rc == FLUXCAL_OK)
        rc = fluxcal_ekf_update_n(ekf, got, raw, NULL, NULL);
    if (rc == FLUXCAL_OK)
        rc = fluxcal_ekf_estimate(ekf, &ekf_params);
    if (rc != FLUXCAL_OK) {
        fprintf(stderr, "paper_simulation: ekf: %s\n", fluxcal_strerror(rc));
        return 1;
    }

    printf("fluxcal %s - the paper's Table 1 simulation (seed %lu, %zu attitudes, %.0f nT, "
           "sigma %.1f nT)\n\n",
           fluxcal_version_string(), so.seed, got, so.field_nT, so.noise_nT);
    printf("%-22s %-28s %-29s %s\n", "", "non-orthogonality (deg)", "scale factor",
           "zero bias (nT)");
    printf("%-22s %8s %8s %8s  %8s %8s %8s  %8s %8s %8s\n", "", "alpha", "beta", "gamma", "x", "y",
           "z", "x", "y", "z");
    print_row("presets", &so.truth);
    print_row("batch fit", &fr.params);
    printf("%-22s %8.4f %8.4f %8.4f  %8.5f %8.5f %8.5f  %8.3f %8.3f %8.3f\n", "batch 1-sigma",
           fr.stddev[6] * RAD2DEG, fr.stddev[7] * RAD2DEG, fr.stddev[8] * RAD2DEG, fr.stddev[3],
           fr.stddev[4], fr.stddev[5], fr.stddev[0], fr.stddev[1], fr.stddev[2]);
    print_row("EKF (one pass)", &ekf_params);
    print_row("paper's EKF estimate",
              &(fluxcal_params){{48.9444, 25.9507, 81.3939},
                                {1.002, 1.001, 0.998},
                                {0.1501 / RAD2DEG, 0.08 / RAD2DEG, -0.03 / RAD2DEG}});
    printf("\nmodulus error RMS: %.3f nT before, %.3f nT after (batch; %u iterations, "
           "condition %.1f, coverage %.0f%%)\n",
           fr.raw_rms_nT, fr.residual_rms_nT, fr.iterations, fr.condition, 100.0 * fr.coverage);
    free(sim_ws);
    free(fit_ws);
    free(ekf_ws);
    return 0;
}
