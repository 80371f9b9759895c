"""Benchmark of the sweeps: runs per second for each backend, serially and on a LocalCluster of 1 and 2
workers, and the share of the workers' time spent in the runs themselves (the rest is Dask's overhead and
idle workers). Writes benchmarks/SWEEP.md and benchmarks/sweep.json.

    python -m cosim.sweep_bench                  # native: 20 parts (40 runs), fmpy: 2 parts (4 runs), T = 10
    python -m cosim.sweep_bench --baseline ../other --baseline-name abc1234   # also native on 2 workers, in turns
                                                 # with another checkout (built and packaged), whose code runs its sweeps
"""

import argparse
import json
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time

from . import sweep

ROOT = sweep.ROOT


def commit():
    """The checkout's commit, marked -dirty with changes not committed."""
    done = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT, capture_output=True, text=True)
    return done.stdout.strip() or "an unknown commit"


def cpu():
    """The CPU's model name, as /proc/cpuinfo gives it (the machine changes from session to session)."""
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "an unknown CPU"


def measure(backend, workers, parts, stop):
    """One robustness sweep; workers = 0 runs serially in this process."""
    with open(os.devnull, "w") as quiet:
        table = sweep.sweep("robustness", parts, seed=1, workers=workers or None, serial=workers == 0,
                            backend=backend, stop=stop, stream=quiet)
    _, info = sweep.read_info(table)
    runs = table.num_rows
    in_runs = sum(table.column("seconds").to_pylist())
    wall = info["wall_seconds"]
    return {"backend": backend, "workers": workers, "runs": runs, "stop": stop,
            "setup_seconds": info["setup_seconds"], "wall_seconds": wall, "runs_per_second": runs / wall,
            "seconds_per_run": in_runs / runs,
            # The workers' time in run_case over the time they were there for (serial: the one process).
            "simulation_share": in_runs / (wall * max(workers, 1)),
            "statuses": sorted(set(table.column("status").to_pylist()))}


def measure_in(checkout, backend, workers, parts, stop):
    """measure() as the cosim package of a checkout does it, with its master and its SSP, in a process of
    its own."""
    code = f"import json; from cosim import sweep_bench; print(json.dumps(sweep_bench.measure({backend!r}, {workers}, {parts}, {stop})))"
    done = subprocess.run([sys.executable, "-c", code], cwd=checkout, env={**os.environ, "PYTHONPATH": str(checkout)},
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"the sweep of {checkout} failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def in_turns(baseline, rounds, parts, stop):
    """Runs per second of a 2-worker native sweep of this checkout and of the baseline, taking turns: the
    median, least and largest of each, and the median of the ratios of the rounds (the machine's speed
    changes from minute to minute; a round shares its moment)."""
    ours, theirs = [], []
    for _ in range(rounds):
        ours.append(measure_in(ROOT, "native", 2, parts, stop)["runs_per_second"])
        theirs.append(measure_in(baseline, "native", 2, parts, stop)["runs_per_second"])
    spread = lambda x: {"median": statistics.median(x), "least": min(x), "largest": max(x), "all": x}
    return {"today": spread(ours), "baseline": spread(theirs),
            "ratio": statistics.median(a / b for a, b in zip(ours, theirs))}


def turns_markdown(turns, name, parts):
    cell = lambda s: f"{s['median']:.2f} ({s['least']:.2f} - {s['largest']:.2f})"
    return "\n".join([
        f"## Against {name}: native, 2 workers, {len(turns['today']['all'])} rounds in turns", "",
        f"Each round runs a sweep of {parts} parts ({2 * parts} runs) with this checkout's code, then one with {name}'s "
        "(its cosim package, master and SSP). Runs per second: median (least - largest); ratio: the median of "
        "the rounds' ratios.", "",
        "| today | " + name + " | ratio |", "|---|---|---|",
        f"| {cell(turns['today'])} | {cell(turns['baseline'])} | {turns['ratio']:.2f} |", ""])


def markdown(rows, stop):
    lines = [f"# Sweep throughput (robustness study, T = {stop}, both modes)", "",
             f"Measured by `python -m cosim.sweep_bench` at commit {commit()} on {cpu()} ({platform.machine()}, {os.cpu_count()} cores), "
             f"{time.strftime('%Y-%m-%d')}. Workers 0: serial in one process, no Dask. "
             "Setup: starting the LocalCluster and uploading the code (once per sweep). "
             "Share in runs: the workers' time inside a run (simulation, its master process and the metrics) "
             "over workers x wall time of the runs; the rest is Dask's scheduling, transfers and idle workers.", "",
             "| backend | workers | runs | setup [s] | wall [s] | runs/s | s per run | share in runs |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['backend']} | {r['workers']} | {r['runs']} | {r['setup_seconds']:.2f} | {r['wall_seconds']:.2f} | "
                     f"{r['runs_per_second']:.3f} | {r['seconds_per_run']:.3f} | {r['simulation_share']:.1%} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--native-parts", type=int, default=20)
    parser.add_argument("--fmpy-parts", type=int, default=2)
    parser.add_argument("--stop", type=float, default=10.0)
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "benchmarks")
    parser.add_argument("--baseline", type=pathlib.Path, help="another checkout, built and packaged")
    parser.add_argument("--baseline-name", default="baseline", help="what to call it (its commit)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds in turns with the baseline")
    args = parser.parse_args(argv)
    rows = []
    for backend, parts in (("native", args.native_parts), ("fmpy", args.fmpy_parts)):
        for workers in (0, 1, 2):
            rows.append(measure(backend, workers, parts, args.stop))
            print(json.dumps(rows[-1]), flush=True)
    text = markdown(rows, args.stop)
    record = {"commit": commit(), "cpu": cpu(), "rows": rows}
    if args.baseline:
        turns = in_turns(args.baseline.resolve(), args.rounds, args.native_parts, args.stop)
        record["in_turns"] = {"baseline": args.baseline_name, **turns}
        text += "\n" + turns_markdown(turns, args.baseline_name, args.native_parts)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sweep.json").write_text(json.dumps(record, indent=2) + "\n")
    (args.out / "SWEEP.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
