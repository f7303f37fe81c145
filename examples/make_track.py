"""Write examples/track.csv: a SYNTHETIC recorded track (no real flight: see docs/config.md).

A 30 min flight from Moscow Sheremetyevo's area at 230 m/s footprint speed on WGS-84: 8 min
straight along the geodesic at azimuth 45 deg while climbing from 9000 m to 10000 m (a smooth
cosine ramp of the altitude), a 90 deg right turn at up to 1.5 deg/s (the turn rate ramped up
and down over 20 s each: 6.0 m/s^2 of lateral acceleration at the peak), then straight on. The
footprint is stepped with GeographicLib's direct geodesic problem every 0.05 s (the azimuth
carried along each step by the geodesic, plus the turn), and every 5th second is written:
time [s], latitude [deg], longitude [deg], altitude [m].

    python examples/make_track.py            # rewrites examples/track.csv
"""
from __future__ import annotations

import math
from pathlib import Path

from geographiclib.geodesic import Geodesic

SPEED = 230.0          # footprint speed [m/s]
STEP = 0.05            # integration step [s]
EVERY = 5.0            # output interval [s]
DURATION = 1800.0      # [s]
START = (55.97, 37.41, 45.0)  # latitude, longitude [deg], azimuth [deg]


def turn_rate(t: float) -> float:
    """[deg/s]: 0 until 480 s, ramped (raised cosine) to 1.5 deg/s over 20 s, held, ramped down;
    the hold is chosen so that the turn is 90 deg."""
    peak, ramp, t0 = 1.5, 20.0, 480.0
    hold = 90.0 / peak - ramp          # each ramp turns peak*ramp/2
    t1, t2, t3 = t0 + ramp, t0 + ramp + hold, t0 + 2 * ramp + hold
    if t < t0 or t > t3:
        return 0.0
    if t < t1:
        return peak * 0.5 * (1.0 - math.cos(math.pi * (t - t0) / ramp))
    if t <= t2:
        return peak
    return peak * 0.5 * (1.0 + math.cos(math.pi * (t - t2) / ramp))


def altitude(t: float) -> float:
    """[m]: 9000 m rising to 10000 m between 60 s and 420 s by a raised cosine."""
    if t <= 60.0:
        return 9000.0
    if t >= 420.0:
        return 10000.0
    return 9000.0 + 500.0 * (1.0 - math.cos(math.pi * (t - 60.0) / 360.0))


def rows():
    g = Geodesic.WGS84
    lat, lon, azi = START
    n = round(DURATION / STEP)
    every = round(EVERY / STEP)
    for k in range(n + 1):
        t = k * STEP
        if k % every == 0:
            yield t, lat, lon, altitude(t)
        # midpoint rule for the turn: the azimuth turns by the rate at the middle of the step
        azi += 0.5 * STEP * turn_rate(t + 0.25 * STEP)
        p = g.Direct(lat, lon, azi, SPEED * STEP)
        lat, lon, azi = p["lat2"], p["lon2"], p["azi2"] + 0.5 * STEP * turn_rate(t + 0.75 * STEP)


def main(path: Path = Path(__file__).with_name("track.csv")) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write("# SYNTHETIC track written by examples/make_track.py (not a recorded flight)\n")
        f.write("time [s],latitude [deg],longitude [deg],altitude [m]\n")
        for t, lat, lon, h in rows():
            f.write(f"{t:.2f},{lat:.9f},{lon:.9f},{h:.3f}\n")


if __name__ == "__main__":
    main()
