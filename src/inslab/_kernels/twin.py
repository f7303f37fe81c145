"""Numba kernels of the direct simulation: truth, ideal computer, real computer + platform.

Layout of the packed vectors (all float64, SI):

- Earth vector ``E`` (see :data:`E_SIZE`): a, e2, eps (inverse-radii form), f, gravity code,
  constant gravity, gamma_e, k, m, GM, U, coriolis flag, gravity-projection flag.
- Leg table ``legs`` (n_legs, 9): t0, s0, sdot, th0, thdot, h0, hdot, cos th0, sin th0
  (inslab.motion).
- Error vector ``err`` (inslab.errors layout, :data:`inslab.errors.N_ERROR_PARAMS`).
- Ideal state (8): u11 u21 u31 u12 u22 u32 V_xi V_eta. Real state (11): the same + alpha x y z.
- Stage buffer ``stage_buf`` (chunk, stages, 8): a_xi, a_eta, a_zeta, hdot, h (truth at the
  stage time) and omega_xi, omega_eta, omega_zeta (the ideal computer's stage rate).
- Shared output rows (18): t, truth u (6), h, v'_xi, v'_eta, ideal state (8).
- Truth table ``tab`` (P_TRUTH + 1, n_sig + 6): forward differences of the truth signals
  (a_xi, a_eta, a_zeta, hdot, h [, cos chi, sin chi]) and of the true cosines (6) at the
  P_TRUTH + 1 nodes of the current truth step (:func:`truth_macro`).

The equations are those of ``docs/model.md``; the NumPy twin implements the same page
independently.

The kernels are built from one building block per formula, in modules named for what they hold:
the layouts (:mod:`inslab._kernels.layout`), the truth (:mod:`inslab._kernels.truth`: the
profile, the true trihedron by RK4 on its own coarse grid, the signals' interpolation, the
output rows), the computers (:mod:`inslab._kernels.computer`: the right-hand side and the step
on arrays, on registers and on a block's rows) and the member kernels
(:mod:`inslab._kernels.members`). This module holds the kernels of the truth and the ideal
computer (:func:`shared_chunk`) and of one whole run (:func:`twin_chunk`,
:func:`twin_chunk_rect`, the latter also compiled ahead of time: :mod:`inslab._kernels.aot`),
and re-exports every name of those modules (the kernels' callers and tests use them from here).

The truth (performance, ``docs/performance.md``): the true motion is smooth within a leg, so
it is integrated by RK4 on its own coarse grid (P_TRUTH steps of at most H_NODE_MAX per truth
step, each turning at most TURN_NODE_MAX) and its signals are interpolated to the computers'
step and stage times by the polynomial through the P_TRUTH + 1 nodes. A truth step never
spans a leg boundary nor a chunk boundary. The computers' Earth radius is updated by Newton
steps from its previous value (:func:`inslab._kernels.geodesy.earth_radius_newton`) instead
of a square root and two divisions per right-hand side.
"""
import numpy as np
from numba import njit

from inslab._kernels.computer import (  # noqa: F401  (re-exported)
    computer_rhs,
    earth_radius_newton,
    earth_radius_newton_start,
    earth_scalars,
    fma,
    gain_form,
    ideal_inputs,
    load8,
    load11,
    member_output,
    newton_init,
    noisy_factors,
    rect8,
    rect11,
    rhs_core,
    rk_combine,
    rk_work,
    stage_state,
    store8,
    store11,
    trihedron_rates,
)
from inslab._kernels.layout import (  # noqa: F401  (re-exported)
    CORIOLIS_FULL,
    CORIOLIS_NONE,
    CORIOLIS_TRANSPORT_ONLY,
    E_A,
    E_CORIOLIS,
    E_E2,
    E_EPS,
    E_F,
    E_GAMMA_E,
    E_GCONST,
    E_GKIND,
    E_GM,
    E_GPROJ,
    E_K,
    E_M,
    E_SIZE,
    E_U,
    ER_AZIMUTH,
    ER_BIAS,
    ER_CORR_GAIN,
    ER_DLAT,
    ER_DLON,
    ER_DRIFT,
    ER_DVX,
    ER_DVY,
    ER_I1_GAIN,
    ER_I1_OFF,
    ER_I2_GAIN,
    ER_I2_OFF,
    ER_SCALE,
    ER_TILT_X,
    ER_TILT_Y,
    ER_TRACK,
    GAIN_ENTRIES,
    N_ERR,
    N_IDEAL,
    N_REAL,
    N_SHARED_OUT,
    N_SIG,
    N_STAGE,
)
from inslab._kernels.members import (  # noqa: F401  (re-exported)
    _NC,
    _NE,
    _NS,
    _NW,
    _RQ,
    BLOCK,
    _block_member_step,
    _block_noise,
    _clone,
    _members_chunk,
    _members_chunk_rect,
    members_chunk,
    members_chunk_rect,
)
from inslab._kernels.truth import (  # noqa: F401  (re-exported)
    H_NODE_MAX,
    P_TRUTH,
    TURN_NODE_MAX,
    gravity,
    leg_index,
    macro_end,
    plane_inverse_radii,
    profile,
    relative_rates,
    shared_row,
    somigliana_gravity,
    sphere_gravity,
    stage_fractions,
    trihedron_inverse_radii,
    truth_buffers,
    truth_deriv,
    truth_interp,
    truth_macro,
    truth_rk4_step,
    truth_row_u,
    truth_signals,
    truth_signals_at,
    truth_step,
    write_shared_row,
)


