"""The mutant list: plausible bugs, one at a time, each with the tests meant to kill it.

Each :class:`Mutant` has one or more edits ``(file, anchor, old, new)``: ``file`` relative to
``src/``, ``anchor`` the function (``Class.method`` allowed; None = the whole file) whose body
must contain ``old`` exactly once. Anchors are function names plus a code fragment, so the
list survives refactors that move code around; when the fragment is gone the mutant is
reported as stale (update it), not run. ``fast`` marks the CI subset: mutants of plain-Python
modules (no numba recompilation), each killed in seconds. ``finding`` names the review
finding (docs/testing.md) the mutant demonstrates, when it does.
"""
from __future__ import annotations

from dataclasses import dataclass

TWIN_K = "inslab/_kernels/twin.py"
GEO_K = "inslab/_kernels/geographic.py"
GEO_NP = "inslab/mechanization/geographic_numpy.py"
ORTHO = "inslab/mechanization/orthodromic.py"

KVN = "tests/test_kernel_vs_numpy.py::test_kernel_matches_numpy_twin_all_factors_manoeuvre"
KVN_SWITCH = "tests/test_kernel_vs_numpy.py::test_kernel_matches_numpy_twin_model_switches"
GEO_TWIN = "tests/test_geographic.py::test_kernel_equals_numpy_twin"


@dataclass(frozen=True)
class Mutant:
    name: str
    category: str
    edits: tuple          # ((file, anchor, old, new), ...)
    tests: tuple
    fast: bool = False
    finding: str = ""

    @property
    def file(self) -> str:
        return self.edits[0][0]


