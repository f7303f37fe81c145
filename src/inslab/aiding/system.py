"""The filter's state: the system's linear error model augmented with the estimated factors,
the noise shaping states and the measurement-model states, and its discretisation.

State z (docs/aiding.md, "States"), in this order:

1. dx, the error state of the system's linear model (:data:`inslab.errormodel.models.LINEAR_MODELS`:
   orthodromic 8 = dV_xi, dV_eta, alpha_x..z, beta_x..z; geographic 7 = dphi, dlambda, dv_E,
   dv_N, alpha_x..z), SI;
2. the packed factor components of ``aiding.estimate`` with a non-zero prior sigma (constants,
   e' = 0, entering dx through the model's B);
3. the shaping states of the scenario's ``[noise]`` (:func:`inslab.errormodel.covariance.noise_groups`:
   one Gauss-Markov or rate-random-walk state per axis, entering the gyro / accelerometer rows);
   white noise enters dx directly (the continuous intensity Qc);
4. the Doppler scale error k (a constant), when ``aiding.doppler.scale_sigma`` > 0.

Discretisation, as the covariance analysis: the transition Phi = e^(A dt) (by blocks: the
constants' columns from the integral of the dynamic part's exponential, :func:`_discretise`)
and the discrete noise Qd by Van Loan's method (:func:`inslab.errormodel.covariance.van_loan`,
on the noise-driven part: the constant states carry no noise, so Qd is zero on their rows and
columns). Parked: A is
constant, one exponential for the whole run. Moving: A is held constant over segments of at
most :data:`SEGMENT` seconds (whole filter steps), evaluated at the segment's middle (the mean
of the left and right limits, as the covariance's RK4 middle stage), one exponential per segment.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from inslab.aiding._expm import expm_stack
from inslab.errormodel import covariance as C
from inslab.errormodel import models as M
from inslab._exceptions import ConfigError
from inslab.errors import FACTOR_OFFSET, FACTORS, N_ERROR_PARAMS, ErrorFactors
from inslab.motion import plan_motion, profile

#: the longest segment over which the moving discretisation holds A constant [s]
#: (the covariance analysis's largest RK4 step, inslab.errormodel.covariance.MAX_INTERVAL)
SEGMENT = C.MAX_INTERVAL
_COMP = "xyz"


@dataclass(frozen=True)
class AidedSystem:
    """The augmented linear system of one scenario (see the module docstring).

    model: the system's :class:`inslab.errormodel.models.LinearModel`; names: the state names;
    factor_idx: the packed factor indices of the estimated components; shaping: per shaping
    state (dx row, rate lam [1/s], PSD q, initial variance p0); white: per white input (dx row,
    PSD q); scale_index: the state index of the Doppler scale error or None; prior: the prior
    1-sigma of the factors [SI]; scale_sigma: of the Doppler scale [-].
    """

    model: M.LinearModel
    names: tuple
    factor_idx: np.ndarray
    shaping: tuple
    white: tuple
    scale_index: int | None
    prior: ErrorFactors
    scale_sigma: float = 0.0
    #: with ``[alignment]``: the navigation start the alignment hands over
    #: (:func:`inslab.errormodel.covariance.aligned_start` of the prior), else None
    start: object = None

    @property
    def n(self) -> int:
        """The size of dx."""
        return self.model.n_state

    @property
    def nz(self) -> int:
        """The size of the filter's state."""
        return len(self.names)

    @property
    def factor_slice(self) -> slice:
        return slice(self.n, self.n + len(self.factor_idx))

    @property
    def shaping_slice(self) -> slice:
        s = self.n + len(self.factor_idx)
        return slice(s, s + len(self.shaping))

    def continuous(self, Fm: np.ndarray, Bm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A (S + (nz, nz)) from F (S + (n, n)) and B (S + (n, 26)) at one time or a stack S of
        times, and Qc (nz x nz)."""
        n, nz = self.n, self.nz
        A = np.zeros(Fm.shape[:-2] + (nz, nz))
        A[..., :n, :n] = Fm
        A[..., :n, self.factor_slice] = Bm[..., self.factor_idx]
        s0 = self.shaping_slice.start
        Qc = np.zeros((nz, nz))
        for i, (row, lam, q, _) in enumerate(self.shaping):
            A[..., row, s0 + i] = 1.0
            A[..., s0 + i, s0 + i] = lam
            Qc[s0 + i, s0 + i] = q
        for row, q in self.white:
            Qc[row, row] += q
        return A, Qc

    def noisy(self) -> np.ndarray:
        """The indices of the noise-driven part (dx and the shaping states)."""
        return np.r_[np.arange(self.n), np.arange(self.shaping_slice.start, self.shaping_slice.stop)]

    def initial_covariance(self, G: np.ndarray) -> np.ndarray:
        """P0 (nz x nz) from G (n x 26) at t = 0: dx(0) = G e, the estimated components of e,
        every factor with its prior sigma (independent), the shaping states stationary, the
        Doppler scale with its sigma."""
        sig = self.prior.packed()
        if self.start is not None:
            return self._aligned_covariance(G, sig)
        J = np.zeros((self.nz, N_ERROR_PARAMS))
        J[:self.n] = G
        J[self.factor_slice, self.factor_idx] = np.eye(len(self.factor_idx))
        P0 = (J * sig ** 2) @ J.T
        s0 = self.shaping_slice.start
        for i, (_, _, _, p0) in enumerate(self.shaping):
            P0[s0 + i, s0 + i] = p0
        if self.scale_index is not None:
            P0[self.scale_index, self.scale_index] = self.scale_sigma ** 2
        return 0.5 * (P0 + P0.T)

    def _aligned_covariance(self, G: np.ndarray, sig: np.ndarray) -> np.ndarray:
        """P0 from the alignment's hand-off (:attr:`start`, a
        :class:`inslab.errormodel.covariance.CovarianceStart`), the same start as ``inslab
        covariance`` with ``[alignment]``: the constants through G with the alignment's
        platform-angle rows, the factor states holding the navigation's factors (I + C) e
        (C: the double gyrocompassing drift compensation); each noise group's joint covariance at
        the alignment's end on (dx, its shaping states, its constant compensation states -- these
        add to the gyro-drift factor states, which must then be estimated)."""
        st, n = self.start, self.n
        J = np.zeros((self.nz, N_ERROR_PARAMS))
        J[:n] = st.initial_matrix(G)
        T = np.eye(N_ERROR_PARAMS) if st.drift is None else np.eye(N_ERROR_PARAMS) + st.drift
        J[self.factor_slice] = T[self.factor_idx]
        P0 = (J * sig ** 2) @ J.T
        s = self.shaping_slice.start
        drift = {int(k): self.factor_slice.start + j for j, k in enumerate(self.factor_idx)}
        o = FACTOR_OFFSET["gyro_drift"]
        for g in st.groups:
            idx = list(range(n)) + list(range(s, s + g.n_shaping))
            s += g.n_shaping
            idx += [drift[o + axis] for axis in range(len(g.const_rows))]   # checked in aided_system
            P0[np.ix_(idx, idx)] += g.P0
        if self.scale_index is not None:
            P0[self.scale_index, self.scale_index] = self.scale_sigma ** 2
        return 0.5 * (P0 + P0.T)


def aided_system(scenario, aiding) -> AidedSystem:
    """The :class:`AidedSystem` of a scenario and its :class:`inslab.aiding.settings.AidingSettings`."""
    model = M.linear_model(scenario)
    sig = aiding.prior.packed()
    idx, names = [], list(model.state)
    for key in aiding.estimate:
        info = FACTORS[key]
        for j in range(info.size):
            k = FACTOR_OFFSET[key] + j
            if sig[k] > 0.0:
                idx.append(k)
                names.append(key if info.size == 1 else f"{key}_{_COMP[j]}")
    shaping, white = [], []
    for grp in C.noise_groups(scenario.noise, model):
        if grp.shaping:
            for j, (row, lam, q) in enumerate(zip(*grp.states())):
                shaping.append((int(row), float(lam), float(q), float(grp.p0[j])))
                names.append(f"{grp.name}_{_COMP[j]}")
        else:
            for row, q in zip(*grp.white()):
                white.append((int(row), float(q)))
    d = aiding.doppler
    scale_index = None
    scale_sigma = 0.0
    if d is not None and d.scale_sigma > 0.0:
        scale_index = len(names)
        scale_sigma = d.scale_sigma
        names.append("doppler_scale")
    start = None
    if getattr(scenario, "alignment", None) is not None:   # the prior from the alignment's covariance
        start = C.aligned_start(scenario, aiding.prior, model)[1]
        o = FACTOR_OFFSET["gyro_drift"]
        if any(g.const_rows for g in start.groups) and not all(o + a in idx for a in range(3)):
            raise ConfigError("aiding.estimate", list(aiding.estimate), message=(
                "aiding.estimate: with [alignment] double gyrocompassing, compensate_drift and [noise], the filter "
                "needs every gyro_drift component as a state (the compensation's noise part acts as a constant "
                "drift); add \"gyro_drift\" to aiding.estimate and give it a non-zero aiding.prior"))
    return AidedSystem(model, tuple(names), np.array(idx, dtype=np.int64), tuple(shaping), tuple(white),
                       scale_index, aiding.prior, scale_sigma, start)


class Steps:
    """Per-step matrices stored once per segment: ``steps[k]`` is the matrix of step k -> k + 1
    (``mats[seg[k]]``)."""

    def __init__(self, mats: np.ndarray, seg: np.ndarray):
        self.mats = mats
        self.seg = seg

    def __getitem__(self, k):
        return self.mats[self.seg[k]]


@dataclass(frozen=True)
class Track:
    """The filter's time grid and what the measurements need along the truth.

    t: times [s] (n_t,); out_rows: the error-column rows (:data:`inslab.errormodel.models.ROWS`)
    of dx at each time (n_t, 11, n); ground: the true ground velocity north, east [m/s] (n_t, 2);
    G: the initial matrix (n x 26); Phi, Qd: :class:`Steps`, per step k -> k + 1 (nz, nz);
    parked: True when one transition serves every step.
    """

    t: np.ndarray
    out_rows: np.ndarray
    ground: np.ndarray
    G: np.ndarray
    Phi: Steps
    Qd: Steps
    parked: bool


def _discretise(system: AidedSystem, A: np.ndarray, Qc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Phi (n_seg, nz, nz) = e^(A dt) of stacked A, and Qd.

    The constant states (factors, Doppler scale) have zero rows in A, so with D the dynamic
    part (dx and the shaping states) and c the constants, A = [[A_dd, A_dc], [0, 0]] and
    e^(A dt) = [[Phi_dd, Psi A_dc], [0, I]] with [[Phi_dd, Psi], [0, I]] = e^([[A_dd, I], [0, 0]] dt)
    (:func:`inslab.aiding._expm.expm_stack`, every segment at once; exact, and the inputs'
    large gains do not enter the exponential's scaling). Qd by Van Loan on the dynamic part
    (:func:`inslab.errormodel.covariance.van_loan`'s formulas, every segment at once; Qc the
    same for every segment): zero on the constants, which carry no noise.
    """
    k = system.noisy()
    c = np.setdiff1d(np.arange(system.nz), k)
    m = k.size
    Add = A[:, k][:, :, k]
    E = np.zeros((A.shape[0], 2 * m, 2 * m))
    E[:, :m, :m] = Add
    E[:, :m, m:] = np.eye(m)
    with one_blas_thread():  # small matrices: BLAS threads only contend
        X = expm_stack(E * dt)
    Phi = np.zeros_like(A)
    Phi[:, k[:, None], k] = X[:, :m, :m]
    Phi[:, k[:, None], c] = X[:, :m, m:] @ A[:, k][:, :, c]
    Phi[:, c, c] = 1.0
    Qd = np.zeros_like(A)
    if np.any(Qc):  # e^([[-A, Qc], [0, A^T]] dt) = [[., Phi^-1 Qd], [0, Phi^T]]
        V = np.zeros((A.shape[0], 2 * m, 2 * m))
        V[:, :m, :m] = -Add
        V[:, :m, m:] = Qc[np.ix_(k, k)]
        V[:, m:, m:] = np.transpose(Add, (0, 2, 1))
        with one_blas_thread():
            V = expm_stack(V * dt)
        q = np.transpose(V[:, m:, m:], (0, 2, 1)) @ V[:, :m, m:]
        Qd[:, k[:, None], k] = 0.5 * (q + np.transpose(q, (0, 2, 1)))
    return Phi, Qd


