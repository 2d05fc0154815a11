/* SPDX-License-Identifier: GPL-3.0-or-later */
/* A program outside the tree, built against an installed fluxcal. */
#include <stdio.h>

#include <fluxcal/fluxcal.h>

int main(void)
{
    static double sim_ws[1024], fit_ws[8192], raw[3 * 200];
    fluxcal_sim_options so;
    fluxcal_fit_options fo;
    fluxcal_fit_result r;
    fluxcal_sim *sim;
    size_t got;
    if (fluxcal_version_number() != FLUXCAL_VERSION_NUMBER) {
        fprintf(stderr, "consumer: header %s, library %s\n", FLUXCAL_VERSION_STRING,
                fluxcal_version_string());
        return 1;
    }
    fluxcal_sim_options_init(&so, FLUXCAL_SIM_OPTIONS_VERSION);
    so.count = 200;
    fluxcal_fit_options_init(&fo, FLUXCAL_FIT_OPTIONS_VERSION);
    fo.field_nT = so.field_nT;
    fluxcal_fit_result_init(&r, FLUXCAL_FIT_RESULT_VERSION);
    if (fluxcal_sim_init(sim_ws, sizeof sim_ws, &so, &sim) != FLUXCAL_OK ||
        fluxcal_sim_read(sim, 200, raw, NULL, NULL, NULL, &got) != FLUXCAL_OK ||
        fluxcal_fit(&fo, got, raw, NULL, fit_ws, sizeof fit_ws, &r) != FLUXCAL_OK) {
        fprintf(stderr, "consumer: fit failed\n");
        return 1;
    }
    printf("consumer: fluxcal %s, bias %.2f %.2f %.2f nT\n", fluxcal_version_string(),
           r.params.bias_nT[0], r.params.bias_nT[1], r.params.bias_nT[2]);
    return 0;
}
