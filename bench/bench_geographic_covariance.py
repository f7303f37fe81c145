"""Covariance of the geographic (I-21 type) system: the two timed cases of
docs/stochastic.md "Speed" for ``[system] kind = "geographic"`` (and the orthodromic ones
beside them, measured in the same process under the same load).

    python3 bench/bench_geographic_covariance.py [--quick]

Reuses the scenarios and sigmas of bench/bench_stochastic.py. Prints one JSON object.
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_stochastic import CPU, NOISE, SIGMAS, best, cruise_8h  # noqa: E402

from inslab.errormodel.covariance import covariance  # noqa: E402
from inslab.scenario import RunSettings, Scenario, SystemSettings  # noqa: E402


def main(quick=False):
    rep = 3 if quick else 7
    out = {}
    for kind in ("geographic", "orthodromic"):
        sys_ = SystemSettings(kind)
        parked = Scenario(run=RunSettings(24 * 3600.0, 0.1, 60.0), noise=NOISE, system=sys_)
        covariance(parked, SIGMAS)
        out[f"{kind}_covariance_parked_24h_s"] = best(lambda: covariance(parked, SIGMAS), rep,
                                                      f"{kind}_covariance_parked_24h")
        cruise = cruise_8h().replace(system=sys_)
        covariance(cruise, SIGMAS)
        out[f"{kind}_covariance_cruise_8h_s"] = best(lambda: covariance(cruise, SIGMAS), max(1, rep // 2),
                                                     f"{kind}_covariance_cruise_8h")
    out.update(CPU)
    out["load_average"] = os.getloadavg()[0]
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main("--quick" in sys.argv)
