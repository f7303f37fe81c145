"""Numba kernel of the direct simulation of the I-21-type INS (geographic trihedron, ENU).

The truth is the orthodromic one of :mod:`inslab._kernels.twin` (same leg table, same true
cosines integrated by RK4, same apparent accelerations a_xi, a_eta, a_zeta); the true
apparent acceleration is rotated into the geographic trihedron by the true track angle chi
(xi = cos chi N + sin chi E, eta = sin chi N - cos chi E):

    f_E = a_xi sin chi - a_eta cos chi,   f_N = a_xi cos chi + a_eta sin chi,   f_U = a_zeta.

Layout (all float64, SI):

- Earth vectors ``E_true`` / ``E_comp``: the packed layout of :mod:`inslab._kernels.twin`
  (``eps`` and the gravity-projection flag are not used by the geographic computer).
- Ideal state (4): phi, lambda, v_E, v_N. Real state (7): the same + alpha_x, alpha_y,
  alpha_z (platform axes x east, y north, z up); with the exact platform model (8): the same
  four + the unit quaternion q0 q1 q2 q3 of the platform relative to the geographic trihedron
  (R(q) = C_GP; its building blocks are :mod:`inslab._kernels.exact_platform`'s).
- Truth signal rows (7): a_xi, a_eta, a_zeta, hdot, h, cos chi, sin chi.
- Shared output rows (14): t, truth u (6), h, v'_xi, v'_eta, ideal state (4).

Equations: ``docs/theory/i21.md``; the plain NumPy twin is
:mod:`inslab.mechanization.geographic_numpy`.
"""
import numpy as np
from numba import njit

from inslab._kernels.computer import ideal_inputs, member_output, noisy_factors, rk_combine, rk_work, stage_state
from inslab._kernels.layout import (
    E_A,
    E_CORIOLIS,
    E_E2,
    E_U,
    ER_BIAS,
    ER_CORR_GAIN,
    ER_DRIFT,
    ER_I1_GAIN,
    ER_I1_OFF,
    ER_I2_GAIN,
    ER_I2_OFF,
    ER_SCALE,
)
from inslab._kernels.truth import shared_row, stage_fractions, truth_buffers, truth_interp, truth_step
from inslab._kernels.exact_platform import normalise_quaternion, platform_from_trihedron, quaternion_rate
from inslab.noise import N_STEP_CHANNELS as N_NOISE_CHANNELS

N_GIDEAL = 4
N_GREAL = 7
N_GEXACT = 8  # real state of the exact platform: phi, lambda, v_E, v_N, q0 q1 q2 q3
GQ0 = 4       # index of the quaternion's scalar part in that state
#: geo_rhs modes: the ideal computer, the small-angle platform, the exact platform
GEO_IDEAL, GEO_SMALL, GEO_EXACT = 0, 1, 2
N_GSIG = 7  # truth signals of truth_macro: a (3), hdot, h, cos chi, sin chi
N_GSHARED_OUT = 14


