"""Numba kernel of the parked platform in alignment mode (docs/alignment.md).

State of one member (9, float64): attitude slots 0..3 and the computer's loop states 4..8:

- small-angle model: alpha_x, alpha_y, alpha_z [rad] in slots 0..2 (slot 3 unused, zero);
- exact model: the unit quaternion q = (w, x, y, z) of the rotation R from platform to reference
  trihedron axes (v_ref = q v_p q*), renormalised after every step;
- v_x, v_y [m/s]: the velocity integrators of the x and y accelerometer channels;
- w_x, w_y [m]: their second integrators (third-order levelling);
- i_z [rad]: the integral of the east torquing signal (azimuth loop).

Member parameters ``P`` (N_P): see the P_* indices. Factors ``err``: the packed layout of
:mod:`inslab.errors` (indices from :mod:`inslab._kernels.twin`).

Right-hand side: sensed f_p = R^T (a_xi, a_eta, g) (sway accelerations a_xi, a_eta);
a~ = (1 + k_s) f_p + da; dv = (1 + k1)(a~ + b1) - K1 v; dw = v;
c_y = K2 v_x + K3 w_x, c_x = -(K2 v_y + K3 w_y); s_E = sin(chi~) c_x - cos(chi~) c_y;
c_z = -K4 s_E - K5 i_z; di_z = s_E; Omega = (1 + k_c) o (omega~ + c); omega_p = Omega + drift;
small: dalpha = omega_p - omega - omega x alpha; exact: dq = q (0, omega_p)/2 - (0, omega) q/2.

Two kernels advance the members with the same bits: :func:`advance_member`, one member at a time
(the reference, :mod:`inslab.alignment._member`), and the blocked kernel (:func:`block_kernels`,
:mod:`inslab.alignment._block`, used by :func:`run_stage` from :data:`B` members on), which
advances B members at once in a structure-of-arrays buffer with the loops over the members
innermost, so that they vectorise (docs/performance.md, "Alignment batch"). Both compute the
right-hand side from the same building blocks (:mod:`inslab.alignment._rhs`). This module is
their front: the layouts, the stage runner and the stage change (:func:`bumpless`).
"""
import numpy as np
from numba import njit

from inslab.alignment._block import B, block_kernels  # noqa: F401  (the blocked kernel)
from inslab.alignment._member import (  # noqa: F401  (the member kernel)
    PARALLEL_MIN_MEMBERS,
    _noise_arrays,
    advance_member,
    rk4_step,
    run_stage_members,
    run_stage_parallel,
    run_stage_serial,
)
from inslab.alignment._rhs import (  # noqa: F401  (the layouts and the right-hand side)
    N_P,
    N_X,
    P_CE,
    P_G,
    P_K,
    P_SE,
    P_SWW,
    P_SWX,
    P_SWY,
    P_W,
    P_WC,
    loop_signals,
    rhs,
)


def run_stage(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise=None, step0=0):
    """Advance every member ``n_steps`` steps of ``tau`` [s] from alignment time ``t0``.

    ``x`` (members, 9) in place; ``P`` (members, N_P); ``err`` (members, n_err). Every
    ``decim`` steps the state is written to ``out[m, o0 + j]`` (j = 1, 2, ...). ``noise``:
    None, or (packed coefficients at ``tau``, keys (members, 2) uint64, states (members,
    N_STATE), advanced in place) with ``step0`` the alignment step of this stage's first step.

    The members run in blocks of :data:`B` (:func:`block_kernels`: on all cores from
    :data:`PARALLEL_MIN_MEMBERS` members, else on one thread); fewer than B members
    run member by member (:func:`advance_member`: a block would compute B lanes for them, and
    that kernel compiles faster). Every path gives the same bits for every member.
    """
    noise_p, keys, state = _noise_arrays(noise)
    n = x.shape[0]
    if n < B:
        run_stage_serial(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, state, np.int64(step0))
        return
    f = block_kernels(exact, noise_p.size > 0)[2 if n >= PARALLEL_MIN_MEMBERS else 1]
    f(x, P, err, float(t0), float(tau), np.int64(n_steps), np.int64(decim), out, np.int64(o0), noise_p, keys,
      state, np.int64(step0))


def run_stage_blocks(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise=None, step0=0, parallel=None):
    """:func:`run_stage` in blocks whatever the number of members (``parallel``: None chooses
    as run_stage; True or False forces it): for the tests and the benchmark."""
    noise_p, keys, state = _noise_arrays(noise)
    if parallel is None:
        parallel = x.shape[0] >= PARALLEL_MIN_MEMBERS
    f = block_kernels(exact, noise_p.size > 0)[2 if parallel else 1]
    f(x, P, err, float(t0), float(tau), np.int64(n_steps), np.int64(decim), out, np.int64(o0), noise_p, keys,
      state, np.int64(step0))


@njit(cache=True)
def bumpless(x, P_old, P_new):
    """Stage change without a jump of the torquing commands (bumpless transfer), in place.

    The horizontal corrections c_x, c_y keep their values: with a second integrator in the new
    stage (K3 > 0) its states w are set, else the velocity integrators v. When the azimuth loop
    is engaged (the old stage had none) its integrator is set so that c_z starts at zero.
    """
    for m in range(x.shape[0]):
        cx, cy, cz, se = loop_signals(x[m], P_old[m])
        k2 = P_new[m, P_K + 1]
        k3 = P_new[m, P_K + 2]
        if k3 != 0.0:
            x[m, 6] = (cy - k2 * x[m, 4]) / k3
            x[m, 7] = (-cx - k2 * x[m, 5]) / k3
        else:
            x[m, 4] = cy / k2
            x[m, 5] = -cx / k2
        engage = P_old[m, P_K + 3] == 0.0 and P_old[m, P_K + 4] == 0.0
        if engage and P_new[m, P_K + 4] != 0.0:
            x[m, 8] = 0.0
            cx, cy, cz, se = loop_signals(x[m], P_new[m])
            x[m, 8] = -P_new[m, P_K + 3] * se / P_new[m, P_K + 4]
