"""Closed-loop feedback: what each estimated state corrects in the INS (docs/aiding.md, "Feedback").

After each update the closed-loop filter applies its whole estimate z^ and restarts from
z^ = 0; on the error state this is z <- z - z^ (every correction removes its estimated part):

=====================  ==========================================================================
state                  correction applied
=====================  ==========================================================================
dV (orthodromic),      the computer's velocity reset: V~ <- V~ - dV^ (velocity integrators)
dv_E, dv_N
alpha_x, y, z          the platform torqued by -alpha^ (a torquing pulse on the gyros)
beta_x, y, z;          the computer's position reset: u~ <- (I + [beta^ x]) u~ (orthodromic
dphi, dlambda          direction cosines), phi~, lambda~ <- - dphi^, - dlambda^ (geographic)
factor components      compensation: the estimated drift / bias / offset / gain subtracted from
                       the torquing commands or the sensor outputs from now on (e <- e - e^)
noise shaping states   the same compensation of the estimated correlated part
doppler_scale          the Doppler's readings divided by (1 + k^)
=====================  ==========================================================================

:data:`FEEDBACK` names the correction of every state-name prefix (used by the docs and the
CSV header); :func:`apply` is the reset on the linear error state. The same corrections applied
physically to the running nonlinear direct run (the computer's state, the platform's state, the
kernels' factor vector and noise state) are :mod:`inslab.aiding.resets`, sequenced by
:mod:`inslab.aiding.closed_loop`.
"""
from __future__ import annotations

import numpy as np

#: state-name prefix -> the correction the closed loop applies
FEEDBACK: dict[str, str] = {
    "dV": "computer velocity reset",
    "dv": "computer velocity reset",
    "alpha": "platform torquing",
    "beta": "computer position (direction cosines) reset",
    "dphi": "computer latitude reset",
    "dlambda": "computer longitude reset",
    "gyro": "gyro drift compensation",
    "accel": "accelerometer compensation",
    "integrator": "integrator offset / gain compensation",
    "correction_gain": "correction-gain compensation",
    "tilt": "initial condition (no feedback after the start)",
    "azimuth": "initial condition (no feedback after the start)",
    "track_input": "initial condition (no feedback after the start)",
    "velocity": "initial condition (no feedback after the start)",
    "position": "initial condition (no feedback after the start)",
    "doppler": "Doppler scale compensation",
}


def correction(name: str) -> str:
    """The correction the closed loop applies for the state ``name``."""
    for prefix, what in FEEDBACK.items():
        if name.startswith(prefix):
            return what
    raise KeyError(f"no feedback is defined for the state {name!r}")


def apply(x: np.ndarray, xh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The closed-loop reset of members' true error states ``x`` (m, nz) with their estimates
    ``xh`` (m, nz): (x - xh, 0)."""
    return x - xh, np.zeros_like(xh)