@njit(cache=True)
def geo_rhs(x, mode, sig, E, err, om_ref, dx, om_out):
    """Right-hand side of a geographic computer: ``mode`` GEO_IDEAL (state (4), err zero),
    GEO_SMALL (state (7): + alpha_x, alpha_y, alpha_z) or GEO_EXACT (state (8): + the unit
    quaternion q, scalar first, R(q) = C_GP taking platform components to geographic ones).

    Writes dx and the computed absolute rate of the geographic trihedron (E, N, U) into
    om_out; ``om_ref`` is the ideal absolute rate used by the platform equation. The exact
    platform (docs/theory/i21.md, "Exact platform model"): the accelerometers measure
    C_PG f, the platform turns relative to the trihedron at
    w = (1 + k_c) omega~ + omega_dr - C_PG omega_ref (platform axes), dq/dt = q (x) (0, w) / 2.
    """
    with_alpha = mode != GEO_IDEAL
    a = E[E_A]
    e2 = E[E_E2]
    U = E[E_U]
    hd = sig[3]
    h = sig[4]
    phi = x[0]
    vE = x[2]
    vN = x[3]
    sp = np.sin(phi)
    cp = np.cos(phi)
    w2 = 1.0 - e2 * sp * sp
    rn = a / np.sqrt(w2) + h
    rm = a * (1.0 - e2) / (w2 * np.sqrt(w2)) + h
    tp = sp / cp
    # transport (relative) rate and absolute rate of the geographic trihedron
    pE = -vN / rm
    pN = vE / rn
    pU = vE * tp / rn
    oE = pE
    oN = U * cp + pN
    oU = U * sp + pU
    om_out[0] = oE
    om_out[1] = oN
    om_out[2] = oU
    # second integrators: y (north) channel -> phi, x (east) channel -> lambda
    dx[0] = (1.0 + err[ER_I2_GAIN + 1]) * (vN / rm) + err[ER_I2_OFF + 1]
    dx[1] = (1.0 + err[ER_I2_GAIN]) * (vE / (rn * cp)) + err[ER_I2_OFF]
    # true apparent acceleration in the geographic trihedron
    cc = sig[5]
    sc = sig[6]
    fE = sig[0] * sc - sig[1] * cc
    fN = sig[0] * cc + sig[1] * sc
    if with_alpha:
        fU = sig[2]
        if mode == GEO_SMALL:
            alx = x[4]
            aly = x[5]
            alz = x[6]
            # platform-to-trihedron cosines I - [alpha x]
            px = fE + alz * fN - aly * fU
            py = -alz * fE + fN + alx * fU
            c = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)  # not used
        else:
            # zero small angles: the platform equation below gives (1 + k_c) omega~ + omega_dr - omega_ref
            alx = 0.0
            aly = 0.0
            alz = 0.0
            c = platform_from_trihedron(x[GQ0], x[GQ0 + 1], x[GQ0 + 2], x[GQ0 + 3])  # C_PG
            px = c[0] * fE + c[1] * fN + c[2] * fU
            py = c[3] * fE + c[4] * fN + c[5] * fU
        mE = (1.0 + err[ER_SCALE]) * px + err[ER_BIAS]
        mN = (1.0 + err[ER_SCALE + 1]) * py + err[ER_BIAS + 1]
    else:
        mE = fE
        mN = fN
    # Coriolis + transport correction (2 U + rho) x v, v_U = hdot
    cE = 0.0
    cN = 0.0
    if E[E_CORIOLIS] != 0.0:
        wE = pE
        wN = 2.0 * U * cp + pN
        wU = 2.0 * U * sp + pU
        cE = wN * hd - wU * vN
        cN = wU * vE - wE * hd
    dx[2] = (1.0 + err[ER_I1_GAIN]) * (mE - cE + err[ER_I1_OFF])
    dx[3] = (1.0 + err[ER_I1_GAIN + 1]) * (mN - cN + err[ER_I1_OFF + 1])
    if with_alpha:
        rx = om_ref[0]
        ry = om_ref[1]
        rz = om_ref[2]
        dax = (1.0 + err[ER_CORR_GAIN]) * oE - rx + err[ER_DRIFT] - (ry * alz - rz * aly)
        day = (1.0 + err[ER_CORR_GAIN + 1]) * oN - ry + err[ER_DRIFT + 1] - (rz * alx - rx * alz)
        daz = (1.0 + err[ER_CORR_GAIN + 2]) * oU - rz + err[ER_DRIFT + 2] - (rx * aly - ry * alx)
        if mode == GEO_SMALL:
            dx[4] = dax
            dx[5] = day
            dx[6] = daz
        else:
            # w = (1 + k_c) omega~ + omega_dr - C_PG omega_ref, in platform axes
            wx = dax + rx - (c[0] * rx + c[1] * ry + c[2] * rz)
            wy = day + ry - (c[3] * rx + c[4] * ry + c[5] * rz)
            wz = daz + rz - (c[6] * rx + c[7] * ry + c[8] * rz)
            quaternion_rate(x, GQ0, wx, wy, wz, dx)


