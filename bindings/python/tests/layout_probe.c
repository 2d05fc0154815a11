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
    FIELD(fluxcal_fit_options, "FitOptions", keep_outliers);
    FIELD(fluxcal_fit_options, "FitOptions", outlier_sigmas);
    FIELD(fluxcal_fit_options, "FitOptions", held);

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
    FIELD(fluxcal_fit_result, "FitResult", outliers);
    FIELD(fluxcal_fit_result, "FitResult", outlier_limit_nT);
    FIELD(fluxcal_fit_result, "FitResult", outlier_run_limit_nT);

    SIZE(fluxcal_ekf_options, "EkfOptions");
    FIELD(fluxcal_ekf_options, "EkfOptions", version);
    FIELD(fluxcal_ekf_options, "EkfOptions", initial);
    FIELD(fluxcal_ekf_options, "EkfOptions", initial_stddev);
    FIELD(fluxcal_ekf_options, "EkfOptions", initial_covariance);
    FIELD(fluxcal_ekf_options, "EkfOptions", noise_nT);
    FIELD(fluxcal_ekf_options, "EkfOptions", field_nT);
    FIELD(fluxcal_ekf_options, "EkfOptions", reference_noise_nT);
    FIELD(fluxcal_ekf_options, "EkfOptions", forgetting);
    FIELD(fluxcal_ekf_options, "EkfOptions", start);
    FIELD(fluxcal_ekf_options, "EkfOptions", estimate_noise);
    FIELD(fluxcal_ekf_options, "EkfOptions", skip_refused);
    FIELD(fluxcal_ekf_options, "EkfOptions", gate);

    SIZE(fluxcal_ekf_stats, "EkfStats");
    FIELD(fluxcal_ekf_stats, "EkfStats", version);
    FIELD(fluxcal_ekf_stats, "EkfStats", accepted);
    FIELD(fluxcal_ekf_stats, "EkfStats", refused);
    FIELD(fluxcal_ekf_stats, "EkfStats", gated);
    FIELD(fluxcal_ekf_stats, "EkfStats", stage);
    FIELD(fluxcal_ekf_stats, "EkfStats", handover);
    FIELD(fluxcal_ekf_stats, "EkfStats", has_estimate);
    FIELD(fluxcal_ekf_stats, "EkfStats", noise_factor);
    FIELD(fluxcal_ekf_stats, "EkfStats", sigma_nT);
    FIELD(fluxcal_ekf_stats, "EkfStats", dof);
    FIELD(fluxcal_ekf_stats, "EkfStats", consistency);
    FIELD(fluxcal_ekf_stats, "EkfStats", consistency_samples);

    SIZE(fluxcal_calibrate_options, "CalibrateOptions");
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", version);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", method);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", field_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", noise_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", reference_noise_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", max_iterations);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", tolerance);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", unobservable_limit);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", coverage_warning);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", consistency_limit);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", keep_outliers);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", outlier_sigmas);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", field_sigma_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", model);

    SIZE(fluxcal_calibrate_result, "CalibrateResult");
    FIELD(fluxcal_calibrate_result, "CalibrateResult", version);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", method);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", reference);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", params);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", covariance);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", stddev);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", raw_rms_nT);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", residual_rms_nT);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", sigma_nT);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", field_nT);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", coverage_raw);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", coverage);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", condition);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", iterations);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", stop);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", unobservable);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", warnings);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", samples);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", refused);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", handover);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", consistency);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", repeated);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", noise_dof);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", outliers);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", outlier_limit_nT);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", outlier_run_limit_nT);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", correlation_widening);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", model);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", held);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", determinable_model);

    SIZE(fluxcal_affine, "Affine");
    FIELD(fluxcal_affine, "Affine", version);
    FIELD(fluxcal_affine, "Affine", offset_nT);
    FIELD(fluxcal_affine, "Affine", matrix);
    FIELD(fluxcal_affine, "Affine", symmetric);
    FIELD(fluxcal_affine, "Affine", rotation);
    FIELD(fluxcal_affine, "Affine", rotation_rad);
    SIZE(fluxcal_figures, "Figures");
    FIELD(fluxcal_figures, "Figures", version);
    FIELD(fluxcal_figures, "Figures", raw_rms_nT);
    FIELD(fluxcal_figures, "Figures", residual_rms_nT);
    FIELD(fluxcal_figures, "Figures", field_nT);
    FIELD(fluxcal_figures, "Figures", coverage_raw);
    FIELD(fluxcal_figures, "Figures", coverage);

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

    SIZE(fluxcal_vector_options, "VectorOptions");
    FIELD(fluxcal_vector_options, "VectorOptions", version);
    FIELD(fluxcal_vector_options, "VectorOptions", noise_nT);
    FIELD(fluxcal_vector_options, "VectorOptions", max_iterations);
    FIELD(fluxcal_vector_options, "VectorOptions", unobservable_limit);
    FIELD(fluxcal_vector_options, "VectorOptions", keep_outliers);
    FIELD(fluxcal_vector_options, "VectorOptions", outlier_sigmas);
    SIZE(fluxcal_vector_result, "VectorResult");
    FIELD(fluxcal_vector_result, "VectorResult", version);
    FIELD(fluxcal_vector_result, "VectorResult", params);
    FIELD(fluxcal_vector_result, "VectorResult", rotation);
    FIELD(fluxcal_vector_result, "VectorResult", rotation_rad);
    FIELD(fluxcal_vector_result, "VectorResult", covariance);
    FIELD(fluxcal_vector_result, "VectorResult", stddev);
    FIELD(fluxcal_vector_result, "VectorResult", raw_rms_nT);
    FIELD(fluxcal_vector_result, "VectorResult", residual_rms_nT);
    FIELD(fluxcal_vector_result, "VectorResult", sigma_nT);
    FIELD(fluxcal_vector_result, "VectorResult", field_nT);
    FIELD(fluxcal_vector_result, "VectorResult", samples);
    FIELD(fluxcal_vector_result, "VectorResult", outliers);
    FIELD(fluxcal_vector_result, "VectorResult", outlier_limit_nT);
    FIELD(fluxcal_vector_result, "VectorResult", iterations);
    FIELD(fluxcal_vector_result, "VectorResult", unobservable);

    SIZE(fluxcal_thermal_options, "ThermalOptions");
    FIELD(fluxcal_thermal_options, "ThermalOptions", version);
    FIELD(fluxcal_thermal_options, "ThermalOptions", field_nT);
    FIELD(fluxcal_thermal_options, "ThermalOptions", noise_nT);
    FIELD(fluxcal_thermal_options, "ThermalOptions", max_iterations);
    FIELD(fluxcal_thermal_options, "ThermalOptions", unobservable_limit);
    FIELD(fluxcal_thermal_options, "ThermalOptions", keep_outliers);
    FIELD(fluxcal_thermal_options, "ThermalOptions", outlier_sigmas);
    SIZE(fluxcal_thermal_result, "ThermalResult");
    FIELD(fluxcal_thermal_result, "ThermalResult", version);
    FIELD(fluxcal_thermal_result, "ThermalResult", params);
    FIELD(fluxcal_thermal_result, "ThermalResult", covariance);
    FIELD(fluxcal_thermal_result, "ThermalResult", stddev);
    FIELD(fluxcal_thermal_result, "ThermalResult", raw_rms_nT);
    FIELD(fluxcal_thermal_result, "ThermalResult", residual_rms_nT);
    FIELD(fluxcal_thermal_result, "ThermalResult", sigma_nT);
    FIELD(fluxcal_thermal_result, "ThermalResult", field_nT);
    FIELD(fluxcal_thermal_result, "ThermalResult", t_min_C);
    FIELD(fluxcal_thermal_result, "ThermalResult", t_max_C);
    FIELD(fluxcal_thermal_result, "ThermalResult", samples);
    FIELD(fluxcal_thermal_result, "ThermalResult", outliers);
    FIELD(fluxcal_thermal_result, "ThermalResult", outlier_limit_nT);
    FIELD(fluxcal_thermal_result, "ThermalResult", iterations);
    FIELD(fluxcal_thermal_result, "ThermalResult", unobservable);
    SIZE(fluxcal_thermal_params, "ThermalParams");
    FIELD(fluxcal_thermal_params, "ThermalParams", at_t0);
    FIELD(fluxcal_thermal_params, "ThermalParams", t0_C);
    FIELD(fluxcal_thermal_params, "ThermalParams", bias_tempco_nT_per_K);
    FIELD(fluxcal_thermal_params, "ThermalParams", scale_tempco_per_K);

    printf("constants FIT_OPTIONS_VERSION %d FIT_RESULT_VERSION %d EKF_OPTIONS_VERSION %d "
           "SIM_OPTIONS_VERSION %d FIT_MIN_SAMPLES %d COVERAGE_CELLS %d "
           "WORKSPACE_ALIGNMENT %d AFFINE_VERSION %d CALIBRATE_OPTIONS_VERSION %d "
           "CALIBRATE_RESULT_VERSION %d IGRF_FIRST_YEAR %.17g IGRF_LAST_YEAR %.17g "
           "IGRF_MIN_ALTITUDE_KM %.17g IGRF_TOTAL_SIGMA_NT %.17g VERSION_NUMBER %d\n",
           FLUXCAL_FIT_OPTIONS_VERSION, FLUXCAL_FIT_RESULT_VERSION, FLUXCAL_EKF_OPTIONS_VERSION,
           FLUXCAL_SIM_OPTIONS_VERSION, FLUXCAL_FIT_MIN_SAMPLES, FLUXCAL_COVERAGE_CELLS,
           FLUXCAL_WORKSPACE_ALIGNMENT, FLUXCAL_AFFINE_VERSION, FLUXCAL_CALIBRATE_OPTIONS_VERSION,
           FLUXCAL_CALIBRATE_RESULT_VERSION, FLUXCAL_IGRF_FIRST_YEAR, FLUXCAL_IGRF_LAST_YEAR,
           FLUXCAL_IGRF_MIN_ALTITUDE_KM, FLUXCAL_IGRF_TOTAL_SIGMA_NT, FLUXCAL_VERSION_NUMBER);
    return 0;
}
