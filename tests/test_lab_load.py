"""The lab under load (docs/performance.md, "Lab under load"; issue 25).

- ``bench/locustfile.py`` headless against a real ``inslab lab`` server (a child process on a
  free loopback port): 20 users doing the lab's flows (simulate, compare, covariance, align, a
  report job) for ``INSLAB_LOAD_S`` seconds (15 in CI; 60 for the figures in the docs): no
  failure (a busy 429 with Retry-After is correct behaviour, anything else not 2xx fails), every
  flow exercised, the server's memory (RSS) bounded after the load.
- One misbehaving client does not stall the others: a client trickling a body and one that
  requests a large CSV and never reads it, while other users' runs complete in bounded time.
"""
from __future__ import annotations

import csv
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

httpx = pytest.importorskip("httpx")
psutil = pytest.importorskip("psutil")
if __import__("importlib.util").util.find_spec("locust") is None:  # not imported here: gevent patches the process
    pytest.skip("locust is not installed", allow_module_level=True)

from conftest import child_env, start_lab, stop_lab  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LOCUSTFILE = ROOT / "bench" / "locustfile.py"
DURATION_S = int(os.environ.get("INSLAB_LOAD_S", "15"))
USERS = 20
#: RSS growth allowed over the load [MB]: the lab keeps 32 jobs' results (<= 20 000 rows each)
#: and 128 parsed scenarios; a leak of one response per request (~0.5 MB each, hundreds of
#: requests) would exceed it
RSS_GROWTH_MB = 400


@pytest.fixture(scope="module")
def server():
    proc, url = start_lab()
    # warm: the first run of each flow loads (or compiles) its kernels
    for path, body in (("/api/simulate", {"run": {"duration": "1 min"}}), ("/api/compare", {"run": {"duration": "1 min"}}),
                       ("/api/covariance", {"scenario": {"run": {"duration": "1 min"},
                                                         "noise": {"gyro_arw": "0.002 deg/h**0.5"}}}),
                       ("/api/align", {"alignment": {"mode": "emergency"}})):
        assert httpx.post(url + path, json=body, timeout=300).status_code == 200, path
    yield url, proc
    stop_lab(proc)


def _rss_mb(pid: int) -> float:
    return psutil.Process(pid).memory_info().rss / 2**20


def test_twenty_users_doing_the_labs_flows(server, tmp_path):
    url, proc = server
    rss0 = _rss_mb(proc.pid)
    exe = os.path.join(os.path.dirname(sys.executable), "locust")
    prefix = tmp_path / "load"
    cmd = [exe, "-f", str(LOCUSTFILE), "--headless", "-u", str(USERS), "-r", "10", "-t", f"{DURATION_S}s",
           "--host", url, "--csv", str(prefix), "--only-summary", "--stop-timeout", "30", "--loglevel", "WARNING"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=DURATION_S + 180, cwd=tmp_path,
                       env=child_env())
    rows = {r["Name"]: r for r in csv.DictReader(open(f"{prefix}_stats.csv", encoding="utf-8"))}
    failures = Path(f"{prefix}_failures.csv").read_text(encoding="utf-8")
    total = rows["Aggregated"]
    assert int(total["Failure Count"]) == 0, failures + p.stderr[-3000:]
    for name in ("/api/simulate", "/api/compare", "/api/covariance", "/api/align", "/api/jobs"):
        assert name in rows and int(rows[name]["Request Count"]) > 0, (name, list(rows))
    sim = rows["/api/simulate"]
    p95 = float(sim["95%"]) / 1e3
    time.sleep(2)
    rss1 = _rss_mb(proc.pid)
    assert rss1 - rss0 < RSS_GROWTH_MB, (rss0, rss1)
    assert httpx.get(url + "/api/health", timeout=10).status_code == 200
    load = os.getloadavg()
    summary = {"users": USERS, "duration_s": DURATION_S, "requests": int(total["Request Count"]),
               "failures": int(total["Failure Count"]), "simulate_requests": int(sim["Request Count"]),
               "simulate_median_s": float(sim["50%"]) / 1e3, "simulate_p95_s": p95,
               "requests_per_s": float(total["Requests/s"]), "rss_before_mb": round(rss0, 1),
               "rss_after_mb": round(rss1, 1), "loadavg": [round(x, 2) for x in load]}
    out = Path(os.environ.get("INSLAB_ARTIFACTS", ROOT / "tests" / "artifacts"))
    out.mkdir(parents=True, exist_ok=True)
    (out / "lab_load.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
    print("\nlab under load:", summary)
    # a bound well above what the shared 2-core machine gives (docs/performance.md), so that only
    # a stall -- a run waiting on another client, a lock held across requests -- fails it
    assert p95 < 60.0, summary


def _trickle(url, stop, sent):
    """A client sending a JSON body one byte every 50 ms (within the body bound)."""
    host, port = url.removeprefix("http://").split(":")
    body = json.dumps({"run": {"duration": "1 min"}, "pad": "x" * 2000}).encode()
    with socket.create_connection((host, int(port)), timeout=30) as s:
        s.sendall(b"POST /api/validate HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                  b"Content-Length: " + str(len(body)).encode() + b"\r\n\r\n")
        for b in body:
            if stop.is_set():
                return
            s.sendall(bytes([b]))
            sent.append(1)
            time.sleep(0.05)


def _slow_reader(url, stop, opened):
    """A client asking for a large CSV (20 000 rows) and reading nothing until told to stop."""
    host, port = url.removeprefix("http://").split(":")
    body = json.dumps({"run": {"duration": "20000 s", "step": "0.5 s", "output_interval": "1 s"}}).encode()
    with socket.create_connection((host, int(port)), timeout=30) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        s.sendall(b"POST /api/simulate/csv HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                  b"Content-Length: " + str(len(body)).encode() + b"\r\n\r\n" + body)
        opened.set()
        stop.wait(120)


def test_a_misbehaving_client_does_not_stall_the_others(server):
    url, _ = server
    stop, opened, sent = threading.Event(), threading.Event(), []
    big = httpx.post(url + "/api/validate", content=b"{" + b" " * (300 * 1024) + b"}",
                     headers={"Content-Type": "application/json"}, timeout=30)
    assert big.status_code == 413  # a huge body: refused at once, not read into memory
    threads = [threading.Thread(target=_trickle, args=(url, stop, sent), daemon=True),
               threading.Thread(target=_slow_reader, args=(url, stop, opened), daemon=True)]
    for t in threads:
        t.start()
    try:
        assert opened.wait(30)
        time.sleep(1.0)
        took = []
        for _ in range(5):  # other users meanwhile: each run answered, in bounded time
            t0 = time.monotonic()
            r = httpx.post(url + "/api/simulate", json={"run": {"duration": "10 min"}}, timeout=60)
            took.append(time.monotonic() - t0)
            assert r.status_code == 200, r.text
        assert len(sent) > 10  # the trickling client is still connected and sending
        # 10 min parked at 0.1 s is ~0.1 s of work; 15 s allows for the shared machine's load
        assert max(took) < 15.0, took
    finally:
        stop.set()
        for t in threads:
            t.join(10)
