/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Not libfluxcal: every name libfluxcal 1 exports, as a stub, under a
 * version number of 2.0.0. The binding must refuse it. */
#define STUB(name)                                                                                 \
    int name(void);                                                                                \
    int name(void)                                                                                 \
    {                                                                                              \
        return 0;                                                                                  \
    }
unsigned int fluxcal_version_number(void);
unsigned int fluxcal_version_number(void)
{
    return 20000;
}
const char *fluxcal_version_string(void);
const char *fluxcal_version_string(void)
{
    return "2.0.0";
}
STUB(fluxcal_calibrate)
STUB(fluxcal_calibrate_options_init)
STUB(fluxcal_calibrate_outliers)
STUB(fluxcal_calibrate_result_init)
STUB(fluxcal_calibrate_workspace_size)
STUB(fluxcal_correct)
STUB(fluxcal_correct_n)
STUB(fluxcal_coverage)
STUB(fluxcal_coverage_cell)
STUB(fluxcal_coverage_cell_bounds)
STUB(fluxcal_ekf_count)
STUB(fluxcal_ekf_covariance)
STUB(fluxcal_ekf_estimate)
STUB(fluxcal_ekf_get_stats)
STUB(fluxcal_ekf_calibration)
STUB(fluxcal_ekf_init)
STUB(fluxcal_ekf_options_init)
STUB(fluxcal_ekf_stats_init)
STUB(fluxcal_ekf_update)
STUB(fluxcal_ekf_update_n)
STUB(fluxcal_ekf_workspace_size)
STUB(fluxcal_evaluate)
STUB(fluxcal_figures_init)
STUB(fluxcal_fit)
STUB(fluxcal_fit_options_init)
STUB(fluxcal_fit_result_init)
STUB(fluxcal_fit_workspace_size)
STUB(fluxcal_forward)
STUB(fluxcal_forward_n)
STUB(fluxcal_params_check)
STUB(fluxcal_params_from_vector)
STUB(fluxcal_params_identity)
STUB(fluxcal_params_paper_table1)
STUB(fluxcal_params_to_affine)
STUB(fluxcal_igrf)
STUB(fluxcal_decimal_year)
STUB(fluxcal_reference_at)
STUB(fluxcal_model_held)
STUB(fluxcal_model_name)
STUB(fluxcal_vector_correct_n)
STUB(fluxcal_vector_fit)
STUB(fluxcal_vector_options_init)
STUB(fluxcal_vector_outliers)
STUB(fluxcal_vector_result_init)
STUB(fluxcal_thermal_at)
STUB(fluxcal_thermal_correct_n)
STUB(fluxcal_thermal_fit)
STUB(fluxcal_thermal_options_init)
STUB(fluxcal_thermal_outliers)
STUB(fluxcal_thermal_result_init)
STUB(fluxcal_params_to_vector)
STUB(fluxcal_sim_init)
STUB(fluxcal_sim_options_init)
STUB(fluxcal_sim_read)
STUB(fluxcal_sim_columns_init)
STUB(fluxcal_sim_read_columns)
STUB(fluxcal_sim_workspace_size)
STUB(fluxcal_status_name)
STUB(fluxcal_strerror)
STUB(fluxcal_calibrate_workspace_size_for)
STUB(fluxcal_calibration_check)
STUB(fluxcal_calibration_correct_n)
STUB(fluxcal_calibration_evaluate)
STUB(fluxcal_calibration_init)
STUB(fluxcal_calibration_needs_temperature)
STUB(fluxcal_kind_name)
STUB(fluxcal_method_name)
STUB(fluxcal_param_name)
STUB(fluxcal_reference_name)
STUB(fluxcal_stop_name)
