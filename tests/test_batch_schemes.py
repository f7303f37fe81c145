"""The multi-member batch kernels of every scheme against the NumPy twin, to round-off.

With more than one member ``run_direct`` does not use the fused one-member kernel: the truth
and the ideal computer run once (``shared_chunk``, which fills the stage buffer) and every
member's real computer reads its stage signals from that buffer (``members_chunk`` for heun
and rk4, the blocked ``members_chunk_rect`` for the rectangle scheme). Sweeps, Monte Carlo
and the studies use exactly these kernels, so a stage-indexing error in them (the wrong
stage's signals, the wrong tableau row) must show here. The oracle is the NumPy twin
(``inslab.mechanization.numpy_twin``), an independent implementation of docs/model.md, run
member by member.

Tolerances are those of tests/test_kernel_vs_numpy.py: cosines 1e-11 (0.06 mm on the Earth),
velocities 1e-8 m/s, platform angles 1e-12 rad over 2000 steps. A stage mix-up changes the
scheme's truncation error, i.e. the cosines by ~1e-9 (6 mm) and the angles by ~1e-9 rad
over this manoeuvre; the test asserts that margin too (the members differ from each other).
"""
import math

import numpy as np
import pytest

from inslab.errors import ErrorFactors
from inslab.mechanization.numpy_twin import run_twin
from inslab.motion import plan_motion
from inslab.scenario import RunSettings, Scenario, StartPoint
from inslab.simulation import run_direct

from conftest import ALL_FACTORS, LEGS

#: three members: all factors (conftest.ALL_FACTORS), the negated half of them, and a second
#: set (9 members would also exercise a partly filled block of the rectangle kernel: BLOCK = 8)
BASE = ALL_FACTORS.packed()


def _members(n):
    rng = np.random.default_rng(11)
    return np.stack([BASE * (1.0 if m == 0 else rng.uniform(-2.0, 2.0, BASE.shape)) for m in range(n)])


@pytest.mark.parametrize("integrator,n_members", [("rectangle", 9), ("heun", 3), ("rk4", 3)])
def test_batch_members_match_numpy_twin(integrator, n_members):
    sc = Scenario(run=RunSettings(200.0, 0.1, 5.0, integrator),
                  start=StartPoint(math.radians(60.0), math.radians(30.0), math.radians(20.0), 500.0),
                  motion=LEGS)
    errs = _members(n_members)
    k = run_direct(sc, errs, parallel=True)
    assert k.members.shape[0] == n_members
    legs = plan_motion(sc).as_dict()
    for m in range(n_members):
        n = run_twin(sc.replace(errors=ErrorFactors.from_packed(errs[m])), legs)
        sh = k.shared
        np.testing.assert_allclose(sh[:, 10:16], n.ideal[:, :6], atol=1e-11, rtol=0)
        np.testing.assert_allclose(sh[:, 16:18], n.ideal[:, 6:8], atol=1e-8, rtol=0)
        r = k.members[m]
        np.testing.assert_allclose(r[:, :6], n.real[:, :6], atol=1e-11, rtol=0, err_msg=f"member {m}")
        np.testing.assert_allclose(r[:, 6:8], n.real[:, 6:8], atol=1e-8, rtol=0, err_msg=f"member {m}")
        np.testing.assert_allclose(r[:, 8:11], n.real[:, 8:11], atol=1e-12, rtol=0, err_msg=f"member {m}")
    # not vacuous: the members differ from each other far beyond the tolerances
    assert np.max(np.abs(k.members[0, :, 8:11] - k.members[1, :, 8:11])) > 1e-6
