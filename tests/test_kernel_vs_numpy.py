"""The numba kernels against their plain NumPy twin (an independent implementation).

The twin (inslab.mechanization.numpy_twin) implements docs/model.md in plain Python/NumPy
without any of the kernels' code. Both run the same scenario; the states must agree to
round-off. Tolerances: cosines 1e-11 (about 0.06 mm on the Earth's surface), velocities
1e-8 m/s, platform angles 1e-12 rad over 2000 steps — far below any effect being studied,
far above the ~1e-15-per-step round-off of two evaluation orders.
"""
import math

import numpy as np
import pytest

from inslab.mechanization.numpy_twin import run_twin
from inslab.motion import plan_motion
from inslab.scenario import ComputerModel, EarthSettings, RunSettings, Scenario, StartPoint
from inslab.simulation import run_direct

from conftest import ALL_FACTORS, LEGS


def _scenario(integrator, motion=LEGS, model=ComputerModel(), earth=EarthSettings()):
    return Scenario(run=RunSettings(200.0, 0.1, 5.0, integrator), earth=earth,
                    start=StartPoint(math.radians(60.0), math.radians(30.0), math.radians(20.0), 500.0),
                    motion=motion, errors=ALL_FACTORS, model=model)


def _compare(sc):
    k = run_direct(sc)
    n = run_twin(sc, plan_motion(sc).as_dict())
    sh = k.shared
    np.testing.assert_allclose(sh[:, 0], n.t, atol=1e-9)
    np.testing.assert_allclose(sh[:, 1:7], n.truth_u, atol=1e-13, rtol=0)
    np.testing.assert_allclose(sh[:, 7], n.truth_h, atol=1e-8)
    np.testing.assert_allclose(sh[:, 8:10], n.truth_v, atol=1e-9)
    np.testing.assert_allclose(sh[:, 10:16], n.ideal[:, :6], atol=1e-11, rtol=0)
    np.testing.assert_allclose(sh[:, 16:18], n.ideal[:, 6:8], atol=1e-8, rtol=0)
    r = k.members[0]
    np.testing.assert_allclose(r[:, :6], n.real[:, :6], atol=1e-11, rtol=0)
    np.testing.assert_allclose(r[:, 6:8], n.real[:, 6:8], atol=1e-8, rtol=0)
    np.testing.assert_allclose(r[:, 8:11], n.real[:, 8:11], atol=1e-12, rtol=0)
    # the comparison is not vacuous: the factors move the real state away from the ideal
    assert np.max(np.abs(r[:, 8:11] - r[0, 8:11])) > 1e-7
    assert np.max(np.abs(r[:, 6:8] - sh[:, 16:18])) > 1e-2


@pytest.mark.parametrize("integrator", ["rectangle", "heun", "rk4"])
def test_kernel_matches_numpy_twin_all_factors_manoeuvre(integrator):
    _compare(_scenario(integrator))


@pytest.mark.parametrize("model", [
    ComputerModel(earth="sphere"), ComputerModel(coriolis=False),
    ComputerModel(gravity_projection=False), ComputerModel(inverse_radii="first_order"),
    ComputerModel(earth="sphere", sphere_radius=6378137.0), ComputerModel(coriolis="transport_only"),
])
def test_kernel_matches_numpy_twin_model_switches(model):
    _compare(_scenario("rectangle", model=model))


@pytest.mark.parametrize("earth", [EarthSettings("PZ90"), EarthSettings("Krasovsky"),
                                   EarthSettings("sphere", 6371e3), EarthSettings("WGS84", gravity=9.81)])
def test_kernel_matches_numpy_twin_earths(earth):
    _compare(_scenario("heun", earth=earth))
