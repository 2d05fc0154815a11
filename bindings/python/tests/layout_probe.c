/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The public structs as this compiler lays them out, one "Struct.field
 * offset" line per field and "Struct size" per struct, for the binding's
 * test to hold its ctypes mirrors to. */
#include <stddef.h>
#include <stdio.h>

#include <fluxcal/file.h>
#include <fluxcal/fluxcal.h>

#define SIZE(type, name) printf("%s size %zu\n", name, sizeof(type))
#define FIELD(type, name, field) printf("%s.%s %zu\n", name, #field, offsetof(type, field))

int main(void)
{
    SIZE(fluxcal_params, "Params");
    FIELD(fluxcal_params, "Params", bias_nT);
    FIELD(fluxcal_params, "Params", scale);
    FIELD(fluxcal_params, "Params", nonorth_rad);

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
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", temperature_C);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", reference_vectors_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", times_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", log_count);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", log_t_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", log_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", log_offset_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", log_max_gap_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", field_model);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", outlier_indices);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", outlier_capacity);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", input_name);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", reference_log_name);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", unit_name);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", unit_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", over_range);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", keep_saturated);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", attitude_q);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", field_ned_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", field_ned_per_reading_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", estimate_lag);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", lag_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", max_lag_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", accel);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", against);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", against_raw_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", gyro_rad_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", attitude_log_count);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", attitude_log_t_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", attitude_log_q);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", attitude_log_offset_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", attitude_log_max_gap_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", attitude_log_name);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", against_log_count);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", against_log_t_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", against_log_raw_nT);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", against_log_offset_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", against_log_max_gap_s);
    FIELD(fluxcal_calibrate_options, "CalibrateOptions", against_log_name);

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
    FIELD(fluxcal_calibrate_result, "CalibrateResult", calibration);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", gyro_bias_rad_s);
    FIELD(fluxcal_calibrate_result, "CalibrateResult", gyro_bias_stddev_rad_s);

    SIZE(fluxcal_field_model, "FieldModel");
    FIELD(fluxcal_field_model, "FieldModel", source);
    FIELD(fluxcal_field_model, "FieldModel", latitude_deg);
    FIELD(fluxcal_field_model, "FieldModel", longitude_deg);
    FIELD(fluxcal_field_model, "FieldModel", altitude_km);
    FIELD(fluxcal_field_model, "FieldModel", decimal_year);
    FIELD(fluxcal_field_model, "FieldModel", date);
    FIELD(fluxcal_field_model, "FieldModel", date_source);

    SIZE(fluxcal_reference_log, "ReferenceLog");
    FIELD(fluxcal_reference_log, "ReferenceLog", used);
    FIELD(fluxcal_reference_log, "ReferenceLog", file);
    FIELD(fluxcal_reference_log, "ReferenceLog", entries);
    FIELD(fluxcal_reference_log, "ReferenceLog", dropped);
    FIELD(fluxcal_reference_log, "ReferenceLog", offset_s);
    FIELD(fluxcal_reference_log, "ReferenceLog", max_gap_s);
    FIELD(fluxcal_reference_log, "ReferenceLog", first_s);
    FIELD(fluxcal_reference_log, "ReferenceLog", last_s);
    FIELD(fluxcal_reference_log, "ReferenceLog", log_first_s);
    FIELD(fluxcal_reference_log, "ReferenceLog", log_last_s);

    SIZE(fluxcal_export_options, "ExportOptions");
    FIELD(fluxcal_export_options, "ExportOptions", version);
    FIELD(fluxcal_export_options, "ExportOptions", format);
    FIELD(fluxcal_export_options, "ExportOptions", instance);
    FIELD(fluxcal_export_options, "ExportOptions", system_id);
    FIELD(fluxcal_export_options, "ExportOptions", name);
    FIELD(fluxcal_export_options, "ExportOptions", source);

