"""Shared setup of the aiding tests: the CSV reader and the common [aiding] prior and fix tables."""
from __future__ import annotations

import numpy as np

#: the filter's prior and a 2-minute, 30 m position fix (appended to a scenario's [aiding] table)
PRIOR_AND_FIX = """
[aiding.prior]
tilt = "1 arcmin"
azimuth = "30 arcmin"
gyro_drift = "0.01 deg/h"
accel_bias = "50 ug"

[aiding.position_fix]
interval = "2 min"
sigma = "30 m"
"""


def read_csv(path) -> dict[str, np.ndarray]:
    """{column name: values} of a results CSV (one header line)."""
    with open(path) as f:
        head = f.readline().strip().split(",")
    data = np.genfromtxt(path, delimiter=",", skip_header=1)
    return {h: data[:, i] for i, h in enumerate(head)}