def _shared_chunk(k0, k1, tau, ta, tb, tsub, m_sub, legs, E_true, truth_u, ileg_arr, ideal_x,
                  stage_buf, out_shared, decim):
    """Advance truth and the ideal computer over steps k0..k1-1; fill stage_buf and outputs.

    ``ta``/``tb`` the tableau; stage i is at t_k + (tsub[i] / m_sub) tau. ``ileg_arr[0]``
    carries the current leg index between chunks. The truth advances by truth steps
    (:func:`truth_macro`) and its signals are interpolated to the stage times.
    """
    ns = tb.shape[0]
    work, tab, node, sig, urow = truth_buffers(N_SIG)
    rq = np.empty(2)
    K, xs, om = rk_work(ns, N_IDEAL)
    zero_err, zero_om = ideal_inputs()
    cst = stage_fractions(tsub, m_sub)
    ileg = ileg_arr[0]
    left = decim - k0 % decim  # steps to the next output row (no integer division per step)
    kA = k0
    while kA < k1:
        ileg, kB, rest, sc = truth_step(kA, k1, tau, legs, ileg, E_true, truth_u, tab, node, work)
        if kA == k0:
            newton_init(E_true, ideal_x[2], tab[0, 4], rq)
        for k in range(kA, kB):
            row = k - k0
            for i in range(ns):
                stage_state(ideal_x, K, ta, i, tau, xs)
                truth_interp(tab, (k - kA + cst[i]) * sc, 0, N_SIG, sig)
                computer_rhs(xs, False, sig, E_true, zero_err, zero_om, K[i], om, rq)
                for n in range(N_SIG):
                    stage_buf[row, i, n] = sig[n]
                stage_buf[row, i, 5] = om[0]
                stage_buf[row, i, 6] = om[1]
                stage_buf[row, i, 7] = om[2]
            rk_combine(ideal_x, K, tb, tau)
            left -= 1
            if left == 0:
                left = decim
                shared_row(out_shared, k, tau, decim, tab, kA, kB, sc, truth_u, N_SIG, urow, legs, ileg, ideal_x)
        kA = kB
    ileg_arr[0] = ileg


def _twin_chunk(k0, k1, tau, ta, tb, tsub, m_sub, legs, E_true, E_comp, err, truth_u, ileg_arr,
                ideal_x, real_x, out_shared, out_real, decim):
    """One member: truth, ideal computer and real computer + platform in one step loop.

    The same equations as :func:`_shared_chunk` followed by :func:`_members_chunk`, without
    the stage buffer: the ideal and the real computer advance side by side, so their
    dependency chains overlap. ``out_real`` (n_out, 11) receives the real state.
    """
    ns = tb.shape[0]
    work, tab, node, sig, urow = truth_buffers(N_SIG)
    rq = np.empty(2)
    rqr = np.empty(2)
    K, xs, om = rk_work(ns, N_IDEAL)
    Kr, xrs, omr = rk_work(ns, N_REAL)
    zero_err, zero_om = ideal_inputs()
    cst = stage_fractions(tsub, m_sub)
    errg = gain_form(err)
    ileg = ileg_arr[0]
    left = decim - k0 % decim
    kA = k0
    while kA < k1:
        ileg, kB, rest, sc = truth_step(kA, k1, tau, legs, ileg, E_true, truth_u, tab, node, work)
        if kA == k0:
            newton_init(E_true, ideal_x[2], tab[0, 4], rq)
            newton_init(E_comp, real_x[2], tab[0, 4], rqr)
        for k in range(kA, kB):
            for i in range(ns):
                stage_state(ideal_x, K, ta, i, tau, xs)
                stage_state(real_x, Kr, ta, i, tau, xrs)
                truth_interp(tab, (k - kA + cst[i]) * sc, 0, N_SIG, sig)
                computer_rhs(xs, False, sig, E_true, zero_err, zero_om, K[i], om, rq)
                computer_rhs(xrs, True, sig, E_comp, errg, om, Kr[i], omr, rqr)
            rk_combine(ideal_x, K, tb, tau)
            rk_combine(real_x, Kr, tb, tau)
            left -= 1
            if left == 0:
                left = decim
                r = shared_row(out_shared, k, tau, decim, tab, kA, kB, sc, truth_u, N_SIG, urow, legs, ileg,
                               ideal_x)
                for n in range(N_REAL):
                    out_real[r, n] = real_x[n]
        kA = kB
    ileg_arr[0] = ileg