#define CAL(field) FIELD(fluxcal_calibration, "Calibration", field)
    SIZE(fluxcal_calibration, "Calibration");
    CAL(version);
    CAL(kind);
    CAL(method);
    CAL(reference);
    CAL(model);
    CAL(held);
    CAL(params);
    CAL(covariance);
    CAL(stddev);
    CAL(t0_C);
    CAL(bias_tempco_nT_per_K);
    CAL(scale_tempco_per_K);
    CAL(thermal_covariance);
    CAL(thermal_stddev);
    CAL(has_temperature_range);
    CAL(temperature_range_C);
    CAL(temperature_status);
    CAL(rotation);
    CAL(rotation_rad);
    CAL(rotation_stddev_rad);
    CAL(field_nT);
    CAL(field_sigma_nT);
    CAL(field_model);
    CAL(reference_log);
    CAL(unit_nT);
    CAL(unit);
    CAL(raw_radius_nT);
    CAL(samples);
    CAL(raw_rms_nT);
    CAL(residual_rms_nT);
    CAL(coverage_raw);
    CAL(coverage);
    CAL(sigma_nT);
    CAL(noise_nT);
    CAL(iterations);
    CAL(stop);
    CAL(condition);
    CAL(correlation_widening);
    CAL(refused);
    CAL(handover);
    CAL(consistency);
    CAL(repeated);
    CAL(keep_outliers);
    CAL(outliers_count);
    CAL(outlier_limit_nT);
    CAL(outlier_run_limit_nT);
    CAL(outliers);
    CAL(warnings);
    CAL(notes);
    CAL(fluxcal_version);
    CAL(input);
    CAL(screened_kept);
    CAL(saturated);
    CAL(saturated_axis);
    CAL(saturation_low_nT);
    CAL(saturation_high_nT);
    CAL(temperature_outliers);
    CAL(radius_ratio);
    CAL(model_candidates);
    CAL(model_selection);
    CAL(has_halves);
    CAL(halves_difference);
    CAL(halves_sigmas);
    CAL(has_lag);
    CAL(lag_estimated);
    CAL(lag_s);
    CAL(lag_stddev_s);
    CAL(accel_status);
    CAL(accel_readings);
    CAL(accel_rotation);
    CAL(accel_rotation_rad);
    CAL(accel_rotation_stddev_rad);
    CAL(dip_rad);
    CAL(dip_stddev_rad);
    CAL(accel_span_rad);
    CAL(consistency_angle_rms_rad);
    CAL(consistency_angle_max_rad);
    CAL(consistency_xy_angle_max_rad);
    CAL(consistency_xy_length_max_nT);
    CAL(attitude_log);
    CAL(against_log);
    SIZE(fluxcal_model_score, "ModelScore");
    FIELD(fluxcal_model_score, "ModelScore", model);
    FIELD(fluxcal_model_score, "ModelScore", status);
    FIELD(fluxcal_model_score, "ModelScore", free_parameters);
    FIELD(fluxcal_model_score, "ModelScore", residual_rms_nT);
    FIELD(fluxcal_model_score, "ModelScore", criterion);
    FIELD(fluxcal_model_score, "ModelScore", held_parameter);
    FIELD(fluxcal_model_score, "ModelScore", held_judged_by);
    FIELD(fluxcal_model_score, "ModelScore", held_estimate);
    FIELD(fluxcal_model_score, "ModelScore", held_stddev);

    SIZE(fluxcal_readings_check, "ReadingsCheck");
    FIELD(fluxcal_readings_check, "ReadingsCheck", version);
    FIELD(fluxcal_readings_check, "ReadingsCheck", readings);
    FIELD(fluxcal_readings_check, "ReadingsCheck", outside_temperature);
    FIELD(fluxcal_readings_check, "ReadingsCheck", temperature_low_C);
    FIELD(fluxcal_readings_check, "ReadingsCheck", temperature_high_C);
    FIELD(fluxcal_readings_check, "ReadingsCheck", moduli);
    FIELD(fluxcal_readings_check, "ReadingsCheck", modulus_sum_nT);
    SIZE(fluxcal_affine, "Affine");
    FIELD(fluxcal_affine, "Affine", version);
    FIELD(fluxcal_affine, "Affine", offset_nT);
    FIELD(fluxcal_affine, "Affine", matrix);
    FIELD(fluxcal_affine, "Affine", symmetric);
    FIELD(fluxcal_affine, "Affine", rotation);
    FIELD(fluxcal_affine, "Affine", rotation_rad);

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
    FIELD(fluxcal_sim_options, "SimOptions", temperature_low_C);
    FIELD(fluxcal_sim_options, "SimOptions", temperature_high_C);
    FIELD(fluxcal_sim_options, "SimOptions", t0_C);
    FIELD(fluxcal_sim_options, "SimOptions", bias_tempco_nT_per_K);
    FIELD(fluxcal_sim_options, "SimOptions", scale_tempco_per_K);
    FIELD(fluxcal_sim_options, "SimOptions", vehicle);
    FIELD(fluxcal_sim_options, "SimOptions", field_ned_nT);
    FIELD(fluxcal_sim_options, "SimOptions", mount_rad);
    FIELD(fluxcal_sim_options, "SimOptions", lag_s);
    FIELD(fluxcal_sim_options, "SimOptions", attitude_noise_rad);
    FIELD(fluxcal_sim_options, "SimOptions", accel_mount_rad);
    FIELD(fluxcal_sim_options, "SimOptions", accel_noise_m_s2);
    FIELD(fluxcal_sim_options, "SimOptions", gyro_noise_rad_s);
    FIELD(fluxcal_sim_options, "SimOptions", second);
    FIELD(fluxcal_sim_options, "SimOptions", second_truth);
    FIELD(fluxcal_sim_options, "SimOptions", second_mount_rad);
    FIELD(fluxcal_sim_options, "SimOptions", second_noise_nT);
    SIZE(fluxcal_sim_columns, "SimColumns");
    FIELD(fluxcal_sim_columns, "SimColumns", version);
    FIELD(fluxcal_sim_columns, "SimColumns", raw_nT);
    FIELD(fluxcal_sim_columns, "SimColumns", reference_nT);
    FIELD(fluxcal_sim_columns, "SimColumns", t_s);
    FIELD(fluxcal_sim_columns, "SimColumns", true_nT);
    FIELD(fluxcal_sim_columns, "SimColumns", temperature_C);
    FIELD(fluxcal_sim_columns, "SimColumns", attitude_q);
    FIELD(fluxcal_sim_columns, "SimColumns", accel_m_s2);
    FIELD(fluxcal_sim_columns, "SimColumns", gyro_rad_s);
    FIELD(fluxcal_sim_columns, "SimColumns", field_ned_nT);
    FIELD(fluxcal_sim_columns, "SimColumns", raw2_nT);

    printf("constants EKF_OPTIONS_VERSION %d EXPORT_OPTIONS_VERSION %d "
           "SIM_OPTIONS_VERSION %d FIT_MIN_SAMPLES %d AFFINE_VERSION %d "
           "CALIBRATE_OPTIONS_VERSION %d CALIBRATE_RESULT_VERSION %d IGRF_FIRST_YEAR %.17g "
           "IGRF_LAST_YEAR %.17g IGRF_MIN_ALTITUDE_KM %.17g IGRF_TOTAL_SIGMA_NT %.17g "
           "CALIBRATION_VERSION %d NAME_MAX %d VERSION_NUMBER %d SIM_COLUMNS_VERSION %d\n",
           FLUXCAL_EKF_OPTIONS_VERSION, FLUXCAL_EXPORT_OPTIONS_VERSION, FLUXCAL_SIM_OPTIONS_VERSION,
           FLUXCAL_FIT_MIN_SAMPLES, FLUXCAL_AFFINE_VERSION, FLUXCAL_CALIBRATE_OPTIONS_VERSION,
           FLUXCAL_CALIBRATE_RESULT_VERSION, FLUXCAL_IGRF_FIRST_YEAR, FLUXCAL_IGRF_LAST_YEAR,
           FLUXCAL_IGRF_MIN_ALTITUDE_KM, FLUXCAL_IGRF_TOTAL_SIGMA_NT, FLUXCAL_CALIBRATION_VERSION,
           FLUXCAL_NAME_MAX, FLUXCAL_VERSION_NUMBER, FLUXCAL_SIM_COLUMNS_VERSION);
    return 0;
}
