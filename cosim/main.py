"""The main job: both FMUs in closed loop with the paper's parameters, for both control laws, plus the
robustness runs, an alternative gain set and a Jacobi master; CSV results, figures, the metrics table and
docs/REPRODUCTION.md."""

import argparse
import concurrent.futures
import json
import pathlib
import sys
import time

import numpy as np

from . import closed_loop, gains, metrics, report
from .closed_loop import FOSMC, FOSMC_STC, Scenario

ROOT = closed_loop.ROOT
ALTERNATIVE = {"alpha": 0.05, "beta": 10.0, "gamma": 2000.0}


def scenarios(step, stop):
    runs = []
    for mode in (FOSMC, FOSMC_STC):
        tag = "fosmc" if mode == FOSMC else "stc"
        runs += [
            Scenario(f"{tag}_nominal", mode, step, stop),
            Scenario(f"{tag}_disturbance", mode, step, stop, disturbance_amplitude=0.5),
            Scenario(f"{tag}_plus10", mode, step, stop, stiffness_scale=1.1, damping_scale=1.1),
            Scenario(f"{tag}_minus10", mode, step, stop, stiffness_scale=0.9, damping_scale=0.9),
            Scenario(f"{tag}_alternative", mode, step, stop, controller_reals=dict(ALTERNATIVE)),
            Scenario(f"{tag}_alternative_disturbance", mode, step, stop, disturbance_amplitude=0.5,
                     controller_reals=dict(ALTERNATIVE)),
        ]
    runs.append(Scenario("stc_jacobi", FOSMC_STC, step, stop, jacobi=True))
    return runs


def run_one(scenario, out_dir):
    started = time.perf_counter()
    result = closed_loop.run(scenario)
    seconds = time.perf_counter() - started
    closed_loop.write_csv(result, out_dir / f"{scenario.name}.csv")
    m = metrics.compute(result)
    m["completed"] = bool(abs(result["time"][-1] - scenario.stop) < 1e-9)
    m["seconds"] = seconds
    return scenario.name, m


def load(out_dir, name):
    data = np.genfromtxt(out_dir / f"{name}.csv", delimiter=",", names=True)
    return {n: data[n] for n in data.dtype.names}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=float, default=1e-4)
    parser.add_argument("--stop", type=float, default=10.0)
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "results")
    parser.add_argument("--docs", type=pathlib.Path, default=ROOT / "docs")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.docs / "figures").mkdir(parents=True, exist_ok=True)

    runs = scenarios(args.step, args.stop)
    print(f"{len(runs)} closed-loop runs, T = {args.stop}, h = {args.step}, {args.jobs} at a time", flush=True)
    results = {}
    started = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(run_one, s, args.out): s for s in runs}
        for done, future in enumerate(concurrent.futures.as_completed(futures), 1):
            name, m = future.result()
            results[name] = m
            state = "completed" if m["completed"] else f"stopped at t = {m['stop']:.4g} (|u| > 1e12)"
            print(f"[{done:2d}/{len(runs)}] {name:32s} {state}, {m['seconds']:.1f} s "
                  f"(elapsed {time.perf_counter() - started:.0f} s)", flush=True)

    traces = {name: load(args.out, name) for name in results}
    if "stc_jacobi" in traces:
        jacobi, seidel = traces["stc_jacobi"], traces["stc_nominal"]
        n = min(jacobi["time"].size, seidel["time"].size)
        for column in ("e_x", "e_y", "u_x", "u_y"):
            results["stc_jacobi"][f"delta_{column}"] = float(np.max(np.abs(jacobi[column][:n] - seidel[column][:n])))
    (args.out / "metrics.json").write_text(json.dumps(results, indent=2, sort_keys=True))
    table = report.metrics_table(results)
    (args.out / "metrics.md").write_text(table)
    report.figures(traces, args.docs / "figures")
    analyses = {
        "paper": gains.analyse(40.0, 50.0, 60.0, 2.5),
        "alternative": gains.analyse(ALTERNATIVE["alpha"], ALTERNATIVE["beta"], ALTERNATIVE["gamma"], 2.5),
    }
    text = report.reproduction(results, table, analyses, ALTERNATIVE, args.step, args.stop,
                               gains.describe(40.0, 50.0, 60.0, 2.5),
                               gains.describe(ALTERNATIVE["alpha"], ALTERNATIVE["beta"], ALTERNATIVE["gamma"], 2.5))
    (args.docs / "REPRODUCTION.md").write_text(text)
    print(table)
    print(f"wrote {args.out}/*.csv, {args.out}/metrics.md, {args.docs}/figures/*.png, {args.docs}/REPRODUCTION.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
