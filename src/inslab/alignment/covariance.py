"""Covariance analysis of an alignment mode: the linear model of the whole mode (its stages,
the bumpless stage changes, the 180 deg turn and the double-gyrocompassing correction) as a
propagation of the sensitivity to the random constants and of each noise group's covariance,
with every correlation (docs/alignment.md, "Alignment covariance and the hand-off").

State: z = (alpha_x, alpha_y, alpha_z [rad], v_x, v_y [m/s], w_x, w_y [m], i_z [rad]) of
:mod:`inslab.alignment.linear`, and one more, m [rad] (m' = 0): the azimuth alpha_z1 at the
end of the first position of a double-gyrocompassing mode, kept for the correction. The
alignment is linearised about z = 0 and the factors e = 0:

    z' = A z + B_e e + (noise inputs),

A = A(P(0), 0) of :func:`inslab.alignment.linear.system` with the stage parameters of the
factor-free member (:func:`inslab.alignment.run.stage_parameters` at the scenario's start
point); B_e = d b / d e by central differences: the forcing b of ``linear.system`` with the
parameters P rebuilt for +-delta of each packed factor (b is affine in every factor except the
computer's latitude, longitude and track, which enter the Earth-rate command through sines and
cosines: truncation delta^2 / 6, 2e-11 relative at delta = 1e-5 rad; tested against the
analytic derivative). The variation of A with e times z (scale factors and gains times angles
and loop states) is second order and dropped, and so are the products of the factors with
the deterministic inputs (the misalignment before alignment, the turn error, the drift change,
the base sway): those shift only the mean.

Sources, as in :mod:`inslab.errormodel.covariance`: the random constants (a sensitivity
S = d(z, m) / d e, S(0) = 0: the misalignment before alignment is deterministic and the
``tilt`` / ``azimuth`` factors are what the alignment sets), and one covariance per noise kind
(:func:`inslab.errormodel.covariance.noise_groups` on the alignment's rows: gyro x, y, z ->
alpha rows 0, 1, 2, accelerometer x, y -> velocity-integrator rows 3, 4 with the coefficient
1 + k1 = 1 to first order). A Gauss-Markov state starts stationary (s(0) ~ N(0, sigma^2)), a
rate random walk at 0; they are platform-axis drifts and biases, so the 180 deg turn
(alpha_x, alpha_y -> -alpha_x, -alpha_y) does not flip them; they go on into navigation.

Each stage is time-invariant: the constants by one matrix exponential of [[A, B_e], [0, 0]]
on the output interval, the noise by Van Loan's exponential (on a fraction of the interval
with ||A|| dt <= 1, then doubled: Van Loan's e^(-A dt) block grows as e^(dt/T) with the
loops' time constants T of a few seconds), every output time by powers of the transition
(repeated doubling) and the stage's end by binary powers: exact, no step loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import expm

from inslab.alignment import linear as AL
from inslab.alignment.modes import Mode
from inslab.alignment.run import RAD2ARCMIN, mode_of, stage_parameters
from inslab.earth import earth_model
from inslab.errormodel._propagation import _powers_apply, _rows_times, _series_variance, van_loan
from inslab.errormodel.covariance_sources import VarianceTable, _constant_variance, noise_groups
from inslab.errors import FACTOR_OFFSET, N_ERROR_PARAMS, ErrorFactors
from inslab.scenario import AlignmentSettings, Scenario

#: central-difference step of B_e [SI unit of each packed factor]
FD_STEP = 1e-5
#: the alignment state z and the memory m (alpha_z1)
N_Z = AL.N
I_MEMORY = N_Z
N_A = N_Z + 1
#: the columns of the alignment series [arcmin]: the platform angles and the heading error
#: H = track_input + alpha_z (the requirements study's parking heading)
COLUMNS = ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin", "heading_arcmin")
#: the end state handed to navigation (then a noise group's shaping states): alpha [rad] and
#: the east-drift estimate d_E [rad/s] (zero unless double gyrocompassing)
END_STATE = ("alpha_x", "alpha_y", "alpha_z", "drift_east")
N_END = len(END_STATE)


@dataclass(frozen=True)
class AlignmentRows:
    """The rows the sensor noise enters in the alignment state (z, m), in the form
    :func:`inslab.errormodel.covariance.noise_groups` takes a linear model: the gyro drifts of
    platform axes x, y, z the alpha rows, the accelerometer biases x, y the velocity integrators."""

    gyro_rows: tuple = (0, 1, 2)
    accel_rows: tuple = (3, 4)
    n_state: int = N_A


ALIGNMENT_ROWS = AlignmentRows()


@dataclass(frozen=True)
class StageModel:
    """One stage's linear model on (z, m).

    name : str; A : (9, 9) [1/s]; Be : (9, 26) d z' / d e [per SI unit]; P : (N_P,) the stage
    parameters of the factor-free member; dt : output interval [s]; n_out : intervals in the
    stage; turn_after : the 180 deg turn follows.
    """

    name: str
    A: np.ndarray
    Be: np.ndarray
    P: np.ndarray
    dt: float
    n_out: int
    turn_after: bool


def stage_models(settings: AlignmentSettings, lat: float, lon: float = 0.0, track: float = 0.0, *,
                 earth=None, gravity: float | None = None, delta: float = FD_STEP) -> list[StageModel]:
    """The linearised model of every stage of the settings' mode at one start point.

    Parameters
    ----------
    settings : AlignmentSettings
        Mode, stage overrides, output interval (the sway, misalignment, turn error and drift
        change only shift the mean and are not used).
    lat, lon, track : float
        Start point and the reference trihedron's track [rad].
    earth : Ellipsoid, optional
        The true Earth (default WGS-84); ``gravity`` a constant [m/s^2] instead of normal gravity.
    delta : float
        Central-difference step of B_e [SI unit of each factor].
    """
    mode = mode_of(settings)
    ell = earth_model("WGS84") if earth is None else earth
    ne = N_ERROR_PARAMS
    errs = np.zeros((1 + 2 * ne, ne))           # member 0 factor-free, then +-delta of each factor
    errs[1::2][np.arange(ne), np.arange(ne)] = delta
    errs[2::2][np.arange(ne), np.arange(ne)] = -delta
    k = errs.shape[0]
    # the computer's gravity (of its latitude) sets only the gains, i.e. A, taken at e = 0: the
    # true one serves every member
    g = np.full(k, float(ell.normal_gravity(lat)) if gravity is None else float(gravity))
    dt = settings.output_interval
    out = []
    for s in mode.stages:
        n_out = int(round(s.duration / dt))
        if n_out < 1 or abs(n_out * dt - s.duration) > 1e-9 * max(s.duration, 1.0):
            raise ValueError(f"stage {s.name!r} duration ({s.duration:g} s) must be a whole multiple of the "
                             f"alignment output interval ({dt:g} s)")
        P = stage_parameters(s, np.full(k, float(lat)), np.full(k, float(lon)), np.full(k, float(track)), errs, g, g,
                             ell.omega, (0.0, 1.0, 0.0))
        A = np.zeros((N_A, N_A))
        A[:N_Z, :N_Z] = AL.system(P[0], errs[0])[0]
        b = np.array([AL.system(P[j], errs[j])[1] for j in range(k)])
        Be = np.zeros((N_A, ne))
        Be[:N_Z] = (b[1::2] - b[2::2]).T / (2.0 * delta)
        out.append(StageModel(s.name, A, Be, P[0].copy(), dt, n_out, s.turn_after))
    return out


# -- the maps between stages (on (z, m)) -------------------------------------------------------
def bumpless_matrix(P_old, P_new) -> np.ndarray:
    """(9, 9): :func:`inslab.alignment.linear.bumpless_map` (linear in z) as a matrix, m kept."""
    M = np.eye(N_A)
    for j in range(N_Z):
        M[:N_Z, j] = AL.bumpless_map(np.eye(N_Z)[j], P_old, P_new)
    return M


def turn_matrix() -> np.ndarray:
    """(9, 9): the 180 deg turn: m = alpha_z1 (the azimuth before it), alpha_x, alpha_y change sign."""
    M = np.eye(N_A)
    M[0, 0] = M[1, 1] = -1.0
    M[I_MEMORY] = 0.0
    M[I_MEMORY, 2] = 1.0
    return M


def correction_matrix() -> np.ndarray:
    """(9, 9): the double-gyrocompassing slew alpha_z += D/2, D = alpha_z1 - alpha_z2."""
    M = np.eye(N_A)
    M[2, 2] = 0.5
    M[2, I_MEMORY] = 0.5
    return M


def end_matrix(double: bool, U: float, lat: float) -> np.ndarray:
    """(4, 9): the end state (alpha after the correction, d_E = -U cos(phi) D / 2) from (z, m)
    before the correction; d_E row zero for a single mode. (The computer's latitude in cos(phi)
    changes d_E only at second order: D is first order.)"""
    E = np.zeros((N_END, N_A))
    E[:3] = (correction_matrix() if double else np.eye(N_A))[:3]
    if double:
        E[3, I_MEMORY] = -0.5 * U * math.cos(lat)
        E[3, 2] = 0.5 * U * math.cos(lat)
    return E


def _embed(M9: np.ndarray, size: int) -> np.ndarray:
    """A (9, 9) map of (z, m) on a larger state (identity on the rest)."""
    M = np.eye(size)
    M[:N_A, :N_A] = M9
    return M


# -- exact discretisation ------------------------------------------------------------------------
def discrete(A: np.ndarray, Qc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Qd) of one interval dt [s]: Van Loan (:func:`inslab.errormodel.covariance.van_loan`)
    on dt / 2^k with ||A||_1 dt / 2^k <= 1, then k doublings Qd(2h) = Phi(h) Qd(h) Phi(h)^T +
    Qd(h), Phi(2h) = Phi(h)^2 (exact; sums of positive semi-definite terms)."""
    k = max(0, math.ceil(math.log2(max(float(np.abs(A).sum(axis=0).max()) * dt, 1.0))))
    Phi, Qd = van_loan(A, Qc, dt / 2 ** k)
    for _ in range(k):
        Qd = Phi @ Qd @ Phi.T + Qd
        Phi = Phi @ Phi
    return Phi, 0.5 * (Qd + Qd.T)


