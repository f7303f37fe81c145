"""The kernels' building blocks (issue 28: each formula written once): what the ahead-of-time
module is stamped with covers every file its code comes from, the alignment's right-hand-side
blocks against closed forms, and the no-sway form of the exact specific force against the whole
formula (the blocked kernel's fast path)."""
import inspect
import math
from pathlib import Path

import numpy as np
import pytest

from inslab._kernels import aot, twin
from inslab.alignment import _rhs as R


def _kernel_files(disp, seen=None):
    """The source files of every numba function ``disp`` calls, transitively (by the names its
    code reads from its globals)."""
    seen = set() if seen is None else seen
    f = getattr(disp, "py_func", disp)
    if f in seen:
        return set()
    seen.add(f)
    files = {Path(inspect.getsourcefile(f)).resolve()}
    code_names = set()
    stack = [f.__code__]
    while stack:
        c = stack.pop()
        code_names |= set(c.co_names)
        stack += [k for k in c.co_consts if inspect.iscode(k)]
    for name in code_names:
        g = f.__globals__.get(name)
        if hasattr(g, "py_func"):
            files |= _kernel_files(g, seen)
    return files


def test_the_aot_stamp_covers_every_file_of_the_compiled_kernel():
    """A stale module must never run: every file twin_chunk_rect's code (and its callees') comes
    from is hashed into the stamp (aot.SOURCES), so editing any of them makes load() refuse it."""
    files = _kernel_files(twin.twin_chunk_rect)
    here = aot.HERE.resolve()
    inside = {p.name for p in files if p.parent == here}
    assert {"twin.py", "truth.py", "computer.py", "geodesy.py"} <= inside   # the walk finds the callees
    assert inside <= set(aot.SOURCES), sorted(inside - set(aot.SOURCES))
    assert all(p.parent == here for p in files), sorted(str(p) for p in files if p.parent != here)


def _quat(rng):
    q = rng.standard_normal(4)
    return q / np.linalg.norm(q)


def _rotation(q):
    """R (platform -> reference) of the unit quaternion q = (w, x, y, z), from the closed form."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_exact_specific_force_is_the_transposed_rotation_and_its_no_sway_form_the_same_bits():
    rng = np.random.default_rng(7)
    g = 9.81
    for _ in range(200):
        q = _quat(rng)
        asx, asy = rng.normal(0.0, 0.05, 2)
        fx, fy = R.specific_force_exact.py_func(*q, asx, asy, g, True)
        want = _rotation(q).T @ np.array([asx, asy, g])
        # a rounding of the 3x3 product of terms ~ g: 4 ulp of 10 m/s^2
        assert abs(fx - want[0]) < 1e-14 * g and abs(fy - want[1]) < 1e-14 * g
        # without sway: exactly the whole formula at zero sway (r00 0 + r10 0 + r20 g = r20 g)
        fast = R.specific_force_exact(*q, 0.0, 0.0, g, False)
        full = R.specific_force_exact(*q, 0.0, 0.0, g, True)
        assert np.array(fast).tobytes() == np.array(full).tobytes()


def test_half_rates_of_p_and_o_are_half_q_times_p_minus_half_o_times_q():
    rng = np.random.default_rng(8)

    def qmul(a, b):
        w1, v1 = a[0], a[1:]
        w2, v2 = b[0], b[1:]
        return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])

    for _ in range(50):
        q = _quat(rng)
        p = rng.normal(0.0, 1e-4, 3)
        o = rng.normal(0.0, 1e-4, 3)
        got = np.array(R.half_quaternion_rates(*q, *(0.5 * p), *(0.5 * o)))  # the kernels' halved inputs
        want = 0.5 * qmul(q, np.r_[0.0, p]) - 0.5 * qmul(np.r_[0.0, o], q)
        assert np.allclose(got, want, rtol=0.0, atol=1e-19)   # rates ~ 1e-4 rad/s: 1e-15 relative


def test_small_angle_rates_and_the_loop_terms_closed_forms():
    a = np.array([1e-3, -2e-3, 5e-2])
    p = np.array([1e-5, 2e-5, -3e-5])
    o = np.array([4e-5, -5e-5, 6e-5])
    got = np.array(R.small_angle_rates(*a, *p, *o))
    assert np.allclose(got, p - o - np.cross(o, a), rtol=0.0, atol=1e-20)
    # loop terms: c_y = K2 v_x + K3 w_x, -c_x = K2 v_y + K3 w_y, s_E = sin(chi) c_x - cos(chi) c_y,
    # c_z = -K4 s_E - K5 i_z
    k2, k3, k4, k5 = 1e-3, 2e-6, 3e-2, 4e-4
    v0, v1, w0, w1, iz = 0.1, -0.2, 3.0, -4.0, 1e-3
    chi = 0.7
    ncx, cy, se, cz = R.loop_terms(k2, k3, v0, v1, w0, w1, iz, -math.sin(chi), math.cos(chi), -k4, k5)
    cx = -(k2 * v1 + k3 * w1)
    assert ncx == -cx and cy == k2 * v0 + k3 * w0
    assert se == pytest.approx(math.sin(chi) * cx - math.cos(chi) * cy, rel=1e-15)
    assert cz == pytest.approx(-k4 * se - k5 * iz, rel=1e-15)
