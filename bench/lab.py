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
tests/test_lab_browser.py and written to tests/artifacts/lab_timing.json (the Covariance tab's
noise-change redraw to tests/artifacts/lab_covariance_timing.json). With --doc, the "## Lab"
section of docs/performance.md is rewritten from these figures (the rest of the page is
bench/run.py's).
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
    ap.add_argument("--doc", action="store_true", help="rewrite the Lab section of docs/performance.md")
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
                first = post("/api/covariance", cov_body(kind, 0))
                key = f"covariance_1h_{kind}"
                out[key] = _timed(lambda: post("/api/covariance", cov_body(kind, next(counter))), args.repeat)
                out[key].update(response_bytes=len(first.content), sources=first.json()["sources"],
                                method=first.json()["method"])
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
    if args.doc:
        write_section(out, ROOT / "docs" / "performance.md")
    return out


def _browser(name):
    path = ROOT / "tests" / "artifacts" / name
    return json.loads(path.read_text(encoding="utf-8")) if path.exists() else None


def _load(triple):
    return " ".join(f"{x:.1f}" for x in triple)


def section(out) -> str:
    """The "## Lab" section of docs/performance.md from the figures of :func:`main` and the
    browser test's timing files."""
    row = lambda label, key: (f"| {label} | {out[key]['median_ms']:.0f} ms | {out[key]['p90_ms']:.0f} ms |")  # noqa: E731
    sim = out["simulate_1h_tau0.1"]["median_ms"]
    lines = ["## Lab", "",
             "Measured by `python3 bench/lab.py --doc` (HTTP round trips to a real `inslab lab` server on a loopback "
             "port, one keep-alive connection, warm; a new factor or noise value each time) and by "
             "`tests/test_lab_browser.py` (the redraws, in Chromium). The machine is shared: load average "
             f"(1, 5, 15 min) {_load(out['load_before'])} before and {_load(out['load_after'])} after the round "
             "trips.", "",
             "| figure | median | 90th pct |", "|---|---:|---:|",
             row("`POST /api/simulate`, 1 h parked at τ = 0.1 s (36 000 steps, 361 rows, all columns, "
                 f"{out['simulate_1h_tau0.1']['response_bytes'] / 1e3:.0f} kB)", "simulate_1h_tau0.1"),
             row("the same scenario again (already built by the server)", "simulate_1h_tau0.1_same_scenario"),
             row("the same through `POST /api/jobs?wait=1` (what the page sends)", "job_simulate_1h_tau0.1"),
             row("`POST /api/compare`, same scenario (direct + linear + closed form)", "compare_1h_tau0.1"),
             row("`POST /api/covariance`, same scenario parked with 3 noise kinds, its non-zero factors as 1σ "
                 f"({len(out['covariance_1h_parked']['sources'])} sources, {out['covariance_1h_parked']['method']}; "
                 f"{out['covariance_1h_parked']['response_bytes'] / 1e3:.0f} kB)", "covariance_1h_parked"),
             row("`POST /api/covariance`, the same cruising at 250 m/s "
                 f"({out['covariance_1h_cruise']['method']} along the reference)", "covariance_1h_cruise"),
             row("eight users at once, eight different scenarios, wall time of the batch", "eight_users_1h_tau0.1"),
             "",
             f"Target: 1 h parked at 0.1 s through `POST /api/simulate` ≤ 300 ms warm round trip — "
             f"{'met' if sim <= 300 else 'not met'} ({sim:.0f} ms).", "",
             "What bounds them: a simulate round trip is mostly reading the scenario's quantities with pint "
             "(remembered for the last 128 scenarios) and writing 21 columns as JSON; the kernel takes a few "
             "milliseconds. A parked covariance is SciPy's matrix exponentials (one for the constants, one "
             "Van Loan exponential per noise kind, about 20 ms each on this machine) and the JSON of the budget "
             "(every source's share of every column: most of the response); a moving one is the reference run and "
             "the RK4 kernel. In the browser most of a redraw is plotly's layout of the figures; the page also runs "
             "the direct run after the envelopes, to draw it over them.", ""]
    for name, what, target in (("lab_timing.json", "a factor change in the Lab tab (live mode) → the three plots "
                                "redrawn", 1000.0),
                               ("lab_covariance_timing.json", "a noise value changed in the Covariance tab → the "
                                "three envelope plots, the budget and the table redrawn", None)):
        doc = _browser(name)
        if doc is None:
            lines.append(f"- {what}: not measured (run tests/test_lab_browser.py first).")
            continue
        m = doc["median"]
        changes = sum(r.get("change_to_redraw_ms") is not None for r in doc["runs"])
        load = f", load average {_load(doc['load'])} at the end of the test" if doc.get("load") else ""
        verdict = (f"; target ≤ {target / 1e3:g} s — {'met' if m['change_to_redraw_ms'] <= target else 'not met'} "
                   "(measured, not asserted)") if target else " (measured, not asserted; no target)"
        lines.append(f"- Browser, {what}: median **{m['change_to_redraw_ms']:.0f} ms** from the keystroke "
                     f"({doc['debounce_ms']} ms of deliberate debounce, {m['compute_ms']:.0f} ms for the request, "
                     f"{m['draw_ms']:.0f} ms for plotly's redraw; {changes} changes{load}){verdict}.")
    return "\n".join(lines) + "\n"


def write_section(out, path: Path) -> None:
    """Replace (or append) the "## Lab" section of ``path``."""
    text = path.read_text(encoding="utf-8")
    new = section(out)
    start = text.find("\n## Lab\n")
    if start < 0:
        text = text.rstrip("\n") + "\n\n" + new
    else:
        end = text.find("\n## ", start + 1)
        text = text[:start + 1] + new + (text[end:] if end >= 0 else "")
    sys.path.insert(0, str(ROOT / "src"))
    from inslab.io import write_text

    write_text(path, text)


if __name__ == "__main__":
    main()