@njit(cache=True)
def geo_chunk(k0, k1, tau, ta, tb, tsub, m_sub, legs, E_true, E_comp, errs, truth_u, ileg_arr,
              ideal_x, real_x, out_shared, out_members, decim, noise_p, noise_keys, noise_state):
    """Advance truth, the ideal computer and every member's real computer over steps k0..k1-1.

    ``ta``/``tb`` the Runge-Kutta tableau; stage i is at t_k + (tsub[i] / m_sub) tau (the
    truth's signals, cos chi and sin chi included, interpolated there: :func:`truth_macro`). ``truth_u`` (6), ``ideal_x`` (4), ``real_x`` (members, 7 or 8) are
    updated in place; ``ileg_arr[0]`` carries the leg index between chunks. Every decim-th
    step is written to ``out_shared`` (n_out, 14) and ``out_members`` (members, n_out, 7 or 8).
    Random sensor errors as in :func:`inslab._kernels.twin._members_chunk` (``noise_p`` empty:
    none): the step's terms add to the drift and bias of the platform axes x, y, z.
    The platform model follows from the width of ``real_x``: 7 the small-angle platform
    (alpha), 8 (:data:`N_GEXACT`) the exact one (a quaternion, renormalised after every step).
    """
    nr = real_x.shape[1]
    mode = GEO_EXACT if nr == N_GEXACT else GEO_SMALL
    noisy = noise_p.shape[0] > 0
    nerr = errs.copy()
    nbuf = np.empty(5)
    nw = np.zeros(N_NOISE_CHANNELS)
    ns = tb.shape[0]
    nm = errs.shape[0]
    work, tab, node, sg, urow = truth_buffers(N_GSIG)
    Ki, xs, om = rk_work(ns, N_GIDEAL)
    Kr = np.empty((nm, ns, nr))   # every member's stages
    xrs = np.empty(nr)
    omr = np.empty(3)
    zero_err, zero_om = ideal_inputs()
    cst = stage_fractions(tsub, m_sub)
    ileg = ileg_arr[0]
    kA = k0
    while kA < k1:
        # the orthodromic truth, with the true track's cos and sin in channels 5, 6
        ileg, kB, rest, sc = truth_step(kA, k1, tau, legs, ileg, E_true, truth_u, tab, node, work)
        for k in range(kA, kB):
            if noisy:
                for m in range(nm):
                    noisy_factors(noise_p, noise_keys[m, 0], noise_keys[m, 1], k, noise_state[m], nbuf, nw,
                                  errs[m], nerr[m])
            for i in range(ns):
                stage_state(ideal_x, Ki, ta, i, tau, xs)
                truth_interp(tab, (k - kA + cst[i]) * sc, 0, N_GSIG, sg)
                geo_rhs(xs, GEO_IDEAL, sg, E_true, zero_err, zero_om, Ki[i], om)
                for m in range(nm):
                    stage_state(real_x[m], Kr[m], ta, i, tau, xrs)
                    geo_rhs(xrs, mode, sg, E_comp, nerr[m], om, Kr[m, i], omr)
            rk_combine(ideal_x, Ki, tb, tau)
            for m in range(nm):
                rk_combine(real_x[m], Kr[m], tb, tau)
                if mode == GEO_EXACT:
                    normalise_quaternion(real_x[m], GQ0)
                member_output(out_members, m, k, decim, real_x[m])
            if (k + 1) % decim == 0:
                shared_row(out_shared, k, tau, decim, tab, kA, kB, sc, truth_u, N_GSIG, urow, legs, ileg, ideal_x)
        kA = kB
    ileg_arr[0] = ileg
