"""Benchmark of the sweeps: runs per second for each backend, serially and on a LocalCluster of 1 and 2
workers, and the share of the workers' time spent in the runs themselves (the rest is Dask's overhead and
idle workers). Writes benchmarks/SWEEP.md and benchmarks/sweep.json.

    python -m cosim.sweep_bench                  # native: 20 parts (40 runs), fmpy: 2 parts (4 runs), T = 10
"""

import argparse
import json
import os
import pathlib
import platform
import time

from . import sweep

ROOT = sweep.ROOT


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


def markdown(rows, stop):
    lines = [f"# Sweep throughput (robustness study, T = {stop}, both modes)", "",
             f"Measured by `python -m cosim.sweep_bench` on {platform.machine()} with {os.cpu_count()} cores, "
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
    args = parser.parse_args(argv)
    rows = []
    for backend, parts in (("native", args.native_parts), ("fmpy", args.fmpy_parts)):
        for workers in (0, 1, 2):
            rows.append(measure(backend, workers, parts, args.stop))
            print(json.dumps(rows[-1]), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sweep.json").write_text(json.dumps(rows, indent=2) + "\n")
    (args.out / "SWEEP.md").write_text(markdown(rows, args.stop))
    print(markdown(rows, args.stop))


if __name__ == "__main__":
    main()