@njit(cache=True)
def twin_chunk_rect(k0, k1, tau, ta, tb, tsub, m_sub, legs, E_true, E_comp, err, truth_u, ileg_arr,
                    ideal_x, real_x, out_shared, out_real, decim):
    """:func:`twin_chunk` for the rectangle scheme (the arguments of twin_chunk; ``ta``,
    ``tb``, ``tsub``, ``m_sub`` are not read): the same equations and results bit for bit,
    with both computers' states in scalar variables (registers: the tuples of
    :func:`load8`, :func:`rect8`) across the step loop.
    """
    work, tab, node, sig, urow = truth_buffers(N_SIG)
    at, e2t, epst, Ut, cwt, cat, cbt, cct = earth_scalars(E_true)
    ac, e2c, epsc, Uc, cwc, cac, cbc, ccc = earth_scalars(E_comp)
    errg = gain_form(err)
    xi = load8(ideal_x)
    xr = load11(real_x)
    rt = 0.0
    qt = 0.0
    rc = 0.0
    qc = 0.0
    ileg = ileg_arr[0]
    left = decim - k0 % decim
    kA = k0
    while kA < k1:
        ileg, kB, rest, sc = truth_step(kA, k1, tau, legs, ileg, E_true, truth_u, tab, node, work)
        if kA == k0:
            rt, qt = earth_radius_newton_start(at, e2t, xi[2], tab[0, 4])
            rc, qc = earth_radius_newton_start(ac, e2c, xr[2], tab[0, 4])
        ax = tab[0, 0]
        ay = tab[0, 1]
        az = tab[0, 2]
        hd = tab[0, 3]
        h = tab[0, 4]
        for k in range(kA, kB):
            if not rest:
                truth_interp(tab, (k - kA + 0.0) * sc, 0, N_SIG, sig)
                ax = sig[0]
                ay = sig[1]
                az = sig[2]
                hd = sig[3]
                h = sig[4]
            re_t, rt, qt = earth_radius_newton(at, e2t, xi[2], h, rt, qt)
            d = rhs_core(xi[0], xi[1], xi[2], xi[3], xi[4], xi[5], xi[6], xi[7], 0.0, 0.0, 0.0, ax, ay, az, hd,
                         re_t, qt, epst, Ut, cwt, cat, cbt, cct, errg, 0, 1, 0.0, 0.0, 0.0, False)
            re_c, rc, qc = earth_radius_newton(ac, e2c, xr[2], h, rc, qc)
            e = rhs_core(xr[0], xr[1], xr[2], xr[3], xr[4], xr[5], xr[6], xr[7], xr[8], xr[9], xr[10], ax, ay,
                         az, hd, re_c, qc, epsc, Uc, cwc, cac, cbc, ccc, errg, 0, 1, d[11], d[12], d[13], True)
            xi = rect8(tau, d, xi)
            xr = rect11(tau, e, xr)
            left -= 1
            if left == 0:
                left = decim
                store8(ideal_x, xi)
                r = shared_row(out_shared, k, tau, decim, tab, kA, kB, sc, truth_u, N_SIG, urow, legs, ileg,
                               ideal_x)
                store11(out_real[r], xr)
        kA = kB
    store8(ideal_x, xi)
    store11(real_x, xr)
    ileg_arr[0] = ileg


# The single-member and shared kernels are serial (no prange): compiled without the parallel
# pipeline, which costs seconds of compilation (docs/performance.md).
shared_chunk = njit(cache=True)(_clone(_shared_chunk, "shared_chunk"))
twin_chunk = njit(cache=True)(_clone(_twin_chunk, "twin_chunk"))