def ground_velocity(scenario, plan, ref, t: np.ndarray) -> np.ndarray:
    """The true ground velocity north, east [m/s] at times t (n_t, 2): the geographic
    reference's own v_N, v_E; orthodromic: the prescribed ground speed along the heading from
    the trihedron's xi axis plus the xi axis's track (clockwise from north)."""
    if hasattr(ref, "f"):  # geographic: x = (phi, lambda, v_E, v_N)
        return np.stack([ref.x[..., 3], ref.x[..., 2]], -1)
    p = profile(plan, t)
    az = ref.track + p.heading
    return np.stack([p.speed * np.cos(az), p.speed * np.sin(az)], -1)


def build_track(scenario, system: AidedSystem, dt: float, reference=None) -> Track:
    """The filter's grid every ``dt`` [s] over the scenario's run and its discretisation
    (module docstring). ``reference``: a reference trajectory of the system's model sampled
    every dt / 2 (moving only; default: computed)."""
    model = system.model
    plan = plan_motion(scenario)
    duration = scenario.run.duration if scenario.run.duration is not None else plan.duration
    n_t = int(round(duration / dt)) + 1
    t = np.arange(n_t) * dt
    parked = is_parked(plan)
    if parked:
        ref0 = model.reference_initial(scenario)
        A, Qc = system.continuous(model.F(ref0), model.B(ref0))
        Phi1, Qd1 = _discretise(system, A[None], Qc, dt)
        rows = np.broadcast_to(model.output_rows(ref0), (n_t,) + model.output_rows(ref0).shape)
        refs = model.constant(ref0, t)
        seg = np.zeros(n_t - 1, dtype=np.int64)
        return Track(t, rows, ground_velocity(scenario, plan, refs, t), model.initial_matrix(ref0),
                     Steps(Phi1, seg), Steps(Qd1, seg), True)
    ref = reference if reference is not None else model.reference_trajectory(scenario, dt / 2.0)
    if len(ref) < 2 * n_t - 1:
        raise ValueError("aiding: the reference trajectory is shorter than the run")
    ref = ref.at(slice(0, 2 * n_t - 1))
    grid = ref.at(slice(0, 2 * n_t - 1, 2))
    steps = max(1, int(SEGMENT // dt))
    n_seg = -(-(n_t - 1) // steps)
    k0 = np.arange(n_seg) * steps
    k1 = np.minimum(k0 + steps, n_t - 1)
    # the segments' middles (reference samples: the grid's own or half steps)
    rm = ref.at(k0 + k1)
    rl = rm.left()
    Fm = 0.5 * (model.F(rm) + model.F(rl))
    Bm = 0.5 * (model.B(rm) + model.B(rl))
    A, Qc = system.continuous(Fm, Bm)
    Phi, Qd = _discretise(system, A, Qc, dt)
    seg = np.arange(n_t - 1) // steps
    return Track(t, model.output_rows(grid), ground_velocity(scenario, plan, grid, t),
                 model.initial_matrix(grid.at(0)), Steps(Phi, seg), Steps(Qd, seg), False)


def one_blas_thread():
    """A context limiting BLAS to one thread (threadpoolctl): the filter's matrices are at most
    ~40 x 40, where threads cost far more than they give (30x slower on a loaded host)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def is_parked(plan) -> bool:
    """True when the motion plan never moves: zero ground speed, acceleration, turn and climb
    rates on every leg (then F is constant)."""
    return bool(np.all(np.asarray(plan.legs)[:, [1, 2, 4, 6]] == 0.0))
