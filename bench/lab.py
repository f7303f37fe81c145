"""Benchmark of the interactive lab's API: round trips through a real `inslab lab` server.

Run: python3 bench/lab.py [--repeat 30] [--json out.json]

Starts `inslab lab` on a free loopback port in a child process, warms it up, then measures
over HTTP (one keep-alive connection, like the page):

- POST /api/simulate of a 1 h parked run at tau = 0.1 s (the default scenario: 36 000 steps,
  361 output rows, every column) with a new factor value each time (as when a factor moves):
  median and 90th percentile of the round trip [ms]; and the same scenario again (the server
  has it built already);
- POST /api/compare of the same scenario (direct + linear + closed form);
- POST /api/jobs?wait=1 of the same run (what the page sends);
- POST /api/covariance of the same scenario with sensor noise (gyro ARW, bias instability,
  accelerometer VRW) and its error factors as the 1-sigma constants (what the Covariance tab
  sends), parked (expm) and cruising at 250 m/s (RK4 along the reference), a new noise value
  each time;
- eight users at once (eight threads, eight different scenarios): wall time of the batch.

The factor-change redraw in the browser (debounce + run + plotly redraw) is measured by
tests/test_lab_browser.py and written to tests/artifacts/lab_timing.json.
Speed is measured here, never in the unit tests.
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _timed(fn, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(1e3 * (time.perf_counter() - t))
    ts.sort()
    return {"median_ms": statistics.median(ts), "p90_ms": ts[int(0.9 * (len(ts) - 1))], "min_ms": ts[0],
            "repeat": repeat}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    args = ap.parse_args(argv)

    import httpx

    sys.path.insert(0, str(ROOT / "src"))
    from inslab.lab.service import default_raw

    port = _free_port()
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = str(ROOT / "src") + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    proc = subprocess.Popen([sys.executable, "-m", "inslab.cli", "lab", "--port", str(port), "--no-browser"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    out = {"load_before": os.getloadavg()}
    try:
        t_end = time.monotonic() + 120
        while True:
            try:
                if httpx.get(base + "/api/health", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > t_end or proc.poll() is not None:
                raise SystemExit("inslab lab did not start")
            time.sleep(0.2)
        raw = default_raw()

        def cov_body(kind, k):
            sc = copy.deepcopy(raw)
            sc["noise"] = {"gyro_arw": f"{0.002 + 1e-7 * k} deg/h**0.5", "gyro_bias_instability": "0.003 deg/h",
                           "gyro_correlation_time": "600 s", "accel_vrw": "20 ug/Hz**0.5"}
            if kind == "cruise":
                sc["motion"] = {"kind": "cruise", "speed": "250 m/s"}
            return {"scenario": sc, "sigmas": {"errors": sc["errors"]}}
        with httpx.Client(base_url=base, timeout=60) as c:
            def post(path, body):
                r = c.post(path, json=body)
                r.raise_for_status()
                return r

            for _ in range(3):  # warm: numba cache, first-use imports
                post("/api/simulate", raw)
                post("/api/compare", raw)
                post("/api/jobs?wait=1", {"kind": "simulate", "scenario": raw})
                for body in (cov_body("parked", 0), cov_body("cruise", 0)):
                    post("/api/covariance", body)
            size = len(post("/api/simulate", raw).content)
            counter = iter(range(10**6))

            def fresh():  # a new factor value each time, as when a student moves a factor
                sc = copy.deepcopy(raw)
                sc["errors"]["gyro_drift"][1] = f"{0.01 + 1e-6 * next(counter)} deg/h"
                return sc

            out["simulate_1h_tau0.1"] = _timed(lambda: post("/api/simulate", fresh()), args.repeat)
            out["simulate_1h_tau0.1"]["response_bytes"] = size
            out["simulate_1h_tau0.1_same_scenario"] = _timed(lambda: post("/api/simulate", raw), args.repeat)
            out["compare_1h_tau0.1"] = _timed(lambda: post("/api/compare", fresh()), max(5, args.repeat // 3))
            for kind in ("parked", "cruise"):
                size = len(post("/api/covariance", cov_body(kind, 0)).content)
                key = f"covariance_1h_{kind}"
                out[key] = _timed(lambda: post("/api/covariance", cov_body(kind, next(counter))), args.repeat)
                out[key]["response_bytes"] = size
            out["job_simulate_1h_tau0.1"] = _timed(
                lambda: post("/api/jobs?wait=1", {"kind": "simulate", "scenario": fresh()}), args.repeat)

        def eight():
            users = []
            for k in range(8):
                sc = copy.deepcopy(raw)
                sc["errors"]["gyro_drift"][0] = f"{0.01 * (k + 1)} deg/h"
                users.append(sc)
            barrier = threading.Barrier(8)

            def user(sc):
                with httpx.Client(base_url=base, timeout=60) as c:
                    barrier.wait(30)
                    c.post("/api/simulate", json=sc).raise_for_status()

            ths = [threading.Thread(target=user, args=(sc,)) for sc in users]
            for th in ths:
                th.start()
            for th in ths:
                th.join(60)

        out["eight_users_1h_tau0.1"] = _timed(eight, 5)
        out["load_after"] = os.getloadavg()
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
    text = json.dumps(out, indent=2)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n", encoding="utf-8")
    return out


if __name__ == "__main__":
    main()
