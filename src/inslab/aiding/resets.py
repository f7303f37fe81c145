"""The closed loop's feedback applied to the nonlinear direct run (docs/aiding.md, "Feedback").

After an update the filter's estimate z^ (the error left since the last feedback) is applied
to the running real system, each state as :mod:`inslab.aiding.feedback` documents for the
linear model, so that the real system's new error is z - z^ to first order:

===============================  =========================================================
state                            what is changed in the real system
===============================  =========================================================
orthodromic dV_xi, dV_eta        the computer's velocity: V~ <- V~ - dV^ [m/s]
orthodromic beta_x, y, z         the computer's direction cosines: u~ <- exp([beta^ x]) u~
                                 (u~ = (I - [beta x]) u, docs/theory/error-equations.md §1;
                                 an exact rotation, so u~ stays orthonormal)
geographic dphi, dlambda,        the computer's latitude, longitude [rad] and ground
dv_E, dv_N                       velocity [m/s]: x~ <- x~ - dx^
alpha_x, y, z (both systems)     the platform torqued by -alpha^ about its own axes: the
                                 small angles alpha <- alpha - alpha^; the exact model's
                                 quaternion q <- q (x) q(-alpha^) (a rotation of the platform
                                 state, renormalised)
factor components with a B       the factor vector the kernels read from now on:
column (drift, bias, offsets,    e <- e - e^ (the compensation in the torquing commands and
gains)                           the sensor outputs)
initial-condition factors        nothing (tilt, azimuth, track_input, velocity, position act
                                 only at t = 0)
noise shaping states             the sensor-noise state the kernels carry: the Gauss-Markov
                                 predictor or the rate random walk minus s^ (the compensated
                                 part then decays as the shaping state does)
Doppler scale                    the Doppler's readings divided by (1 + k^)
                                 (:class:`inslab.aiding.closed_loop.ClosedLoop`)
===============================  =========================================================

:data:`DX_RESETS` is the registry of the dx part, keyed by (system name, platform model).
"""
from __future__ import annotations

import numpy as np

from inslab.alignment.rotations import quat_mul
from inslab.errors import FACTOR_OFFSET, FACTORS
from inslab.gimbals import rotation_from_vector
from inslab.noise.layout import S_ACCEL, S_GYRO, S_RRW

#: the factors that act only through the initial conditions (no feedback after the start)
INITIAL_FACTORS = ("tilt", "azimuth", "track_input", "velocity", "position")
#: noise group name -> its first row in the kernels' per-member noise state (inslab.noise.layout)
NOISE_STATE_ROW = {"gyro_bias_instability": S_GYRO, "gyro_rrw": S_RRW, "accel_bias_instability": S_ACCEL}


def torque_small(real: np.ndarray, i0: int, alpha: np.ndarray) -> None:
    """The small-angle platform torqued by -alpha (m, 3) [rad]: real[:, i0:i0+3] -= alpha."""
    real[:, i0:i0 + 3] -= alpha


def torque_exact(real: np.ndarray, i0: int, alpha: np.ndarray) -> None:
    """The exact platform (quaternion at real[:, i0:i0+4], dq/dt = q (x) (0, w) / 2 with w in
    platform axes) turned by -alpha about its own axes: q <- q (x) q(-alpha), renormalised."""
    from inslab._kernels.exact_platform import quaternion_from_rotation_vector

    q = quat_mul(real[:, i0:i0 + 4], quaternion_from_rotation_vector(-alpha))
    real[:, i0:i0 + 4] = q / np.linalg.norm(q, axis=-1, keepdims=True)


def _orthodromic(torque):
    def reset(real: np.ndarray, dx: np.ndarray) -> None:
        """Orthodromic dx = (dV_xi, dV_eta, alpha, beta) on the real state (u~ (6), V~ (2), platform)."""
        real[:, 6:8] -= dx[:, 0:2]
        R = rotation_from_vector(dx[:, 5:8])
        real[:, 0:3] = np.einsum("mij,mj->mi", R, real[:, 0:3])
        real[:, 3:6] = np.einsum("mij,mj->mi", R, real[:, 3:6])
        torque(real, 8, dx[:, 2:5])
    return reset


def _geographic(torque):
    def reset(real: np.ndarray, dx: np.ndarray) -> None:
        """Geographic dx = (dphi, dlambda, dv_E, dv_N, alpha) on the real state (phi, lambda, v_E, v_N, platform)."""
        real[:, 0:4] -= dx[:, 0:4]
        torque(real, 4, dx[:, 4:7])
    return reset


#: (system name, platform model) -> reset(real (m, n_real), dx^ (m, n)) in place
DX_RESETS = {
    ("orthodromic", "small_angle"): _orthodromic(torque_small),
    ("orthodromic", "exact"): _orthodromic(torque_exact),
    ("geographic", "small_angle"): _geographic(torque_small),
    ("geographic", "exact"): _geographic(torque_exact),
}


def dx_reset(scenario):
    """The dx reset of the scenario's system and platform model (:data:`DX_RESETS`)."""
    key = (scenario.system.kind, scenario.model.platform)
    try:
        return DX_RESETS[key]
    except KeyError:
        raise ValueError(f"aiding.feedback = \"closed_loop\": no reset of the nonlinear run is defined for the "
                         f"{key[0]} system with model.platform = {key[1]!r} (expected one of "
                         f"{', '.join(f'{s}/{p}' for s, p in DX_RESETS)})") from None


def compensated_factors(system) -> tuple[np.ndarray, np.ndarray]:
    """(state indices, packed factor indices) of the estimated factor components that are
    compensated (every one with a B column: not :data:`INITIAL_FACTORS`)."""
    skip = set()
    for key in INITIAL_FACTORS:
        skip.update(range(FACTOR_OFFSET[key], FACTOR_OFFSET[key] + FACTORS[key].size))
    j = [i for i, k in enumerate(system.factor_idx) if int(k) not in skip]
    return system.factor_slice.start + np.array(j, dtype=np.int64), system.factor_idx[j]


def shaping_rows(system) -> tuple[np.ndarray, np.ndarray]:
    """(state indices, rows of the kernels' noise state) of the filter's shaping states."""
    st, rows = [], []
    for i in range(system.shaping_slice.start, system.shaping_slice.stop):
        group, axis = system.names[i].rsplit("_", 1)
        st.append(i)
        rows.append(NOISE_STATE_ROW[group] + "xyz".index(axis))
    return np.array(st, dtype=np.int64), np.array(rows, dtype=np.int64)
