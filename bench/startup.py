"""Start-up of the command line: ``inslab demo`` with an empty numba cache (cold) and with a warm
one, and a cached ``inslab run`` of the default scenario, this tree and a previous version side
by side (issue 26).

Each command runs in a fresh process (``python -m inslab.cli``) with the package under test on
PYTHONPATH: the previous version from a ``git archive`` copy of ``--base``, with its own numba
cache and its own ahead-of-time kernel module (built here for both trees when missing, as
``pip install .`` does), in interleaved rounds (base, this, base, this, ...), so that a load that
comes and goes affects both alike (who goes first alternates). Per round and tree: one cold ``demo`` (a new, empty numba
cache and an empty cache of pint's parsed definitions: what a first run after installing
meets), one warm ``demo`` and one warm ``run`` (both caches filled beforehand). A figure is the
median over the rounds; a ratio is the ratio of the medians, with the spread of the per-round
ratios as its noise. Without the ahead-of-time module (INSLAB_NO_AOT=1: the JIT kernels only)
this tree's cold ``demo`` is measured as well. Python's bytecode is cached, as in an installed
package (``pip install`` compiles it), in a folder per tree (``PYTHONPYCACHEPREFIX``; the source
trees stay untouched). The machine's load average is recorded before and after.

Run: python3 bench/startup.py [--base REV] [--rounds N]   (prints the figures as JSON;
bench/run.py calls :func:`measure` and writes them into docs/performance.md)
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the version before issue 26 (lazy imports on the run path, the AOT error-columns kernel)
DEFAULT_BASE = "5866e70"
#: wall-clock bound of one command [s] (a cold JIT demo takes ~10 s on an idle machine)
COMMAND_TIMEOUT_S = 600
#: wall-clock bound of building one tree's ahead-of-time module [s]
BUILD_TIMEOUT_S = 900


def load() -> str:
    """The 1, 5 and 15 min load averages, e.g. ``"0.52 0.97 1.31"``."""
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def spread(ratios) -> float:
    """Noise of a set of per-round ratios: (max - min) / median."""
    m = statistics.median(ratios)
    return (max(ratios) - min(ratios)) / m if m else float("nan")


def base_tree(ref: str, tmp: Path) -> Path:
    """``src/`` of git revision ``ref`` extracted into ``tmp`` (git archive)."""
    tmp.mkdir(parents=True, exist_ok=True)
    arch = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "src"], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=arch, check=True)
    return tmp / "src"


#: where each tree's bytecode is cached (set by measure(): a folder per tree in its temporary
#: folder), as an installed package has it; None: as the environment says
PYCACHE = {}


def _env(src: Path, **extra) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), MPLBACKEND="Agg")
    env.pop("INSLAB_NO_AOT", None)
    if PYCACHE.get(src):
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(PYCACHE[src])
    env.update({k: str(v) for k, v in extra.items()})
    return env


_AOT_PROBE = "import inslab._kernels.aot as a; print(a.load() is not None)"


def ensure_aot(src: Path, cwd: Path) -> dict:
    """Build the ahead-of-time module of the tree ``src`` when it is missing or stale; returns
    {"built_s": seconds or None, "fresh": whether the tree then loads it}."""
    def fresh() -> bool:
        p = subprocess.run([sys.executable, "-c", _AOT_PROBE], env=_env(src), cwd=cwd, capture_output=True,
                           text=True, timeout=COMMAND_TIMEOUT_S)
        return p.returncode == 0 and p.stdout.strip().endswith("True")

    if fresh():
        return {"built_s": None, "fresh": True}
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "inslab._kernels.aot"], env=_env(src), cwd=cwd, capture_output=True,
                   text=True, timeout=BUILD_TIMEOUT_S)
    return {"built_s": time.perf_counter() - t, "fresh": fresh()}


def command(src: Path, args: list, numba_cache: Path, unit_cache: Path, cwd: Path, **extra) -> tuple[float, float, str]:
    """Wall-clock time [s] and CPU time (user + system of the process and its children) [s] of
    ``python -m inslab.cli ARGS`` with the package in ``src``, and its stderr."""
    env = _env(src, NUMBA_CACHE_DIR=numba_cache, INSLAB_UNIT_CACHE=unit_cache, **extra)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "inslab.cli", *map(str, args)], env=env, cwd=cwd,
                       capture_output=True, text=True, timeout=COMMAND_TIMEOUT_S)
    dt = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise RuntimeError(f"inslab {' '.join(map(str, args))} ({src}) failed: {p.stderr.strip()[-500:]}")
    return dt, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime), p.stderr


def _notice(stderr: str) -> str:
    return next((ln for ln in stderr.splitlines() if ln.startswith("compiling")), "")


def measure(base: str | None = DEFAULT_BASE, rounds: int = 5, jit_rounds: int = 3, verbose: bool = True) -> dict:
    """The start-up figures of this tree and (``base``) of a previous version, interleaved.

    Returns {"this": side, "base": side or None, "speedup": {...}, "jit": {...}, "load_before",
    "load_after", "base_ref", "rounds"}; a side holds cold_s, warm_s, run_s (medians of the
    wall-clock times [s]) and cold_cpu_s, warm_cpu_s, run_cpu_s (of the CPU times: under load
    closer to what an idle machine's wall clock shows), ratio and ratio_cpu (cold / warm), their
    per-round lists, the noise of the ratios, the compile notice of a cold run and its
    ahead-of-time module's state; "speedup" holds base / this of each of the six figures."""
    res = {"base_ref": base, "rounds": rounds, "load_before": load()}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sides = {"this": ROOT / "src"}
        if base:
            sides["base"] = base_tree(base, tmp / "base")
        PYCACHE.clear()
        PYCACHE.update({src: tmp / f"pycache-{name}" for name, src in sides.items()})
        aot = {name: ensure_aot(src, tmp) for name, src in sides.items()}
        #: per tree and figure, the rounds' wall-clock and CPU times [s]
        runs = {name: {k: [] for k in ("cold", "warm", "run", "cold_cpu", "warm_cpu", "run_cpu")} for name in sides}
        notices = {name: "" for name in sides}

        def demo(name, cache, units):
            return command(sides[name], ["demo", "--out", tmp / f"o-{name}"], cache, units, tmp)

        def run(name):
            cfg = sides[name] / "inslab" / "data" / "default.toml"
            return command(sides[name], ["run", cfg, "--out", tmp / f"r-{name}"], tmp / f"warm-{name}",
                           tmp / f"units-{name}", tmp)

        for name in sides:  # fill the warm caches (numba's, pint's, the bytecode)
            for _ in range(2):
                demo(name, tmp / f"warm-{name}", tmp / f"units-{name}")
            run(name)
        for r in range(rounds):
            for name in (list(sides) if r % 2 == 0 else list(sides)[::-1]):  # who goes first alternates
                side = runs[name]
                for key, (wall, cpu, err) in (
                        ("cold", demo(name, tmp / f"cold-{name}-{r}", tmp / f"units-cold-{name}-{r}")),
                        ("warm", demo(name, tmp / f"warm-{name}", tmp / f"units-{name}")),
                        ("run", run(name))):
                    side[key].append(wall)
                    side[key + "_cpu"].append(cpu)
                    if key == "cold":
                        notices[name] = notices[name] or _notice(err)
            if verbose:
                print(f"round {r + 1}/{rounds}: " + "; ".join(
                    f"{n} cold {runs[n]['cold'][-1]:.2f} warm {runs[n]['warm'][-1]:.2f} run {runs[n]['run'][-1]:.2f} s "
                    f"(CPU {runs[n]['cold_cpu'][-1]:.2f}, {runs[n]['warm_cpu'][-1]:.2f}, {runs[n]['run_cpu'][-1]:.2f})"
                    for n in sides) + f"; load {load()}", flush=True)
        med = statistics.median
        for name, side in runs.items():
            res[name] = {"notice": notices[name], "aot": aot[name]}
            for sfx in ("", "_cpu"):
                ratios = [c / w for c, w in zip(side["cold" + sfx], side["warm" + sfx])]
                res[name].update({f"cold{sfx}_s": med(side["cold" + sfx]), f"warm{sfx}_s": med(side["warm" + sfx]),
                                  f"run{sfx}_s": med(side["run" + sfx]),
                                  f"ratio{sfx}": med(side["cold" + sfx]) / med(side["warm" + sfx]),
                                  f"round_ratios{sfx}": ratios, f"noise{sfx}": spread(ratios),
                                  **{f"round_{k}{sfx}_s": side[k + sfx] for k in ("cold", "warm", "run")}})
        if base:
            b, c = runs["base"], runs["this"]
            res["speedup"] = {}
            for key in ("cold", "warm", "run", "cold_cpu", "warm_cpu", "run_cpu"):
                per_round = [x / y for x, y in zip(b[key], c[key])]
                res["speedup"][key] = {"speedup": med(b[key]) / med(c[key]), "round_speedups": per_round,
                                       "noise": spread(per_round)}
        cold_jit = []
        notice = ""
        for r in range(jit_rounds):  # this tree without its ahead-of-time module
            dt, _, err = command(sides["this"], ["demo", "--out", tmp / "o-jit"], tmp / f"cold-jit-{r}",
                                 tmp / f"units-cold-jit-{r}", tmp, INSLAB_NO_AOT=1)
            cold_jit.append(dt)
            notice = notice or _notice(err)
        res["jit"] = {"cold_s": statistics.median(cold_jit) if cold_jit else None, "round_cold_s": cold_jit,
                      "notice": notice}
        if cold_jit:
            res["jit"]["ratio"] = res["jit"]["cold_s"] / res["this"]["warm_s"]
    PYCACHE.clear()
    res["load_after"] = load()
    return res


def sections(res) -> dict:
    """The table's sections of the start-up figures (bench/startup.py) from ``res["startup"]``:
    this tree's cold / warm ratio (with its noise), its cached run, and the speed-ups over the
    previous version (each with the spread of its per-round ratios)."""
    st = res.get("startup") or {}
    this = st.get("this")
    if not this:
        return {}
    out = {"startup_this": {"ratio": this["ratio"], "noise": this["noise"]},
           "startup_this_cpu": {"ratio": this.get("ratio_cpu"), "noise": this.get("noise_cpu")},
           "startup_run_this": {"run_s": this["run_s"], "run_cpu_s": this.get("run_cpu_s")}}
    for key in ("run", "warm", "cold", "run_cpu"):
        sp = (st.get("speedup") or {}).get(key)
        if sp:
            out[f"startup_{key}"] = sp
    return out


def other_figures(st: dict, fmt) -> list[str]:
    """The "Other figures" lines of docs/performance.md from the figures ``st`` of :func:`measure`
    (``fmt(value, unit)`` formats a value as bench/run.py does)."""
    lines = []
    a, j = st["this"], st.get("jit") or {}
    lines.append(f"- `inslab demo`: warm {fmt(a['warm_s'], 's')}; empty numba cache "
                 f"{fmt(a['cold_s'], 's')} with the ahead-of-time kernel module"
                 + (f" (notice: \"{a['notice']}\")" if a.get("notice") else " (nothing compiled)")
                 + (f", {fmt(j['cold_s'], 's')} without it (JIT only, ratio {j['ratio']:.2f}; its notice: "
                    f"\"{j['notice']}\")" if j.get("cold_s") else "")
                 + (f"; building the module took {fmt(a['aot']['built_s'], 's')}"
                    if (a.get("aot") or {}).get("built_s") else "") + ".")
    b = st.get("base")
    if b:
        sp = st["speedup"]
        lines.append(f"- the previous version ({st['base_ref']}), side by side in the same rounds: cold "
                     f"`inslab demo` {fmt(b['cold_s'], 's')}, warm {fmt(b['warm_s'], 's')} (cold / warm "
                     f"{b['ratio']:.2f}), cached `inslab run` {fmt(b['run_s'], 's')}; this version "
                     f"{fmt(a['cold_s'], 's')}, {fmt(a['warm_s'], 's')}, {fmt(a['run_s'], 's')}: speed-ups "
                     f"{sp['cold']['speedup']:.2f}x, {sp['warm']['speedup']:.2f}x and "
                     f"{sp['run']['speedup']:.2f}x (per-round ratios "
                     + "; ".join(f"{k} " + ", ".join(f"{x:.2f}" for x in sp[k]['round_speedups'])
                                 for k in ("cold", "warm", "run")) + ").")
    if a.get("run_cpu_s") is not None:
        lines.append("- CPU time (user + system) of the same processes, medians: this version cold `inslab demo` "
                     f"{fmt(a['cold_cpu_s'], 's')}, warm {fmt(a['warm_cpu_s'], 's')}, `inslab run` "
                     f"{fmt(a['run_cpu_s'], 's')}" + (
                         f"; the previous version {fmt(b['cold_cpu_s'], 's')}, {fmt(b['warm_cpu_s'], 's')}, "
                         f"{fmt(b['run_cpu_s'], 's')} (speed-ups {st['speedup']['cold_cpu']['speedup']:.2f}x, "
                         f"{st['speedup']['warm_cpu']['speedup']:.2f}x, {st['speedup']['run_cpu']['speedup']:.2f}x)"
                         if b and b.get("run_cpu_s") is not None else "") + ".")
    lines.append(f"- load average (1, 5, 15 min) during the start-up figures: {st.get('load_before')} before, "
                 f"{st.get('load_after')} after ({st.get('rounds')} interleaved rounds).")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", default=DEFAULT_BASE, help="git revision to compare with ('' for none)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds")
    ap.add_argument("--jit-rounds", type=int, default=3, help="cold runs without the ahead-of-time module")
    ap.add_argument("--json", help="also write the figures to this file")
    a = ap.parse_args(argv)
    if a.rounds < 1 or a.jit_rounds < 0:
        ap.error("--rounds must be >= 1 and --jit-rounds >= 0")
    res = measure(a.base or None, a.rounds, a.jit_rounds)
    text = json.dumps(res, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
