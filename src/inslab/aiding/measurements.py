"""The aiding measurements: their models (rows of the filter's H), their schedule on the
filter's grid and their simulation from the truth's errors (docs/aiding.md, "Measurements").

Every measurement is "INS minus aid" of two components, in SI:

==============  ===================================  ==============================================
kind            measured                             model, z = H z_state + noise
==============  ===================================  ==============================================
position_fix    north, east position error [m]       the direct run's err_north_m, err_east_m rows
doppler         north, east ground-velocity error    err_vn_mps, err_ve_mps rows - k v_ground (the
                [m/s]                                Doppler reads v_ground (1 + k) + noise)
zupt            north, east velocity [m/s]           err_vn_mps, err_ve_mps rows, only where the
                                                     truth is parked (|v_ground| < 1 mm/s)
==============  ===================================  ==============================================

The noise of member i (its index in a Monte Carlo run, 0 for one run) comes from
``numpy.random.Generator(PCG64(SeedSequence(seed, spawn_key=(i, AIDING_SPAWN_TAG))))``
(:data:`inslab.aiding.settings.AIDING_SPAWN_TAG`, a child of the batch layer's per-member
sequence beside the sensor-noise stream): first the Doppler's scale error k (one standard
normal times ``scale_sigma``), then for each kind of :data:`KINDS` in order a standard normal
(n_t, 2) over the whole grid, used where the kind is active. A kind's numbers therefore do not
change when another kind or an outage is added.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from inslab.aiding.settings import AIDING_SPAWN_TAG, MEASUREMENT_KEYS
from inslab.errormodel.models import ROWS

#: below this true ground speed [m/s] the vehicle counts as parked (zero-velocity updates)
PARKED_SPEED = 1e-3


@dataclass(frozen=True)
class MeasurementKind:
    """One kind of aid: its CSV component names, the error columns it measures (:data:`ROWS`),
    whether the Doppler scale enters it, whether it acts only while parked."""

    name: str
    components: tuple
    columns: tuple
    scale: bool = False
    parked_only: bool = False


#: the measurement kinds by ``[aiding]`` table name
KINDS: dict[str, MeasurementKind] = {k.name: k for k in (
    MeasurementKind("position_fix", ("north_m", "east_m"), ("err_north_m", "err_east_m")),
    MeasurementKind("doppler", ("vn_mps", "ve_mps"), ("err_vn_mps", "err_ve_mps"), scale=True),
    MeasurementKind("zupt", ("vn_mps", "ve_mps"), ("err_vn_mps", "err_ve_mps"), parked_only=True),
)}
assert tuple(KINDS) == MEASUREMENT_KEYS


@dataclass(frozen=True)
class Stream:
    """One kind's measurements on the filter's grid: ``active`` (n_t,) bool; ``H`` (n_t, 2, nz);
    ``sigma`` [SI] (inf: no information, the update is skipped)."""

    kind: MeasurementKind
    active: np.ndarray
    H: np.ndarray
    sigma: float


def streams(system, track, aiding) -> list[Stream]:
    """The measurement streams of ``aiding`` (:class:`~inslab.aiding.settings.AidingSettings`)
    on a :class:`~inslab.aiding.system.Track` of an :class:`~inslab.aiding.system.AidedSystem`."""
    out = []
    speed = np.hypot(track.ground[:, 0], track.ground[:, 1])
    for name, sched in aiding.streams().items():
        kind = KINDS[name]
        active = sched.active(track.t)
        if kind.parked_only:
            active = active & (speed < PARKED_SPEED)
        H = np.zeros((track.t.size, 2, system.nz))
        for j, col in enumerate(kind.columns):
            H[:, j, :system.n] = track.out_rows[:, ROWS.index(col), :]
        if kind.scale and system.scale_index is not None:
            H[:, :, system.scale_index] = -track.ground
        out.append(Stream(kind, active, H, float(sched.sigma)))
    return out


def member_noise(seed: int, member: int, n_t: int) -> tuple[float, dict]:
    """Member ``member``'s measurement noise (module docstring): (standard normal of the Doppler
    scale, {kind: (n_t, 2) standard normals})."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(int(member), AIDING_SPAWN_TAG))
    g = np.random.Generator(np.random.PCG64(ss))
    k = float(g.standard_normal())
    return k, {name: g.standard_normal((n_t, 2)) for name in KINDS}


def simulate(stream_list, truth: dict, ground: np.ndarray, aiding, seed: int, members) -> tuple[dict, np.ndarray]:
    """The measurements from the truth's errors.

    truth: error column -> (n_members, n_t) values of the truth (SI columns: err_north_m,
    err_east_m, err_vn_mps, err_ve_mps); ground (n_t, 2) the true ground velocity; members:
    the members' indices (their noise streams). Returns ({kind: z (n_members, n_t, 2)}, the
    true Doppler scale errors (n_members,))."""
    members = np.atleast_1d(np.asarray(members, dtype=np.int64))
    n_t = ground.shape[0]
    scale_sigma = aiding.doppler.scale_sigma if aiding.doppler is not None else 0.0
    noise = [member_noise(seed, i, n_t) for i in members]
    k_true = np.array([nz[0] for nz in noise]) * scale_sigma
    z = {}
    for s in stream_list:
        y = np.stack([np.asarray(truth[c], dtype=float) for c in s.kind.columns], -1)   # (m, n_t, 2)
        if s.kind.scale:
            y = y - k_true[:, None, None] * ground[None]
        eps = np.stack([nz[1][s.kind.name] for nz in noise])
        z[s.kind.name] = y + (s.sigma * eps if np.isfinite(s.sigma) else 0.0)
    return z, k_true
