"""Speed of the alignment kernel (inslab.alignment._kernel): member-steps per second of a
double gyrocompassing (25 min, step 0.1 s, exact model) for one member and for a Monte Carlo
block, and the NumPy twin for comparison. Run: python3 bench/alignment.py"""
from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from inslab.alignment.run import run_members  # noqa: E402
from inslab.errors import N_ERROR_PARAMS  # noqa: E402
from inslab.scenario import AlignmentSettings  # noqa: E402


def rate(members, backend="kernel", repeat=3):
    st = AlignmentSettings(mode="double_gyrocompassing", model="exact", step=0.1)
    rng = np.random.default_rng(1)
    errs = rng.standard_normal((members, N_ERROR_PARAMS)) * 1e-7
    lat = rng.uniform(0.0, 1.2, members)
    run_members(st, errs[:1], lat[:1], backend=backend, decimation="stages")  # compile / warm up
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        run_members(st, errs, lat, initial=(0.01, 0.01, 0.1), backend=backend, decimation="stages")
        ts.append(time.perf_counter() - t)
    steps = 15000 * members
    return steps / statistics.median(ts)


if __name__ == "__main__":
    print(f"kernel, 1 member:      {rate(1) / 1e6:8.2f} M member-steps/s")
    print(f"kernel, 2000 members:  {rate(2000) / 1e6:8.2f} M member-steps/s")
    print(f"numpy twin, 200 members: {rate(200, 'numpy', 1) / 1e6:6.2f} M member-steps/s")
