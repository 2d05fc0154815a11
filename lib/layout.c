/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Every public struct, member by member, as the compiler laid it out. A
 * struct that gains a member gains its line here; test_layout holds each
 * table to the struct's size and to an independent compiler probe. */
#include <string.h>

#include "internal.h"

/* count: the member's size over its element's, so arrays need no length here. */
/* clang-format off */
#define MEMBER(S, m, letter, element) \
    {#m, letter, sizeof(((S *)0)->m) / sizeof(element), offsetof(S, m), NULL}
#define NESTED(S, m, T) \
    {#m, FLUXCAL_MEMBER_STRUCT, sizeof(((S *)0)->m) / sizeof(T), offsetof(S, m), #T}
#define STRUCT(T, table) {#T, table, sizeof table / sizeof table[0], sizeof(T)}
/* clang-format on */
#define DOUBLE(S, m) MEMBER(S, m, FLUXCAL_MEMBER_DOUBLE, double)
#define INT(S, m) MEMBER(S, m, FLUXCAL_MEMBER_INT, int)
#define UINT(S, m) MEMBER(S, m, FLUXCAL_MEMBER_UINT, unsigned int)
#define SIZE(S, m) MEMBER(S, m, FLUXCAL_MEMBER_SIZE, size_t)
#define ULONG(S, m) MEMBER(S, m, FLUXCAL_MEMBER_ULONG, unsigned long)
#define CHAR(S, m) MEMBER(S, m, FLUXCAL_MEMBER_CHAR, char)
#define POINTER(S, m) MEMBER(S, m, FLUXCAL_MEMBER_POINTER, void *)
#define TEXT(S, m) MEMBER(S, m, FLUXCAL_MEMBER_TEXT, const char *)

typedef struct {
    const char *name;
    const fluxcal_member *members;
    size_t count, size;
} layout_struct;

static const fluxcal_member params[] = {
    DOUBLE(fluxcal_params, bias_nT),
    DOUBLE(fluxcal_params, scale),
    DOUBLE(fluxcal_params, nonorth_rad),
};

static const fluxcal_member affine[] = {
    UINT(fluxcal_affine, version),    DOUBLE(fluxcal_affine, offset_nT),
    DOUBLE(fluxcal_affine, matrix),   DOUBLE(fluxcal_affine, symmetric),
    DOUBLE(fluxcal_affine, rotation), DOUBLE(fluxcal_affine, rotation_rad),
};

static const fluxcal_member model_score[] = {
    INT(fluxcal_model_score, model),
    INT(fluxcal_model_score, status),
    UINT(fluxcal_model_score, free_parameters),
    DOUBLE(fluxcal_model_score, residual_rms_nT),
    DOUBLE(fluxcal_model_score, criterion),
    INT(fluxcal_model_score, held_parameter),
    INT(fluxcal_model_score, held_judged_by),
    DOUBLE(fluxcal_model_score, held_estimate),
    DOUBLE(fluxcal_model_score, held_stddev),
};

static const fluxcal_member field_model[] = {
    INT(fluxcal_field_model, source),           DOUBLE(fluxcal_field_model, latitude_deg),
    DOUBLE(fluxcal_field_model, longitude_deg), DOUBLE(fluxcal_field_model, altitude_km),
    DOUBLE(fluxcal_field_model, decimal_year),  CHAR(fluxcal_field_model, date),
    INT(fluxcal_field_model, date_source),
};

static const fluxcal_member reference_log[] = {
    INT(fluxcal_reference_log, used),           CHAR(fluxcal_reference_log, file),
    SIZE(fluxcal_reference_log, entries),       SIZE(fluxcal_reference_log, dropped),
    DOUBLE(fluxcal_reference_log, offset_s),    DOUBLE(fluxcal_reference_log, max_gap_s),
    DOUBLE(fluxcal_reference_log, first_s),     DOUBLE(fluxcal_reference_log, last_s),
    DOUBLE(fluxcal_reference_log, log_first_s), DOUBLE(fluxcal_reference_log, log_last_s),
};

static const fluxcal_member calibration[] = {
    UINT(fluxcal_calibration, version),
    INT(fluxcal_calibration, kind),
    INT(fluxcal_calibration, method),
    INT(fluxcal_calibration, reference),
    INT(fluxcal_calibration, model),
    UINT(fluxcal_calibration, held),
    NESTED(fluxcal_calibration, params, fluxcal_params),
    DOUBLE(fluxcal_calibration, covariance),
    DOUBLE(fluxcal_calibration, stddev),
    DOUBLE(fluxcal_calibration, t0_C),
    DOUBLE(fluxcal_calibration, bias_tempco_nT_per_K),
    DOUBLE(fluxcal_calibration, scale_tempco_per_K),
    DOUBLE(fluxcal_calibration, thermal_covariance),
    DOUBLE(fluxcal_calibration, thermal_stddev),
    INT(fluxcal_calibration, has_temperature_range),
    DOUBLE(fluxcal_calibration, temperature_range_C),
    INT(fluxcal_calibration, temperature_status),
    DOUBLE(fluxcal_calibration, rotation),
    DOUBLE(fluxcal_calibration, rotation_rad),
    DOUBLE(fluxcal_calibration, rotation_stddev_rad),
    DOUBLE(fluxcal_calibration, field_nT),
    DOUBLE(fluxcal_calibration, field_sigma_nT),
    NESTED(fluxcal_calibration, field_model, fluxcal_field_model),
    NESTED(fluxcal_calibration, reference_log, fluxcal_reference_log),
    DOUBLE(fluxcal_calibration, unit_nT),
    CHAR(fluxcal_calibration, unit),
    DOUBLE(fluxcal_calibration, raw_radius_nT),
    SIZE(fluxcal_calibration, samples),
    DOUBLE(fluxcal_calibration, raw_rms_nT),
    DOUBLE(fluxcal_calibration, residual_rms_nT),
    DOUBLE(fluxcal_calibration, coverage_raw),
    DOUBLE(fluxcal_calibration, coverage),
    DOUBLE(fluxcal_calibration, sigma_nT),
    DOUBLE(fluxcal_calibration, noise_nT),
    UINT(fluxcal_calibration, iterations),
    INT(fluxcal_calibration, stop),
    DOUBLE(fluxcal_calibration, condition),
    DOUBLE(fluxcal_calibration, correlation_widening),
    SIZE(fluxcal_calibration, refused),
    SIZE(fluxcal_calibration, handover),
    DOUBLE(fluxcal_calibration, consistency),
    SIZE(fluxcal_calibration, repeated),
    INT(fluxcal_calibration, keep_outliers),
    SIZE(fluxcal_calibration, outliers_count),
    DOUBLE(fluxcal_calibration, outlier_limit_nT),
    DOUBLE(fluxcal_calibration, outlier_run_limit_nT),
    POINTER(fluxcal_calibration, outliers),
    UINT(fluxcal_calibration, warnings),
    CHAR(fluxcal_calibration, notes),
    CHAR(fluxcal_calibration, fluxcal_version),
    CHAR(fluxcal_calibration, input),
    INT(fluxcal_calibration, screened_kept),
    SIZE(fluxcal_calibration, saturated),
    SIZE(fluxcal_calibration, saturated_axis),
    DOUBLE(fluxcal_calibration, saturation_low_nT),
    DOUBLE(fluxcal_calibration, saturation_high_nT),
    SIZE(fluxcal_calibration, temperature_outliers),
    DOUBLE(fluxcal_calibration, radius_ratio),
    SIZE(fluxcal_calibration, model_candidates),
    NESTED(fluxcal_calibration, model_selection, fluxcal_model_score),
    INT(fluxcal_calibration, has_halves),
    DOUBLE(fluxcal_calibration, halves_difference),
    DOUBLE(fluxcal_calibration, halves_sigmas),
    INT(fluxcal_calibration, has_lag),
    INT(fluxcal_calibration, lag_estimated),
    DOUBLE(fluxcal_calibration, lag_s),
    DOUBLE(fluxcal_calibration, lag_stddev_s),
    INT(fluxcal_calibration, accel_status),
    SIZE(fluxcal_calibration, accel_readings),
    DOUBLE(fluxcal_calibration, accel_rotation),
    DOUBLE(fluxcal_calibration, accel_rotation_rad),
    DOUBLE(fluxcal_calibration, accel_rotation_stddev_rad),
    DOUBLE(fluxcal_calibration, dip_rad),
    DOUBLE(fluxcal_calibration, dip_stddev_rad),
    DOUBLE(fluxcal_calibration, accel_span_rad),
    DOUBLE(fluxcal_calibration, consistency_angle_rms_rad),
    DOUBLE(fluxcal_calibration, consistency_angle_max_rad),
    DOUBLE(fluxcal_calibration, consistency_xy_angle_max_rad),
    DOUBLE(fluxcal_calibration, consistency_xy_length_max_nT),
    NESTED(fluxcal_calibration, attitude_log, fluxcal_reference_log),
    NESTED(fluxcal_calibration, against_log, fluxcal_reference_log),
};

static const fluxcal_member readings_check[] = {
    UINT(fluxcal_readings_check, version),
    SIZE(fluxcal_readings_check, readings),
    SIZE(fluxcal_readings_check, outside_temperature),
    DOUBLE(fluxcal_readings_check, temperature_low_C),
    DOUBLE(fluxcal_readings_check, temperature_high_C),
    SIZE(fluxcal_readings_check, moduli),
    DOUBLE(fluxcal_readings_check, modulus_sum_nT),
};

static const fluxcal_member calibrate_options[] = {
    UINT(fluxcal_calibrate_options, version),
    INT(fluxcal_calibrate_options, method),
    DOUBLE(fluxcal_calibrate_options, field_nT),
    DOUBLE(fluxcal_calibrate_options, noise_nT),
    DOUBLE(fluxcal_calibrate_options, reference_noise_nT),
    UINT(fluxcal_calibrate_options, max_iterations),
    DOUBLE(fluxcal_calibrate_options, tolerance),
    DOUBLE(fluxcal_calibrate_options, unobservable_limit),
    DOUBLE(fluxcal_calibrate_options, coverage_warning),
    DOUBLE(fluxcal_calibrate_options, consistency_limit),
    INT(fluxcal_calibrate_options, keep_outliers),
    DOUBLE(fluxcal_calibrate_options, outlier_sigmas),
    DOUBLE(fluxcal_calibrate_options, field_sigma_nT),
    INT(fluxcal_calibrate_options, model),
    POINTER(fluxcal_calibrate_options, temperature_C),
    POINTER(fluxcal_calibrate_options, reference_vectors_nT),
    POINTER(fluxcal_calibrate_options, times_s),
    SIZE(fluxcal_calibrate_options, log_count),
    POINTER(fluxcal_calibrate_options, log_t_s),
    POINTER(fluxcal_calibrate_options, log_nT),
    DOUBLE(fluxcal_calibrate_options, log_offset_s),
    DOUBLE(fluxcal_calibrate_options, log_max_gap_s),
    NESTED(fluxcal_calibrate_options, field_model, fluxcal_field_model),
    POINTER(fluxcal_calibrate_options, outlier_indices),
    SIZE(fluxcal_calibrate_options, outlier_capacity),
    TEXT(fluxcal_calibrate_options, input_name),
    TEXT(fluxcal_calibrate_options, reference_log_name),
    TEXT(fluxcal_calibrate_options, unit_name),
    DOUBLE(fluxcal_calibrate_options, unit_nT),
    POINTER(fluxcal_calibrate_options, over_range),
    INT(fluxcal_calibrate_options, keep_saturated),
    POINTER(fluxcal_calibrate_options, attitude_q),
    DOUBLE(fluxcal_calibrate_options, field_ned_nT),
    POINTER(fluxcal_calibrate_options, field_ned_per_reading_nT),
    INT(fluxcal_calibrate_options, estimate_lag),
    DOUBLE(fluxcal_calibrate_options, lag_s),
    DOUBLE(fluxcal_calibrate_options, max_lag_s),
    POINTER(fluxcal_calibrate_options, accel),
    POINTER(fluxcal_calibrate_options, against),
    POINTER(fluxcal_calibrate_options, against_raw_nT),
    POINTER(fluxcal_calibrate_options, gyro_rad_s),
    SIZE(fluxcal_calibrate_options, attitude_log_count),
    POINTER(fluxcal_calibrate_options, attitude_log_t_s),
    POINTER(fluxcal_calibrate_options, attitude_log_q),
    DOUBLE(fluxcal_calibrate_options, attitude_log_offset_s),
    DOUBLE(fluxcal_calibrate_options, attitude_log_max_gap_s),
    TEXT(fluxcal_calibrate_options, attitude_log_name),
    SIZE(fluxcal_calibrate_options, against_log_count),
    POINTER(fluxcal_calibrate_options, against_log_t_s),
    POINTER(fluxcal_calibrate_options, against_log_raw_nT),
    DOUBLE(fluxcal_calibrate_options, against_log_offset_s),
    DOUBLE(fluxcal_calibrate_options, against_log_max_gap_s),
    TEXT(fluxcal_calibrate_options, against_log_name),
};

static const fluxcal_member calibrate_result[] = {
    UINT(fluxcal_calibrate_result, version),
    INT(fluxcal_calibrate_result, method),
    INT(fluxcal_calibrate_result, reference),
    NESTED(fluxcal_calibrate_result, params, fluxcal_params),
    DOUBLE(fluxcal_calibrate_result, covariance),
    DOUBLE(fluxcal_calibrate_result, stddev),
    DOUBLE(fluxcal_calibrate_result, raw_rms_nT),
    DOUBLE(fluxcal_calibrate_result, residual_rms_nT),
    DOUBLE(fluxcal_calibrate_result, sigma_nT),
    DOUBLE(fluxcal_calibrate_result, field_nT),
    DOUBLE(fluxcal_calibrate_result, coverage_raw),
    DOUBLE(fluxcal_calibrate_result, coverage),
    DOUBLE(fluxcal_calibrate_result, condition),
    UINT(fluxcal_calibrate_result, iterations),
    INT(fluxcal_calibrate_result, stop),
    UINT(fluxcal_calibrate_result, unobservable),
    UINT(fluxcal_calibrate_result, warnings),
    SIZE(fluxcal_calibrate_result, samples),
    SIZE(fluxcal_calibrate_result, refused),
    SIZE(fluxcal_calibrate_result, handover),
    DOUBLE(fluxcal_calibrate_result, consistency),
    SIZE(fluxcal_calibrate_result, repeated),
    DOUBLE(fluxcal_calibrate_result, noise_dof),
    SIZE(fluxcal_calibrate_result, outliers),
    DOUBLE(fluxcal_calibrate_result, outlier_limit_nT),
    DOUBLE(fluxcal_calibrate_result, outlier_run_limit_nT),
    DOUBLE(fluxcal_calibrate_result, correlation_widening),
    INT(fluxcal_calibrate_result, model),
    UINT(fluxcal_calibrate_result, held),
    INT(fluxcal_calibrate_result, determinable_model),
    NESTED(fluxcal_calibrate_result, calibration, fluxcal_calibration),
    DOUBLE(fluxcal_calibrate_result, gyro_bias_rad_s),
    DOUBLE(fluxcal_calibrate_result, gyro_bias_stddev_rad_s),
};

static const fluxcal_member figures[] = {
    UINT(fluxcal_figures, version),           DOUBLE(fluxcal_figures, raw_rms_nT),
    DOUBLE(fluxcal_figures, residual_rms_nT), DOUBLE(fluxcal_figures, field_nT),
    DOUBLE(fluxcal_figures, coverage_raw),    DOUBLE(fluxcal_figures, coverage),
    DOUBLE(fluxcal_figures, raw_radius_nT),
};

static const fluxcal_member ekf_options[] = {
    UINT(fluxcal_ekf_options, version),
    NESTED(fluxcal_ekf_options, initial, fluxcal_params),
    DOUBLE(fluxcal_ekf_options, initial_stddev),
    POINTER(fluxcal_ekf_options, initial_covariance),
    DOUBLE(fluxcal_ekf_options, noise_nT),
    DOUBLE(fluxcal_ekf_options, field_nT),
    DOUBLE(fluxcal_ekf_options, reference_noise_nT),
    DOUBLE(fluxcal_ekf_options, forgetting),
    INT(fluxcal_ekf_options, start),
    INT(fluxcal_ekf_options, estimate_noise),
    INT(fluxcal_ekf_options, skip_refused),
    DOUBLE(fluxcal_ekf_options, gate),
};

static const fluxcal_member ekf_stats[] = {
    UINT(fluxcal_ekf_stats, version),       SIZE(fluxcal_ekf_stats, accepted),
    SIZE(fluxcal_ekf_stats, refused),       SIZE(fluxcal_ekf_stats, gated),
    INT(fluxcal_ekf_stats, stage),          SIZE(fluxcal_ekf_stats, handover),
    INT(fluxcal_ekf_stats, has_estimate),   DOUBLE(fluxcal_ekf_stats, noise_factor),
    DOUBLE(fluxcal_ekf_stats, sigma_nT),    DOUBLE(fluxcal_ekf_stats, dof),
    DOUBLE(fluxcal_ekf_stats, consistency), SIZE(fluxcal_ekf_stats, consistency_samples),
};

static const fluxcal_member fit_options[] = {
    UINT(fluxcal_fit_options, version),      DOUBLE(fluxcal_fit_options, field_nT),
    DOUBLE(fluxcal_fit_options, noise_nT),   UINT(fluxcal_fit_options, max_iterations),
    DOUBLE(fluxcal_fit_options, tolerance),  DOUBLE(fluxcal_fit_options, unobservable_limit),
    INT(fluxcal_fit_options, keep_outliers), DOUBLE(fluxcal_fit_options, outlier_sigmas),
    UINT(fluxcal_fit_options, held),
};

static const fluxcal_member fit_result[] = {
    UINT(fluxcal_fit_result, version),
    NESTED(fluxcal_fit_result, params, fluxcal_params),
    DOUBLE(fluxcal_fit_result, covariance),
    DOUBLE(fluxcal_fit_result, stddev),
    DOUBLE(fluxcal_fit_result, raw_rms_nT),
    DOUBLE(fluxcal_fit_result, residual_rms_nT),
    DOUBLE(fluxcal_fit_result, sigma_nT),
    DOUBLE(fluxcal_fit_result, field_nT),
    DOUBLE(fluxcal_fit_result, condition),
    DOUBLE(fluxcal_fit_result, coverage),
    SIZE(fluxcal_fit_result, samples),
    UINT(fluxcal_fit_result, iterations),
    INT(fluxcal_fit_result, stop),
    INT(fluxcal_fit_result, reference),
    UINT(fluxcal_fit_result, unobservable),
    SIZE(fluxcal_fit_result, outliers),
    DOUBLE(fluxcal_fit_result, outlier_limit_nT),
    DOUBLE(fluxcal_fit_result, outlier_run_limit_nT),
};

static const fluxcal_member sim_options[] = {
    UINT(fluxcal_sim_options, version),
    ULONG(fluxcal_sim_options, seed),
    SIZE(fluxcal_sim_options, count),
    DOUBLE(fluxcal_sim_options, rate_hz),
    DOUBLE(fluxcal_sim_options, field_nT),
    DOUBLE(fluxcal_sim_options, drift_nT),
    DOUBLE(fluxcal_sim_options, noise_nT),
    NESTED(fluxcal_sim_options, truth, fluxcal_params),
    DOUBLE(fluxcal_sim_options, reference_noise_nT),
    DOUBLE(fluxcal_sim_options, temperature_low_C),
    DOUBLE(fluxcal_sim_options, temperature_high_C),
    DOUBLE(fluxcal_sim_options, t0_C),
    DOUBLE(fluxcal_sim_options, bias_tempco_nT_per_K),
    DOUBLE(fluxcal_sim_options, scale_tempco_per_K),
    INT(fluxcal_sim_options, vehicle),
    DOUBLE(fluxcal_sim_options, field_ned_nT),
    DOUBLE(fluxcal_sim_options, mount_rad),
    DOUBLE(fluxcal_sim_options, lag_s),
    DOUBLE(fluxcal_sim_options, attitude_noise_rad),
    DOUBLE(fluxcal_sim_options, accel_mount_rad),
    DOUBLE(fluxcal_sim_options, accel_noise_m_s2),
    DOUBLE(fluxcal_sim_options, gyro_noise_rad_s),
    INT(fluxcal_sim_options, second),
    NESTED(fluxcal_sim_options, second_truth, fluxcal_params),
    DOUBLE(fluxcal_sim_options, second_mount_rad),
    DOUBLE(fluxcal_sim_options, second_noise_nT),
};

static const fluxcal_member sim_columns[] = {
    UINT(fluxcal_sim_columns, version),         POINTER(fluxcal_sim_columns, raw_nT),
    POINTER(fluxcal_sim_columns, reference_nT), POINTER(fluxcal_sim_columns, t_s),
    POINTER(fluxcal_sim_columns, true_nT),      POINTER(fluxcal_sim_columns, temperature_C),
    POINTER(fluxcal_sim_columns, attitude_q),   POINTER(fluxcal_sim_columns, accel_m_s2),
    POINTER(fluxcal_sim_columns, gyro_rad_s),   POINTER(fluxcal_sim_columns, field_ned_nT),
    POINTER(fluxcal_sim_columns, raw2_nT),
};

static const fluxcal_member thermal_params[] = {
    NESTED(fluxcal_thermal_params, at_t0, fluxcal_params),
    DOUBLE(fluxcal_thermal_params, t0_C),
    DOUBLE(fluxcal_thermal_params, bias_tempco_nT_per_K),
    DOUBLE(fluxcal_thermal_params, scale_tempco_per_K),
};

static const fluxcal_member thermal_options[] = {
    UINT(fluxcal_thermal_options, version),
    DOUBLE(fluxcal_thermal_options, field_nT),
    DOUBLE(fluxcal_thermal_options, noise_nT),
    UINT(fluxcal_thermal_options, max_iterations),
    DOUBLE(fluxcal_thermal_options, unobservable_limit),
    INT(fluxcal_thermal_options, keep_outliers),
    DOUBLE(fluxcal_thermal_options, outlier_sigmas),
};

static const fluxcal_member thermal_result[] = {
    UINT(fluxcal_thermal_result, version),
    NESTED(fluxcal_thermal_result, params, fluxcal_thermal_params),
    DOUBLE(fluxcal_thermal_result, covariance),
    DOUBLE(fluxcal_thermal_result, stddev),
    DOUBLE(fluxcal_thermal_result, raw_rms_nT),
    DOUBLE(fluxcal_thermal_result, residual_rms_nT),
    DOUBLE(fluxcal_thermal_result, sigma_nT),
    DOUBLE(fluxcal_thermal_result, field_nT),
    DOUBLE(fluxcal_thermal_result, t_min_C),
    DOUBLE(fluxcal_thermal_result, t_max_C),
    SIZE(fluxcal_thermal_result, samples),
    SIZE(fluxcal_thermal_result, outliers),
    DOUBLE(fluxcal_thermal_result, outlier_limit_nT),
    UINT(fluxcal_thermal_result, iterations),
    UINT(fluxcal_thermal_result, unobservable),
};

static const fluxcal_member vector_options[] = {
    UINT(fluxcal_vector_options, version),
    DOUBLE(fluxcal_vector_options, noise_nT),
    UINT(fluxcal_vector_options, max_iterations),
    DOUBLE(fluxcal_vector_options, unobservable_limit),
    INT(fluxcal_vector_options, keep_outliers),
    DOUBLE(fluxcal_vector_options, outlier_sigmas),
};

static const fluxcal_member vector_result[] = {
    UINT(fluxcal_vector_result, version),
    NESTED(fluxcal_vector_result, params, fluxcal_params),
    DOUBLE(fluxcal_vector_result, rotation),
    DOUBLE(fluxcal_vector_result, rotation_rad),
    DOUBLE(fluxcal_vector_result, covariance),
    DOUBLE(fluxcal_vector_result, stddev),
    DOUBLE(fluxcal_vector_result, raw_rms_nT),
    DOUBLE(fluxcal_vector_result, residual_rms_nT),
    DOUBLE(fluxcal_vector_result, sigma_nT),
    DOUBLE(fluxcal_vector_result, field_nT),
    SIZE(fluxcal_vector_result, samples),
    SIZE(fluxcal_vector_result, outliers),
    DOUBLE(fluxcal_vector_result, outlier_limit_nT),
    UINT(fluxcal_vector_result, iterations),
    UINT(fluxcal_vector_result, unobservable),
};

static const layout_struct layouts[] = {
    STRUCT(fluxcal_params, params),
    STRUCT(fluxcal_affine, affine),
    STRUCT(fluxcal_model_score, model_score),
    STRUCT(fluxcal_field_model, field_model),
    STRUCT(fluxcal_reference_log, reference_log),
    STRUCT(fluxcal_calibration, calibration),
    STRUCT(fluxcal_readings_check, readings_check),
    STRUCT(fluxcal_calibrate_options, calibrate_options),
    STRUCT(fluxcal_calibrate_result, calibrate_result),
    STRUCT(fluxcal_figures, figures),
    STRUCT(fluxcal_ekf_options, ekf_options),
    STRUCT(fluxcal_ekf_stats, ekf_stats),
    STRUCT(fluxcal_fit_options, fit_options),
    STRUCT(fluxcal_fit_result, fit_result),
    STRUCT(fluxcal_sim_options, sim_options),
    STRUCT(fluxcal_sim_columns, sim_columns),
    STRUCT(fluxcal_thermal_params, thermal_params),
    STRUCT(fluxcal_thermal_options, thermal_options),
    STRUCT(fluxcal_thermal_result, thermal_result),
    STRUCT(fluxcal_vector_options, vector_options),
    STRUCT(fluxcal_vector_result, vector_result),
};

const fluxcal_member *fluxcal_struct_layout(const char *struct_name, size_t *members, size_t *size)
{
    size_t i;
    for (i = 0; struct_name != NULL && i < sizeof layouts / sizeof layouts[0]; i++) {
        if (strcmp(layouts[i].name, struct_name) == 0) {
            if (members != NULL)
                *members = layouts[i].count;
            if (size != NULL)
                *size = layouts[i].size;
            return layouts[i].members;
        }
    }
    if (members != NULL)
        *members = 0;
    if (size != NULL)
        *size = 0;
    return NULL;
}
