"""Speed of the geographic system's exact platform model against its small-angle model: the
same kernel (inslab._kernels.geographic.geo_chunk, its exact mode selected by the real state's
width), member-steps per second of a 2 h cruise with turns (step 0.1 s, rk4 and rectangle)
for one member and for a block of members. Run: python3 bench/geographic_exact.py"""
from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from conftest import cruise_with_turns  # noqa: E402
from inslab.scenario import ComputerModel, RunSettings, SystemSettings  # noqa: E402
from inslab.simulation import run_direct  # noqa: E402


def rate(platform, integrator, members, repeat=3):
    sc = cruise_with_turns(duration=7200.0, step=0.1, out=60.0, tilt=(math.radians(0.1), 0.0))
    sc = sc.replace(run=RunSettings(7200.0, 0.1, 60.0, integrator), system=SystemSettings("geographic"),
                    model=ComputerModel(platform=platform))
    errs = np.repeat(sc.errors.packed()[None, :], members, axis=0)
    run_direct(sc.replace(run=RunSettings(60.0, 0.1, 60.0, integrator)), errs[:1])  # compile / warm up
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        run_direct(sc, errs, parallel=False)
        ts.append(time.perf_counter() - t)
    return 72000 * members / statistics.median(ts)


if __name__ == "__main__":
    for integrator in ("rk4", "rectangle"):
        for members in (1, 16):
            r_s = rate("small_angle", integrator, members)
            r_x = rate("exact", integrator, members)
            print(f"{integrator:9s} {members:3d} member(s): small-angle {r_s / 1e6:6.3f}, exact {r_x / 1e6:6.3f} "
                  f"M member-steps/s (exact/small {r_x / r_s:.2f})")