def transition_power(Phi: np.ndarray, Qd: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(Phi^n, Q_n) of n equal intervals by binary powering (Q_(a+b) = Phi^b Q_a Phi^bT + Q_b)."""
    R, Rq = np.eye(Phi.shape[0]), np.zeros_like(Qd)
    while n:
        if n & 1:
            R, Rq = Phi @ R, Phi @ Rq @ Phi.T + Qd
        n >>= 1
        if n:
            Phi, Qd = Phi @ Phi, Phi @ Qd @ Phi.T + Qd
    return R, 0.5 * (Rq + Rq.T)


# -- the result ----------------------------------------------------------------------------------
@dataclass
class AlignmentCovariance(VarianceTable):
    """The covariance of an alignment mode (:func:`alignment_covariance`).

    Attributes
    ----------
    mode : Mode
        The mode (overrides applied).
    t_s : numpy.ndarray
        (n_out,) alignment time [s] at the output interval (as ``alignment.csv``; a double
        mode's last row is the state after the correction, at the same time).
    stage : numpy.ndarray
        (n_out,) the stage index of each row (the correction row: the number of stages).
    variance : dict of str to dict of str to numpy.ndarray
        ``variance[source][column]`` (n_out,) [arcmin^2] of the :data:`COLUMNS`; sources the
        constants' factor keys with a non-zero sigma, then the noise kinds.
    sensitivity : numpy.ndarray
        (4, 26) d(alpha_x, alpha_y, alpha_z [rad], d_E [rad/s]) / d e at the end (the
        :data:`END_STATE`; per SI unit of each packed factor; the d_E row is zero unless the
        mode is double gyrocompassing).
    end_covariance : dict of str to numpy.ndarray
        Per noise kind, the (4 + ns, 4 + ns) joint covariance at the end of the
        :data:`END_STATE` and the kind's ns shaping states (Gauss-Markov or rate random walk,
        per axis [rad/s] or [m/s^2]; none for white noise), SI.
    double : bool
        A double-gyrocompassing mode (the drift-east estimate is defined).
    east : numpy.ndarray
        (3,) the east unit vector in platform axes at the end, (sin chi, -cos chi, 0), chi the
        start track.
    sigmas : ErrorFactors
        The constants' sigmas used (``tilt`` and ``azimuth`` zero: the alignment sets them).
    """

    mode: Mode
    t_s: np.ndarray
    stage: np.ndarray
    variance: dict
    sensitivity: np.ndarray
    end_covariance: dict
    double: bool
    east: np.ndarray
    sigmas: ErrorFactors

    @property
    def heading_two_sigma_arcmin(self) -> float:
        """The parking heading's 2-sigma at the end [arcmin] (H = track_input + alpha_z)."""
        return float(self.two_sigma("heading_arcmin")[-1])

    def heading_shares(self) -> dict[str, float]:
        """Each source's share (0..1) of the parking heading's variance at the end."""
        return {s: float(self.share(s, "heading_arcmin")[-1]) for s in self.sources}

    def end_variance(self, index: int) -> dict[str, float]:
        """Per source, the variance at the end of :data:`END_STATE` component ``index`` [SI^2]."""
        const = _constant_variance(self.sensitivity[None, index:index + 1], self.sigmas, ("x",))
        out = {key: float(v["x"][0]) for key, v in const.items()}
        out.update({name: float(P[index, index]) for name, P in self.end_covariance.items()})
        return out

    @property
    def drift_east_two_sigma(self) -> float:
        """2-sigma of the east-drift estimate d_E [rad/s] (0 unless double gyrocompassing)."""
        return 2.0 * math.sqrt(sum(self.end_variance(3).values()))

    def columns(self) -> dict[str, np.ndarray]:
        """``alignment_covariance.csv``: t_s, stage, then ``<column>.std`` and
        ``<column>.two_sigma`` [arcmin] of the :data:`COLUMNS`."""
        out = self.sigma_columns(COLUMNS)
        return {"t_s": out.pop("t_s"), "stage": self.stage, **out}

    def plot(self, path):
        """The 2-sigma of the tilts, the azimuth and the heading against alignment time (a PNG
        at ``path``); returns the path."""
        from matplotlib.figure import Figure

        from inslab.io import save_figure

        t = self.t_s / 60.0
        fig = Figure(figsize=(9, 6), layout="constrained")
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        for c in COLUMNS[:2]:
            ax1.plot(t, self.two_sigma(c), label=c)
        for c in COLUMNS[2:]:
            ax2.plot(t, self.two_sigma(c), label=c)
        ax1.set_ylabel("tilt 2σ [arcmin]")
        ax2.set_ylabel("azimuth, heading 2σ [arcmin]")
        ax2.set_xlabel("alignment time [min]")
        ends = np.flatnonzero(np.diff(self.stage) != 0)
        for ax in (ax1, ax2):
            for k in ends:
                ax.axvline(t[k], color="0.6", lw=0.7, ls=":")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        fig.suptitle(f"Alignment covariance: {self.mode.title_en} (parking heading 2σ "
                     f"{self.heading_two_sigma_arcmin:.3g} arcmin)")
        save_figure(fig, path)
        return path

    def summary(self) -> dict:
        """The alignment part of the covariance's ``summary.json``."""
        out = {"mode": self.mode.name, "duration_s": self.mode.duration,
               "heading_two_sigma_arcmin": self.heading_two_sigma_arcmin,
               "heading_shares": self.heading_shares(),
               "two_sigma_arcmin": {c: float(self.two_sigma(c)[-1]) for c in COLUMNS[:3]}}
        if self.double:
            out["drift_east_two_sigma_deg_h"] = self.drift_east_two_sigma * math.degrees(1.0) * 3600.0
        return out


# -- the propagation -----------------------------------------------------------------------------
def alignment_covariance(scenario: Scenario, sigmas: ErrorFactors | None = None, *,
                         delta: float = FD_STEP) -> AlignmentCovariance:
    """The covariance of the ``[alignment]`` of a scenario at its start point (its Earth,
    ``[noise]``) for random constants of 1-sigma ``sigmas`` [SI].

    Returns
    -------
    AlignmentCovariance
        The 2-sigma series of the platform angles and the heading at the alignment's output
        times, and the end state handed to navigation: the constants' sensitivity and each
        noise kind's joint covariance.
    """
    st = scenario.alignment
    if st is None:
        raise ValueError("alignment covariance: the scenario has no [alignment] table")
    # the platform angles at the end are what the alignment leaves: no tilt / azimuth sigma
    sigmas = replace(ErrorFactors() if sigmas is None else sigmas, tilt=(0.0, 0.0), azimuth=0.0)
    start = scenario.start
    ell = earth_model(scenario.earth.model, scenario.earth.radius)
    models = stage_models(st, start.latitude, start.longitude, start.track, earth=ell,
                          gravity=scenario.earth.gravity, delta=delta)
    mode = mode_of(st)
    entry = [None] + [bumpless_matrix(a.P, b.P) for a, b in zip(models[:-1], models[1:])]
    end = end_matrix(mode.double, ell.omega, start.latitude)
    t_s = [np.zeros(1)]
    stage = [np.zeros(1)]
    t0 = 0.0
    for k, sm in enumerate(models):
        t_s.append(t0 + sm.dt * np.arange(1, sm.n_out + 1))
        stage.append(np.full(sm.n_out, float(k)))
        t0 += sm.dt * sm.n_out
    if mode.double:
        t_s.append(np.array([t0]))
        stage.append(np.array([float(len(models))]))
    sens, HS = _constants(models, entry, end, mode.double)
    variance = _constant_variance(HS, sigmas, COLUMNS)
    end_cov = {}
    for grp in noise_groups(scenario.noise, ALIGNMENT_ROWS):
        variance[grp.name], end_cov[grp.name] = _group(grp, models, entry, end, mode.double)
    east = np.array([math.sin(start.track), -math.cos(start.track), 0.0])
    return AlignmentCovariance(mode, np.concatenate(t_s), np.concatenate(stage), variance, sens, end_cov,
                               mode.double, east, sigmas)


def _angle_rows(size: int) -> np.ndarray:
    """(4, size): the :data:`COLUMNS` [arcmin] from a state that starts with (z, m)."""
    H = np.zeros((len(COLUMNS), size))
    H[0, 0] = H[1, 1] = H[2, 2] = H[3, 2] = RAD2ARCMIN
    return H


def _constants(models, entry, end, double):
    """The constants: (sensitivity of the end state (4, 26), the series H S (n_out, 4, 26)).

    The augmented state (z, m, e), e' = 0: per stage one exponential of [[A, B_e], [0, 0]] dt."""
    ne = N_ERROR_PARAMS
    size = N_A + ne
    Y = np.zeros((size, ne))              # d(z, m, e) / d e
    Y[N_A:] = np.eye(ne)
    H = _angle_rows(size)
    H[3, N_A + FACTOR_OFFSET["track_input"]] = RAD2ARCMIN      # H = track_input + alpha_z
    series = [(H @ Y)[None]]
    for sm, M in zip(models, entry):
        if M is not None:
            Y = _embed(M, size) @ Y
        Ab = np.zeros((size, size))
        Ab[:N_A, :N_A] = sm.A
        Ab[:N_A, N_A:] = sm.Be
        Phi = expm(Ab * sm.dt)
        series.append(_rows_times(_powers_apply(H, Phi, sm.n_out + 1)[1:], Y))
        Y = np.linalg.matrix_power(Phi, sm.n_out) @ Y
        if sm.turn_after:
            Y = _embed(turn_matrix(), size) @ Y
    if double:
        series.append((H @ _embed(correction_matrix(), size) @ Y)[None])
    return end @ Y[:N_A], np.concatenate(series)


def _group(grp, models, entry, end, double):
    """One noise group: (variance of the :data:`COLUMNS` (n_out,) each [arcmin^2], the joint
    covariance of the end state and the shaping states)."""
    nz = grp.nz
    P = grp.initial()
    H = _angle_rows(nz)
    series = [np.einsum("ri,ij,rj->r", H, P, H)[None]]
    for sm, M in zip(models, entry):
        if M is not None:
            Me = _embed(M, nz)
            P = Me @ P @ Me.T
        Phi, Qd = discrete(*grp.continuous(sm.A), sm.dt)
        series.append(_series_variance(_powers_apply(H, Phi, sm.n_out + 1), P, Qd)[1:])
        Pn, Qn = transition_power(Phi, Qd, sm.n_out)
        P = Pn @ P @ Pn.T + Qn
        if sm.turn_after:
            T = _embed(turn_matrix(), nz)
            P = T @ P @ T.T
    if double:
        C = _embed(correction_matrix(), nz)
        series.append(np.einsum("ri,ij,rj->r", H, C @ P @ C.T, H)[None])
    ns = nz - N_A
    Eg = np.zeros((N_END + ns, nz))
    Eg[:N_END, :N_A] = end
    Eg[N_END:, N_A:] = np.eye(ns)
    v = np.concatenate(series)
    return {c: v[:, i] for i, c in enumerate(COLUMNS)}, Eg @ P @ Eg.T
