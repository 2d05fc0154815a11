/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The public structs as this compiler lays them out, one "Struct.field
 * offset" line per field and "Struct size" per struct, for the binding's
 * test to hold its ctypes mirrors to. */
#include <stddef.h>
#include <stdio.h>

#include <fluxcal/fluxcal.h>

#define SIZE(type, name) printf("%s size %zu\n", name, sizeof(type))
#define FIELD(type, name, field) printf("%s.%s %zu\n", name, #field, offsetof(type, field))

int main(void)
{
    SIZE(fluxcal_params, "Params");
    FIELD(fluxcal_params, "Params", bias_nT);
    FIELD(fluxcal_params, "Params", scale);
    FIELD(fluxcal_params, "Params", nonorth_rad);

    SIZE(fluxcal_fit_options, "FitOptions");
    FIELD(fluxcal_fit_options, "FitOptions", version);
    FIELD(fluxcal_fit_options, "FitOptions", field_nT);
    FIELD(fluxcal_fit_options, "FitOptions", noise_nT);
    FIELD(fluxcal_fit_options, "FitOptions", max_iterations);
    FIELD(fluxcal_fit_options, "FitOptions", tolerance);
    FIELD(fluxcal_fit_options, "FitOptions", unobservable_limit);

    SIZE(fluxcal_fit_result, "FitResult");
    FIELD(fluxcal_fit_result, "FitResult", version);
    FIELD(fluxcal_fit_result, "FitResult", params);
    FIELD(fluxcal_fit_result, "FitResult", covariance);
    FIELD(fluxcal_fit_result, "FitResult", stddev);
    FIELD(fluxcal_fit_result, "FitResult", raw_rms_nT);
    FIELD(fluxcal_fit_result, "FitResult", residual_rms_nT);
    FIELD(fluxcal_fit_result, "FitResult", sigma_nT);
    FIELD(fluxcal_fit_result, "FitResult", field_nT);
    FIELD(fluxcal_fit_result, "FitResult", condition);
    FIELD(fluxcal_fit_result, "FitResult", coverage);
    FIELD(fluxcal_fit_result, "FitResult", samples);
    FIELD(fluxcal_fit_result, "FitResult", iterations);
    FIELD(fluxcal_fit_result, "FitResult", stop);
    FIELD(fluxcal_fit_result, "FitResult", reference);
    FIELD(fluxcal_fit_result, "FitResult", unobservable);

    SIZE(fluxcal_ekf_options, "EkfOptions");
    FIELD(fluxcal_ekf_options, "EkfOptions", version);
    FIELD(fluxcal_ekf_options, "EkfOptions", initial);
    FIELD(fluxcal_ekf_options, "EkfOptions", initial_stddev);
    FIELD(fluxcal_ekf_options, "EkfOptions", initial_covariance);
    FIELD(fluxcal_ekf_options, "EkfOptions", noise_nT);
    FIELD(fluxcal_ekf_options, "EkfOptions", field_nT);
    FIELD(fluxcal_ekf_options, "EkfOptions", reference_noise_nT);
    FIELD(fluxcal_ekf_options, "EkfOptions", forgetting);

    SIZE(fluxcal_sim_options, "SimOptions");
    FIELD(fluxcal_sim_options, "SimOptions", version);
    FIELD(fluxcal_sim_options, "SimOptions", seed);
    FIELD(fluxcal_sim_options, "SimOptions", count);
    FIELD(fluxcal_sim_options, "SimOptions", rate_hz);
    FIELD(fluxcal_sim_options, "SimOptions", field_nT);
    FIELD(fluxcal_sim_options, "SimOptions", drift_nT);
    FIELD(fluxcal_sim_options, "SimOptions", noise_nT);
    FIELD(fluxcal_sim_options, "SimOptions", truth);
    FIELD(fluxcal_sim_options, "SimOptions", reference_noise_nT);

    printf("constants FIT_OPTIONS_VERSION %d FIT_RESULT_VERSION %d EKF_OPTIONS_VERSION %d "
           "SIM_OPTIONS_VERSION %d FIT_MIN_SAMPLES %d COVERAGE_CELLS %d "
           "WORKSPACE_ALIGNMENT %d VERSION_NUMBER %d\n",
           FLUXCAL_FIT_OPTIONS_VERSION, FLUXCAL_FIT_RESULT_VERSION, FLUXCAL_EKF_OPTIONS_VERSION,
           FLUXCAL_SIM_OPTIONS_VERSION, FLUXCAL_FIT_MIN_SAMPLES, FLUXCAL_COVERAGE_CELLS,
           FLUXCAL_WORKSPACE_ALIGNMENT, FLUXCAL_VERSION_NUMBER);
    return 0;
}
