"""Load test of the lab (``inslab lab``): users doing the lab's real flows.

Each user, like a student at the page, runs the Lab tab's scenario (``POST /api/simulate``),
the three-way comparison (``/api/compare``), the covariance envelopes (``/api/covariance``),
an alignment (``/api/align``) and now and then a report job (``POST /api/jobs`` kind report,
polled until done). A busy answer is correct behaviour, not an error, when it is a 429 with
``Retry-After`` (the user waits that long); anything else that is not 2xx is a failure.

Headless::

    inslab lab --port 8050 --no-browser &
    locust -f bench/locustfile.py --headless -u 20 -r 5 -t 60s --host http://127.0.0.1:8050

``tests/test_lab_load.py`` runs it against a fresh server (15 s in CI; ``INSLAB_LOAD_S=60`` for
the minute whose figures docs/performance.md states, "Lab under load").
"""
from __future__ import annotations

import time

from locust import HttpUser, between, task

#: the Lab tab's default run: 1 h parked at Moscow, tau = 0.1 s, output every 10 s (36 000 steps)
SCENARIO = {"run": {"duration": "1 h", "step": "0.1 s", "output_interval": "10 s"},
            "start": {"latitude": "55.75 deg", "longitude": "37.62 deg"},
            "errors": {"gyro_drift": ["0.01 deg/h", "0.01 deg/h", "0.05 deg/h"], "accel_bias": ["100 ug", "100 ug"]}}
NOISE = {"gyro_arw": "0.002 deg/h**0.5", "accel_vrw": "20 ug/Hz**0.5"}
ALIGN = {"start": {"latitude": "55.75 deg", "longitude": "37.62 deg"},
         "alignment": {"mode": "normal_15", "initial_tilt": ["30 arcmin", "-20 arcmin"], "initial_azimuth": "2 deg"}}


def _busy_ok(resp) -> bool:
    """A 429 with a Retry-After of at least 1 s is the lab saying "busy" as it should."""
    return resp.status_code == 429 and resp.headers.get("Retry-After", "").isdigit() and \
        int(resp.headers["Retry-After"]) >= 1


class LabUser(HttpUser):
    wait_time = between(0.5, 2.0)

    def _post(self, path, body, name=None):
        with self.client.post(path, json=body, name=name or path, catch_response=True) as resp:
            if resp.status_code == 200:
                resp.success()
            elif _busy_ok(resp):
                resp.success()
                time.sleep(min(5, int(resp.headers["Retry-After"])))
            else:
                resp.failure(f"{resp.status_code}: {resp.text[:200]}")
            return resp

    @task(6)
    def simulate(self):
        self._post("/api/simulate", SCENARIO)

    @task(2)
    def compare(self):
        self._post("/api/compare", SCENARIO)

    @task(2)
    def covariance(self):
        self._post("/api/covariance", {"scenario": {**SCENARIO, "noise": NOISE},
                                       "sigmas": {"errors": {"gyro_drift": ["0.01 deg/h"] * 3}}})

    @task(2)
    def align(self):
        self._post("/api/align", ALIGN)

    @task(1)
    def report(self):
        resp = self._post("/api/jobs", {"kind": "report", "studies": ["coriolis"], "quick": True})
        if resp.status_code != 200:
            return
        job = resp.json()["id"]
        t_end = time.monotonic() + 120
        while time.monotonic() < t_end:  # poll as the page does (bounded)
            with self.client.get(f"/api/jobs/{job}?wait=2", name="/api/jobs/{id}", catch_response=True) as st:
                if st.status_code != 200:
                    st.failure(f"{st.status_code}: {st.text[:200]}")
                    return
                state = st.json()["state"]
                if state == "failed":
                    st.failure(st.json().get("error") or "job failed")
                    return
                st.success()
                if state != "running" and state != "queued":
                    return