M = Mutant
MUTANTS = (
    # -- a sign flipped in each equation block -------------------------------------------------
    M("truth_poisson_sign", "sign", ((TWIN_K, "truth_deriv", "du[o + 2] = wy * u[o] - wx * u[o + 1]",
                                      "du[o + 2] = wy * u[o] + wx * u[o + 1]"),), (KVN,)),
    M("truth_signals_W_sign", "sign", ((TWIN_K, "truth_signals", "out[0] = Vdx + Wx - gx",
                                        "out[0] = Vdx - Wx - gx"),), (KVN,)),
    M("rhs_poisson_sign", "sign", ((TWIN_K, "rhs_core", "return (-ry * u31, rx * u31,",
                                    "return (-ry * u31, -rx * u31,"),), (KVN,)),
    # -W_x = U u31 V_eta - w_eta hdot (+ the Coriolis part): the sign of its hdot term
    M("rhs_velocity_W_sign", "sign", ((TWIN_K, "rhs_core", "- hd * (cw * wy - cc * u21)",
                                       "+ hd * (cw * wy - cc * u21)"),), (KVN,)),
    M("rhs_accelerometer_tilt_sign", "sign", ((TWIN_K, "rhs_core", "(ax + alz * ay - aly * az)",
                                               "(ax + alz * ay + aly * az)"),), (KVN,)),
    M("rhs_platform_sign", "sign", ((TWIN_K, "rhs_core", "- (oy * alz - oz * aly)",
                                     "+ (oy * alz - oz * aly)"),), (KVN,)),
    M("rhs_gravity_projection_sign", "sign", ((TWIN_K, "rhs_core", "fx = u31 * (ca * Vy + cbre * u11)",
                                               "fx = u31 * (ca * Vy - cbre * u11)"),), (KVN,)),
    M("gravity_somigliana_sign", "sign",
      (("inslab/_kernels/geodesy.py", "somigliana_gravity", "g0 = gamma_e * (1.0 + k * s2)",
        "g0 = gamma_e * (1.0 - k * s2)"),),
      ("tests/test_earth.py::test_normal_gravity_free_air_gradient", KVN)),
    M("twin_gravity_somigliana_sign", "sign",
      (("inslab/mechanization/numpy_twin.py", "_Gravity.__call__", "g0 = self.gamma_e * (1.0 + self.k * s2)",
        "g0 = self.gamma_e * (1.0 - self.k * s2)"),),
      ("tests/test_numpy_twin.py::test_truth_accelerations_are_the_specific_force_of_the_truth_path",),
      finding="8"),
    M("geo_platform_sign", "sign", ((GEO_K, "geo_rhs", "- (ry * alz - rz * aly)", "+ (ry * alz - rz * aly)"),),
      (GEO_TWIN,)),
    M("geo_exact_transposed_cosines", "swapped axis",
      # the exact platform's accelerometers fed C_GP f (the transpose) instead of C_PG f
      ((GEO_K, "geo_rhs", "px = c[0] * fE + c[1] * fN + c[2] * fU\n            py = c[3] * fE + c[4] * fN + c[5] * fU",
        "px = c[0] * fE + c[3] * fN + c[6] * fU\n            py = c[1] * fE + c[4] * fN + c[7] * fU"),),
      ("tests/test_geographic_exact.py::test_thirty_degree_tilt_is_a_pendulum_with_the_elliptic_period",)),
    M("geo_azimuth_correction_sign_in_kernel_and_twin", "sign",
      ((GEO_K, "geo_rhs", "pU = vE * tp / rn", "pU = -vE * tp / rn"),
       (GEO_NP, "rates", "vE * math.tan(phi) / rn", "-vE * math.tan(phi) / rn")),
      # on the meridian V_E tg(phi) acts only through the real computer's v_E error (enough to
      # kill it, measured); the truth-following cruise at 45 deg catches it directly
      ("tests/test_geographic_motion.py::test_meridian_flight_north_same_errors",
       "tests/test_geographic.py::test_cruise_no_errors_follows_truth"), finding="2"),
    M("linear_B_correction_gain_sign", "sign",
      (("inslab/errormodel/linear.py", "B", "= c.om[..., i]", "= -c.om[..., i]"),),
      ("tests/test_closed_forms_independent.py::test_linear_schuler_closed_form_equals_the_classical_derivation",),
      finding="4"),
    M("closed_form_psi_sign", "sign",
      (("inslab/errormodel/closed_forms.py", "psi_solution", "E = I - np.sin(ut) * C", "E = I + np.sin(ut) * C"),),
      ("tests/test_closed_forms_independent.py::test_psi_solution_equals_the_matrix_exponential",), finding="4"),
    M("motion_climb_sign", "sign",
      (("inslab/motion.py", "plan_motion", "rows.append((t, s, sdot, th, thdot, h, leg.climb_rate))",
        "rows.append((t, s, sdot, th, thdot, h, -leg.climb_rate))"),),
      ("tests/test_motion_semantics.py",), finding="1"),
    M("motion_speed_ramp_sign", "sign",
      (("inslab/motion.py", "plan_motion", "else (leg.speed - s) / d", "else (s - leg.speed) / d"),),
      ("tests/test_motion_semantics.py",), finding="1"),
    # -- the turn sign --------------------------------------------------------------------------
    M("motion_turn_sign", "turn sign",
      (("inslab/motion.py", "plan_motion", "thdot = leg.turn / d", "thdot = -leg.turn / d"),),
      ("tests/test_motion_semantics.py",), fast=True, finding="1"),
    M("profile_turn_sign", "turn sign", ((TWIN_K, "profile", "vdy = -sd * sn - s * c * thd",
                                          "vdy = -sd * sn + s * c * thd"),), (KVN,)),
    # -- degrees for radians --------------------------------------------------------------------
    M("classical_deg_for_rad", "deg for rad",
      (("inslab/errormodel/closed_forms.py", "classical", "u11, u21 = math.cos(lat) * cc, math.cos(lat) * sc",
        "u11, u21 = math.cos(math.degrees(lat)) * cc, math.cos(math.degrees(lat)) * sc"),),
      ("tests/test_closed_forms_independent.py::test_classical_forms_off_the_equator",), finding="4"),
    M("sphere_estimate_deg_for_rad", "deg for rad",
      (("inslab/studies/sphere.py", "schuler_estimate", "u11 = math.cos(lat) * math.cos(math.radians(track_deg))",
        "u11 = math.cos(lat) * math.cos(track_deg)"),),
      ("tests/test_studies.py::test_sphere",), finding="3"),
    # -- a missing cos(phi) ---------------------------------------------------------------------
    M("east_error_missing_cos_phi", "missing cos phi",
      ((ORTHO, "output_columns", "n_r = (_g.prime_vertical_radius(ell.a, ell.e2, sl) + h) * np.cos(lat)",
        "n_r = (_g.prime_vertical_radius(ell.a, ell.e2, sl) + h)"),),
      ("tests/test_factors.py::test_longitude_error_stays_constant_at_rest",), fast=True),
    M("classical_azimuth_missing_cos_phi", "missing cos phi",
      (("inslab/errormodel/closed_forms.py", "classical", "+ U * u11 * e.azimuth", "+ U * cc * e.azimuth"),),
      ("tests/test_closed_forms_independent.py::test_classical_forms_off_the_equator",), finding="4"),
    M("geo_lambda_missing_cos_phi_in_kernel_and_twin", "missing cos phi",
      ((GEO_K, "geo_rhs", "(vE / (rn * cp))", "(vE / rn)"),
       (GEO_NP, "rhs", "vE / (rn * math.cos(phi))", "vE / rn")),
      ("tests/test_geographic_motion.py::test_meridian_flight_north_same_errors",), finding="2"),
    # -- a factor of 2 --------------------------------------------------------------------------
    M("truth_rk4_weight", "factor of 2", ((TWIN_K, "truth_rk4_step", "(k1[n] + 2.0 * k2[n] + 2.0 * k3[n] + k4[n])",
                                           "(k1[n] + k2[n] + 2.0 * k3[n] + k4[n])"),), (KVN,)),
    M("coriolis_part_factor_2", "factor of 2",
      # the Coriolis part 2 U x v' (removed by coriolis="transport_only") doubled: it enters the
      # computers only through earth_scalars' coefficients ca, cb, cc
      ((TWIN_K, "earth_scalars", "(cw - 2.0 * ct) * U, (cg - 2.0 * ct) * U * U, 2.0 * ct * U",
        "(cw - 4.0 * ct) * U, (cg - 4.0 * ct) * U * U, 4.0 * ct * U"),),
      (KVN_SWITCH,)),
    M("classical_schuler_factor_2", "factor of 2",
      (("inslab/errormodel/closed_forms.py", "classical.channel", "nu = math.sqrt(g / radius)",
        "nu = math.sqrt(2.0 * g / radius)"),),
      ("tests/test_closed_forms_independent.py::test_classical_forms_match_the_direct_model_on_the_ellipsoid",),
      finding="4"),
    # -- a swapped axis -------------------------------------------------------------------------
    M("accel_scale_axis_swap", "swapped axis",
      ((TWIN_K, "rhs_core", "mx = err[j0 + ER_SCALE * js]", "mx = err[j0 + (ER_SCALE + 1) * js]"),
       (TWIN_K, "rhs_core", "my = err[j0 + (ER_SCALE + 1) * js]", "my = err[j0 + ER_SCALE * js]")), (KVN,)),
    M("linear_initial_tilt_axis_swap", "swapped axis",
      (("inslab/errormodel/linear.py", "initial_matrix",
        'G[..., 2, o["tilt"]] = 1.0\n    G[..., 3, o["tilt"] + 1] = 1.0',
        'G[..., 2, o["tilt"] + 1] = 1.0\n    G[..., 3, o["tilt"]] = 1.0'),),
      ("tests/test_closed_forms_independent.py::test_linear_schuler_closed_form_equals_the_classical_derivation",),
      fast=True, finding="4"),
    M("geo_int2_gain_axis_swap_in_kernel_and_twin", "swapped axis",
      ((GEO_K, "geo_rhs", "dx[0] = (1.0 + err[ER_I2_GAIN + 1]) * (vN / rm)", "dx[0] = (1.0 + err[ER_I2_GAIN]) * (vN / rm)"),
       (GEO_K, "geo_rhs", "dx[1] = (1.0 + err[ER_I2_GAIN]) * (vE", "dx[1] = (1.0 + err[ER_I2_GAIN + 1]) * (vE"),
       (GEO_NP, "rhs", "dphi = (1.0 + self.k2[1])", "dphi = (1.0 + self.k2[0])"),
       (GEO_NP, "rhs", "dlam = (1.0 + self.k2[0])", "dlam = (1.0 + self.k2[1])")),
      ("tests/test_geographic_motion.py::test_equator_flight_east_same_errors",), finding="2"),
    M("i21_study_int2_gain_unswapped", "swapped axis",
      (("inslab/studies/i21.py", "rotate_to_geographic",
        "integrator2_gain=(errors.integrator2_gain[1], errors.integrator2_gain[0]) if right else zero2",
        "integrator2_gain=errors.integrator2_gain if right else zero2"),),
      ("tests/test_geographic_motion.py::test_study_mapping_at_90_degrees_is_the_equator_geometry",),
      fast=True, finding="3"),
    M("errors_from_orthodromic_scale_unswapped", "swapped axis",
      (("inslab/mechanization/geographic.py", "errors_from_orthodromic", "accel_scale=gain(errors.accel_scale)",
        "accel_scale=errors.accel_scale"),),
      ("tests/test_geographic_motion.py::test_meridian_flight_north_same_errors",), finding="2"),
    # -- an off-by-one stage index --------------------------------------------------------------
    M("members_stage_off_by_one", "off-by-one stage",
      ((TWIN_K, "_members_chunk", "sg = stage_buf[row, i]", "sg = stage_buf[row, max(i - 1, 0)]"),),
      ("tests/test_batch_schemes.py",), finding="6"),
    M("shared_stage_substep_off_by_one", "off-by-one stage",
      # the truth signals of the previous stage's time (the stage buffer of every member)
      ((TWIN_K, "_shared_chunk", "truth_interp(tab, (k - kA + cst[i]) * sc",
        "truth_interp(tab, (k - kA + cst[max(i - 1, 0)]) * sc"),),
      ("tests/test_batch_schemes.py",), finding="6"),
    M("twin_chunk_stage_off_by_one", "off-by-one stage",
      ((TWIN_K, "_twin_chunk", "truth_interp(tab, (k - kA + cst[i]) * sc",
        "truth_interp(tab, (k - kA + cst[max(i - 1, 0)]) * sc"),), (KVN,)),
    # the one-stage fused kernel has no stage index: its step index off by one instead (the
    # signals of the step's end, t_(k+1), where the rectangle scheme takes those of t_k)
    M("twin_chunk_rect_step_off_by_one", "off-by-one stage",
      ((TWIN_K, "twin_chunk_rect", "truth_interp(tab, (k - kA + 0.0) * sc",
        "truth_interp(tab, (k - kA + 1.0) * sc"),), (KVN,)),
    # -- a unit in the report ---------------------------------------------------------------------
    M("report_coriolis_note_km", "unit in the report",
      (("inslab/report/content.py", "_coriolis_note", 'km = d["radial_max_m"][i] / 1e3', 'km = d["radial_max_m"][i]'),),
      ("tests/test_report.py::test_report_numbers_are_the_studies_numbers",), finding="5"),
    M("report_table_digits", "unit in the report",
      (("inslab/report/content.py", "_fmt_cell", "return num(v, 4, lang), False", "return num(v * 1e3, 4, lang), False"),),
      ("tests/test_report.py::test_report_numbers_are_the_studies_numbers",), finding="5"),
    M("coriolis_conclusion_km", "unit in the report",
      (("inslab/studies/coriolis.py", "_conclude", "f\"{C.en(rows['radial_max_m'][p] / 1e3)} km within the run",
        "f\"{C.en(rows['radial_max_m'][p])} km within the run"),),
      ("tests/test_studies.py::test_coriolis",), finding="5"),
    # -- the review's other findings ------------------------------------------------------------
    M("report_swallows_study_failure", "finding",
      (("inslab/report/content.py", "_run_studies", "except StudyUnavailable as exc:", "except Exception as exc:"),),
      ("tests/test_report.py::test_a_failing_study_fails_the_report",), fast=True, finding="5"),
    M("factors_nan_row", "finding",
      (("inslab/studies/factors.py", "run", 'rows["linear_rel_diff"].append(max(',
        'rows["linear_rel_diff"].append(float("nan") if f.number == "6" else max('),),
      ("tests/test_studies.py::test_factors",), finding="9"),
    M("day_fit_seeded_with_U", "finding",
      (("inslab/studies/day.py", "measure_periods", "[w3_0, -w3_0, w1, w2]", "[C.U, -C.U, w1, w2]"),),
      ("tests/test_studies.py::test_day_period_measurement_is_not_seeded_with_the_answer",), fast=True, finding="10"),
    M("closed_form_psi_rodrigues_sign", "sign",
      (("inslab/errormodel/closed_forms.py", "psi_solution", "E = I - np.sin(ut) * C + (1.0 - np.cos(ut)) * C2",
        "E = I - np.sin(ut) * C - (1.0 - np.cos(ut)) * C2"),),
      ("tests/test_closed_forms_independent.py::test_psi_solution_equals_the_matrix_exponential",), finding="4"),
    M("latitude_effect_sign", "finding",
      ((ORTHO, "initial_states", "ex, ey = _earth_rotation_velocity(u6, h0, E_comp)",
        "ex, ey = _earth_rotation_velocity(truth, h0, E_comp)"),),
      ("tests/test_factors.py::test_latitude_error_starts_at_r_dphi",), finding="7"),
    M("latitude_error_sign", "sign",
      ((ORTHO, "initial_states", "u6 = _columns12(st.latitude + err[o[\"position\"]]",
        "u6 = _columns12(st.latitude - err[o[\"position\"]]"),),
      ("tests/test_factors.py::test_latitude_error_starts_at_r_dphi",), fast=True, finding="7"),
    # -- the geographic linear error model (tests/test_geographic_errormodel.py) ---------------
    M("geo_linear_tilt_sign", "sign",
      (("inslab/errormodel/geographic_linear.py", "F", "Fm[..., 3, 4] = fU", "Fm[..., 3, 4] = -fU"),),
      ("tests/test_geographic_errormodel.py::test_hand_F_B_f_equal_the_sympy_jacobians",
       "tests/test_geographic_errormodel.py::test_foucault_closed_form_is_the_linear_solution_24h")),
    M("geo_linear_coriolis_sign", "sign",
      (("inslab/errormodel/geographic_linear.py", "_Terms.__init__", "dC[..., 1, 1] += wU", "dC[..., 1, 1] -= wU"),),
      ("tests/test_geographic_errormodel.py::test_hand_F_B_f_equal_the_sympy_jacobians",
       "tests/test_geographic_errormodel.py::test_foucault_closed_form_is_the_linear_solution_24h")),
    M("geo_covariance_accel_noise_rows", "swapped axis",
      (("inslab/errormodel/models.py", None, '"geographic", GL.STATE, (4, 5, 6), (2, 3),',
        '"geographic", GL.STATE, (4, 5, 6), (0, 1),'),),
      ("tests/test_geographic_errormodel.py::test_geographic_covariance_against_monte_carlo",)),
    # -- the noise generator and the blocked kernel's noise (inslab/noise.py, inlined into twin)
    M("noise_cos_quadrant_sign", "sign",
      (("inslab/noise/generator.py", "_cos_sin32", "sign_c = np.uint32(np.uint32(t ^ np.uint32(t << _ONE_32)) & _Q2_32)",
        "sign_c = np.uint32(t & _Q2_32)"),),
      ("tests/test_noise.py::test_kernel_generator_equals_numpy_implementation",)),
    M("noise_block_arw_wrong_normal", "swapped axis",
      (("inslab/noise/blocked.py", "block_terms", "e = float(_w(WA, WB, CH_GYRO, L, n))",
        "e = float(_w(WA, WB, CH_GYRO + 1, L, n))"),),
      ("tests/test_noise.py::test_kernel_with_noise_matches_numpy_twin",)),
    M("noise_block_fill_ignore_first_pair", "off by one",
      (("inslab/noise/blocked.py", "block_fill", "o = p0 * BLOCK_STEPS * B", "o = 0 * BLOCK_STEPS * B"),),
      ("tests/test_noise.py::test_kernel_with_noise_matches_numpy_twin",)),
    M("noise_innovations_gain_without_phi", "missing factor",
      (("inslab/noise/discretisation.py", "_innovations", "gn = phi * pn / sdn", "gn = pn / sdn"),),
      ("tests/test_noise.py::test_innovations_form_has_exactly_the_autocovariance_of_white_plus_gauss_markov",
       "tests/test_noise.py::test_innovations_form_has_the_law_of_white_plus_gauss_markov_plus_random_walk")),
    M("noise_innovations_start_at_sigma", "wrong initial state",
      (("inslab/noise/discretisation.py", "_innovations", "gn / math.sqrt(one_m_phi2) * unit", "math.sqrt(sn) * unit"),),
      ("tests/test_noise.py::test_innovations_form_has_the_law_of_white_plus_gauss_markov_plus_random_walk",)),

    # -- issue 29: the studies' derived numbers (tests/test_studies_printed_*.py) -----------------
    M("day_foucault_period_cos_lat", "wrong trig function",
      (("inslab/studies/day.py", "run", "2 * math.pi / (C.U * abs(math.sin(lat)))",
        "2 * math.pi / (C.U * abs(math.cos(lat)))"),),
      ("tests/test_studies_printed_day.py::test_day_theory_periods_at_two_latitudes",), fast=True),
    M("i21_route_track_deg_as_rad", "deg for rad",
      (("inslab/studies/i21.py", "run", 'chi0 = math.radians(float(ro.columns["track_deg"][0]))',
        'chi0 = float(ro.columns["track_deg"][0])'),),
      ("tests/test_studies_printed_i21.py::test_polar_rows_against_hand_rotated_runs",)),
    M("i21_rotation_rad_as_deg", "deg for rad",
      (("inslab/studies/i21.py", "rotate_to_geographic", "s, c = math.sin(chi0), math.cos(chi0)",
        "s, c = math.sin(math.radians(chi0)), math.cos(math.radians(chi0))"),),
      ("tests/test_studies_printed_i21.py::test_geographic_factor_response_on_tracks_off_zero",)),
    M("alignment_allowable_bias_sin_for_tan", "wrong trig function",
      (("inslab/studies/alignment_budget.py", "_allowables", "LIMIT * g / math.tan(phi)", "LIMIT * g / math.sin(phi)"),),
      ("tests/test_studies_printed_rest.py::test_alignment_allowables_are_the_closed_forms",)),
    M("sphere_R1_is_the_equatorial_radius", "finding",
      (("inslab/studies/sphere.py", "radius_of", '"R1": ell.mean_radius', '"R1": ell.a'),),
      ("tests/test_studies_printed_rest.py::test_sphere_radii_and_conclusions",)),
    M("gravity_projection_radius_a", "finding",
      (("inslab/studies/gravity.py", "g_projection", "k = ell.omega ** 2 * re", "k = ell.omega ** 2 * ell.a"),),
      ("tests/test_studies_printed_biases.py::test_gravity_cells_against_the_bias_closed_forms",)),
    M("coriolis_estimate_without_2", "factor of 2",
      (("inslab/studies/coriolis.py", "run", 'rows["estimate_peak_m"].append(2.0 * w / nu2)',
        'rows["estimate_peak_m"].append(w / nu2)'),),
      ("tests/test_studies_printed_biases.py::test_coriolis_cells_against_the_bias_closed_forms",)),
    M("noise_budget_half_not_root_half", "unit / discretisation",
      (("inslab/studies/noise_budget.py", "allowable_noise", "v / math.sqrt(len(kinds))", "v / len(kinds)"),),
      ("tests/test_studies_printed_rest.py::test_noise_budget_numbers",)),
    # -- alignment (inslab/alignment): loops, modes, double gyrocompassing, hand-off --------------
    M("align_pair_natural_frequency_without_zeta", "missing factor",
      (("inslab/alignment/design.py", "pair_poly", "wn = 1.0 / (damping * time_constant)", "wn = 1.0 / time_constant"),),
      ("tests/test_alignment.py::test_measured_levelling_time_constant_and_damping",)),
    M("align_gyrocompass_azimuth_sin_for_tan", "wrong trig function",
      (("inslab/alignment/closed_forms.py", "gyrocompass_azimuth", "math.tan(lat) * a_e / g", "math.sin(lat) * a_e / g"),),
      ("tests/test_alignment.py::test_gyrocompass_azimuth_closed_form",)),
    M("align_double_slew_full_difference", "factor of 2",
      (("inslab/alignment/run.py", "run_members", "_slew_azimuth(x, 0.5 * D, exact)", "_slew_azimuth(x, D, exact)"),),
      ("tests/test_alignment.py::test_double_gyrocompassing_removes_constant_east_drift_and_bias",)),
    M("align_double_residual_full_turn_error", "factor of 2",
      (("inslab/alignment/closed_forms.py", "double_gyrocompass_residual", "return 0.5 * turn_error + ",
        "return turn_error + "),),
      ("tests/test_alignment.py::test_double_gyrocompassing_residual_turn_error_and_drift_change",)),
    M("align_mode_duration_without_last_stage", "off by one",
      (("inslab/alignment/modes.py", "Mode.duration", "return sum(s.duration for s in self.stages)",
        "return sum(s.duration for s in self.stages[:-1])"),),
      ("tests/test_alignment.py::test_modes_registry_and_sheet_durations",)),
    M("align_handoff_compensation_sign", "sign",
      (("inslab/alignment/handoff.py", "navigation_errors_after", "nav[:, o + 1] += d_e * np.cos(chi_c)",
        "nav[:, o + 1] -= d_e * np.cos(chi_c)"),),
      # first aimed at test_alignment_covariance.py::test_compensation_removes_the_east_drift
      # (track 90 deg: cos chi = 0, the mutated term is zero there): survived; the tests at 23 deg kill it
      ("tests/test_alignment_noise.py::test_compensated_east_drift_leaves_at_most_a_tenth_of_the_radial_error",
       "tests/test_alignment_noise.py::test_navigation_goes_on_in_the_second_position_with_the_compensated_drift")),
    M("align_linear_bumpless_sign", "sign",
      (("inslab/alignment/linear.py", "bumpless_map", "x[6] = (-c_old[0] - K2 * x[4]) / K3",
        "x[6] = (c_old[0] - K2 * x[4]) / K3"),),
      ("tests/test_alignment.py::test_linear_model_agrees_with_direct_simulation",)),
    M("align_cov_end_drift_estimate_without_half", "factor of 2",
      (("inslab/alignment/covariance.py", "end_matrix", "E[3, I_MEMORY] = -0.5 * U * math.cos(lat)",
        "E[3, I_MEMORY] = -U * math.cos(lat)"),),
      ("tests/test_alignment_covariance.py::test_compensation_removes_the_east_drift",)),
    # -- noise (inslab/noise.py): discretisation, generator, streams ------------------------------
    M("noise_rrw_step_without_sqrt", "unit / discretisation",
      (("inslab/noise/discretisation.py", "pack", "p[P_RRW + i] = noise.gyro_rrw[i] * math.sqrt(tau)",
        "p[P_RRW + i] = noise.gyro_rrw[i] * tau"),),
      ("tests/test_noise.py::test_discrete_statistics_are_exact_at_the_step",)),
    M("noise_member_keys_ignore_first", "off by one",
      (("inslab/noise/generator.py", "member_keys", "spawn_key=(first + j, NOISE_SPAWN_TAG)", "spawn_key=(j, NOISE_SPAWN_TAG)"),),
      ("tests/test_noise.py::test_member_keys_follow_the_per_member_seed_sequence",)),
    # -- covariance: Van Loan, sensitivities, budget shares ---------------------------------------
    M("cov_van_loan_phi_untransposed", "swapped axis",
      (("inslab/errormodel/_propagation.py", "van_loan", "Phi = E[n:, n:].T", "Phi = E[n:, n:]"),),
      ("tests/test_covariance.py::test_van_loan_integrated_white_noise",)),
    M("cov_share_of_sigma_not_variance", "unit / discretisation",
      (("inslab/errormodel/covariance_sources.py", "VarianceTable.share", "return np.divide(v, tot, out=np.zeros_like(v), where=tot > 0)",
        "return np.divide(np.sqrt(v), np.sqrt(tot), out=np.zeros_like(v), where=tot > 0)"),),
      ("tests/test_covariance.py::test_budget_shares_add_up_to_one",)),
    M("budget_variance_of_sigma_not_sigma2", "unit / discretisation",
      (("inslab/studies/budget.py", "Contributions.variance", "s2 = np.asarray(sigma, dtype=float) ** 2",
        "s2 = np.asarray(sigma, dtype=float)"),),
      # first aimed at test_two_sources_two_figures_closed_form (allocate() alone): survived; the
      # KKT test checks the binding figures' ratios at the allocation through Contributions
      ("tests/test_budget.py::test_kkt_of_the_802m_allocation",)),
    # -- the lab's API: units, quantity parsing, the values plotted --------------------------------
    M("units_ppm_reciprocal_multiplied", "unit / discretisation",
      (("inslab/units.py", "_magnitude_in", "return mag / r", "return mag * r"),),
      ("tests/test_config.py::test_parse_quantity",)),
    M("units_from_si_mass_times_g", "unit / discretisation",
      (("inslab/units.py", "from_si", "Q_(si_value / STANDARD_GRAVITY, \"gram\")", "Q_(si_value * STANDARD_GRAVITY, \"gram\")"),),
      ("tests/test_config.py::test_format_quantity",)),
    M("lab_spec_series_in_si", "unit in the report",
      (("inslab/lab/service.py", "spec_lines", "derived[name] = si * _per_si(unit)", "derived[name] = si"),),
      ("tests/test_lab_api.py::test_spec_lines_follow_the_802m_figures",)),
    # -- the distributed runs: seeds, merges ------------------------------------------------------
    M("batch_mc_errors_ignore_start", "off by one",
      (("inslab/batch/members.py", "monte_carlo_errors", "member_generator(seed, start + i)", "member_generator(seed, i)"),),
      ("tests/test_distributed.py::test_member_draws_depend_only_on_seed_and_index",)),
    M("batch_noise_keys_restart_per_chunk", "off by one",
      (("inslab/batch/members.py", "MonteCarloMembers.noise_keys", "return member_keys(self.seed, i1 - i0, i0)",
        "return member_keys(self.seed, i1 - i0)"),),
      ("tests/test_distributed.py::test_streamed_members_keep_their_noise_whatever_the_chunk_and_worker",)),
    M("stats_merge_without_cross_term", "missing factor",
      (("inslab/stats.py", "merge_moments", "m2 = m2_a + m2_b + delta * delta * (n_a * n_b / n)", "m2 = m2_a + m2_b"),),
      ("tests/test_stats.py::test_merge_moments_equals_the_moments_of_the_union",)),
    M("dask_executor_stops_submitting", "finding",
      (("inslab/distributed.py", "DaskExecutor.map_unordered", "fut.release()\n            submit()", "fut.release()"),),
      ("tests/test_distributed.py::test_same_bits_in_process_on_a_cluster_and_for_any_chunk",)),
)
