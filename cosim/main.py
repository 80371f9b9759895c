"""The main job: the loop of dist/GyroscopeLoop.ssp with the paper's parameters, for both control laws,
plus the robustness runs, the alternative gains and a Jacobi master, each a combination of the SSP's
parameter sets; CSV results, figures, the metrics table and docs/REPRODUCTION.md."""

import argparse
import concurrent.futures
import json
import math
import pathlib
import sys
import time

import numpy as np

from . import closed_loop, gains, metrics, report, surface_reference, sweep
from .closed_loop import SSP, Scenario

ROOT = closed_loop.ROOT
MODES = (("fosmc", "fosmc"), ("stc", "fosmc_stc"))
VARIANTS = (
    ("nominal", []),
    ("disturbance", ["disturbance"]),
    ("plus10", ["plant_plus10"]),
    ("minus10", ["plant_minus10"]),
    ("alternative", ["alternative_gains"]),
    ("alternative_disturbance", ["alternative_gains", "disturbance"]),
)


def scenarios(step, stop):
    runs = [Scenario(f"{tag}_{variant}", [mode] + sets, step, stop) for tag, mode in MODES for variant, sets in VARIANTS]
    runs.append(Scenario("stc_jacobi", ["fosmc_stc"], step, stop, jacobi=True))
    runs.append(Scenario("stc_extrapolated", ["fosmc_stc"], step, stop, extrapolate=True))
    return runs


def run_one(scenario, out_dir, omega):
    started = time.perf_counter()
    result = closed_loop.run(scenario)
    seconds = time.perf_counter() - started
    closed_loop.write_csv(result, out_dir / f"{scenario.name}.csv")
    m = metrics.compute(result, omega)
    # closed_loop.run stops early only where the run diverged (tests/test_closed_loop.py).
    m["completed"] = result["diverged_at"] is None
    m["seconds"] = seconds
    m["max_E"] = float(max(np.max(np.abs(result["E_x"])), np.max(np.abs(result["E_y"]))))
    return scenario.name, m


def load(out_dir, name):
    data = np.genfromtxt(out_dir / f"{name}.csv", delimiter=",", names=True)
    return {n: data[n] for n in data.dtype.names}


def surface_check(trace, g, horizon):
    """The co-simulated FOSMC error against the independent Volterra solution of eq. (11) on s = s(0)
    exp(-K_s t), x axis, over [0, horizon]."""
    e0, w0 = float(trace["e_x"][0]), float(trace["s_x"][0])
    t, e = surface_reference.solve(e0, w0, g["alpha"], g["beta"], g["gamma"], g["K_s"], g["mu"],
                                   g["exponent_r"] / g["exponent_m"], horizon, 1e-3)
    closed = np.interp(t, trace["time"], trace["e_x"])
    return {"horizon": horizon, "deviation": float(np.max(np.abs(closed - e))), "peak": float(np.max(np.abs(e)))}


def fmpy_simulate_ssp(ssp_path, stop, step, seidel):
    """fmpy's own SSP master (simulate_ssp, Jacobi) on the same archive, against our Gauss-Seidel trace.
    It applies no parameter binding of the SSD, so the SSD's bound set is passed to it, and reads no master
    annotation, so the parameter that must equal the step (the controller's sample period) is set too."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, read_ssv
    started = time.perf_counter()
    paper = read_ssv(str(ssp_path), resource="resources/paper.ssv")
    step_parameter = closed_loop.read_experiment(ssp_path).step_parameter
    if step_parameter:
        paper.parameters.append(Parameter(name=step_parameter, type="Real", value=repr(step)))
    result = simulate_ssp(str(ssp_path), stop_time=stop, step_size=step, parameter_set=paper)
    seconds = time.perf_counter() - started
    # simulate_ssp records each row after the step from its time: row k holds the outputs at t_(k+1).
    n = min(result.size, seidel["time"].size - 1)
    out = {"stop": stop, "step": step, "seconds": seconds, "rows": int(result.size)}
    late = seidel["time"][1:n + 1] >= stop / 2
    for column in ("e_x", "e_y", "u_x", "u_y"):
        difference = np.abs(result[f"controller.{column}"][:n] - seidel[column][1:n + 1])
        out[f"delta_{column}"] = float(np.max(difference))
        # A Gauss-Seidel trace that stopped (diverged) before stop / 2 has no late rows to compare.
        out[f"late_delta_{column}"] = float(np.max(difference[late])) if late.any() else math.nan
    out["first_u_x"] = float(result["controller.u_x"][0])
    out["our_first_u_x"] = float(seidel["u_x"][1])
    return out


# The sweeps' sizes: quick by default, so that the main job ends in about two minutes on 2 cores after the
# build; --full runs the sizes the findings were first reported at.
QUICK_SIZES = {"sweep_parts": 50, "sweep_gains": 60}
FULL_SIZES = {"sweep_parts": 200, "sweep_gains": 200}


def sweep_runs(parts, gains):
    """How many closed loops the three sweeps run: both modes per part, plus refinement and the two named
    gain sets of the gain study."""
    return 2 * parts + 2 * parts + gains + gains // 4 + 2


def _cost(run, short, long):
    """(seconds per run, seconds per unit of simulated time) of a master, from two runs of it timed here."""
    seconds = []
    for length in (short, long):
        started = time.perf_counter()
        run(length)
        seconds.append(time.perf_counter() - started)
    per_time = max((seconds[1] - seconds[0]) / (long - short), 0.0)
    return max(seconds[0] - per_time * short, 0.0), per_time


def estimate(args, scenarios_count, stop, step):
    """Seconds the main job will take on this machine, from short runs of each master timed here."""
    if not sweep.NATIVE_MASTER.exists():
        raise FileNotFoundError(f"{sweep.NATIVE_MASTER} is missing: cargo build --release -p packaging")
    fmpy_fixed, fmpy_per_time = _cost(
        lambda t: closed_loop.run(Scenario("calibration", ["fosmc_stc"], step, t)), 0.02, 0.1)
    case = sweep.Case(0, "fosmc_stc", "calibration", {}, {})
    native_fixed, native_per_time = _cost(lambda t: sweep.run_native(sweep.NATIVE_MASTER, SSP, case, t), 0.1, 1.0)
    loops = scenarios_count * (fmpy_fixed + fmpy_per_time * stop) / args.jobs
    sweeps = sweep_runs(args.sweep_parts, args.sweep_gains) * (native_fixed + native_per_time * stop) / args.jobs
    # Measured on 2 cores: the runs take a quarter longer side by side than alone (one core each, and the
    # Dask workers' overhead), and the checks, figures and three cluster starts about 35 s, besides fmpy's
    # simulate_ssp over one unit of time.
    return 1.25 * (loops + sweeps) + 35.0 + fmpy_per_time


def run_sweeps(args, results, stop):
    """The sweeps the report cites, each by the command an engineer would type (native backend, a
    LocalCluster of --jobs workers), and their findings."""
    folder = args.out / "sweeps"
    folder.mkdir(parents=True, exist_ok=True)
    common = ["--seed", "1", "--workers", str(args.jobs), "--stop", f"{stop:g}", "--plots", str(args.docs / "figures")]
    runs = {
        "robustness_paper": ["robustness", "--runs", str(args.sweep_parts)],
        "robustness_alternative": ["robustness", "--runs", str(args.sweep_parts), "--parameter-set", "alternative_gains"],
        "gains": ["gains", "--runs", str(args.sweep_gains), "--refine", "5", "--refine-runs", str(args.sweep_gains // 4)],
    }
    nominal = {"robustness_paper": {"fosmc": "fosmc_nominal", "fosmc_stc": "stc_nominal"},
               "robustness_alternative": {"fosmc": "fosmc_alternative", "fosmc_stc": "stc_alternative"}}
    found = {}
    for name, argv in runs.items():
        argv = argv + common + ["--out", str(folder / f"{name}.parquet")]
        print(f"sweep: python -m cosim.sweep {' '.join(argv)}", flush=True)
        table = sweep.main(argv)
        _, info = sweep.read_info(table)
        if name in nominal:
            rms = {mode: report._both(results[run], "rms_e") for mode, run in nominal[name].items()}
            found[name] = sweep.robustness_findings(table, rms)
        else:
            found[name] = sweep.gains_findings(table)
        found[name]["command"] = info["command"].replace(str(ROOT) + "/", "")
        found[name]["wall_seconds"] = info["wall_seconds"]
        found[name]["runs"] = table.num_rows
    return found


def main(argv=None):
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=float,
                        help="communication step (default: the SSP's)")
    parser.add_argument("--stop", type=float,
                        help="stop time (default: the SSP's)")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "results")
    parser.add_argument("--docs", type=pathlib.Path, default=ROOT / "docs")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--full", action="store_true",
                        help=f"full-size sweeps ({FULL_SIZES['sweep_parts']} parts, {FULL_SIZES['sweep_gains']} gain "
                             f"draws) instead of the quick ones ({QUICK_SIZES['sweep_parts']}, "
                             f"{QUICK_SIZES['sweep_gains']})")
    parser.add_argument("--sweep-parts", type=int,
                        help="fabricated parts per robustness sweep (overrides --full)")
    parser.add_argument("--sweep-gains", type=int,
                        help="gain sets drawn by the gain sweep (overrides --full)")
    args = parser.parse_args(argv)
    for name, size in (FULL_SIZES if args.full else QUICK_SIZES).items():
        if getattr(args, name) is None:
            setattr(args, name, size)
    job_started = time.perf_counter()
    experiment = closed_loop.read_experiment(SSP)
    step = args.step or experiment.step
    stop = args.stop or experiment.stop
    args.out.mkdir(parents=True, exist_ok=True)
    (args.docs / "figures").mkdir(parents=True, exist_ok=True)
    omega = metrics.plant_mode_frequency()

    runs = scenarios(step, stop)
    size = "full-size" if args.full else "quick (--full for the full-size ones)"
    print(f"plan: {len(runs)} closed-loop runs of {SSP.name} through fmpy (T = {stop}, h = {step}, {args.jobs} at a "
          f"time), the surface check, fmpy's simulate_ssp, then three {size} sweeps of "
          f"{sweep_runs(args.sweep_parts, args.sweep_gains)} runs on the native master", flush=True)
    print(f"estimate: about {estimate(args, len(runs), stop, step) / 60:.1f} min on this machine "
          f"(from a short run of each master just timed)", flush=True)
    results = {}
    started = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(run_one, s, args.out, omega): s for s in runs}
        for done, future in enumerate(concurrent.futures.as_completed(futures), 1):
            name, m = future.result()
            results[name] = m
            state = "completed" if m["completed"] else f"stopped at t = {m['stop']:.4g} (diverged)"
            print(f"[{done:2d}/{len(runs)}] {name:32s} {state}, {m['seconds']:.1f} s "
                  f"(elapsed {time.perf_counter() - started:.0f} s)", flush=True)

    traces = {name: load(args.out, name) for name in results}
    seidel = traces["stc_nominal"]
    for variant in ("stc_jacobi", "stc_extrapolated"):
        other = traces[variant]
        n = min(other["time"].size, seidel["time"].size)
        for column in ("e_x", "e_y", "u_x", "u_y"):
            results[variant][f"delta_{column}"] = float(np.max(np.abs(other[column][:n] - seidel[column][:n])))
    (args.out / "metrics.json").write_text(json.dumps(results, indent=2, sort_keys=True))
    table = report.metrics_table(results)
    (args.out / "metrics.md").write_text(table)
    report.figures(traces, args.docs / "figures")

    paper = closed_loop.controller_parameters(SSP)
    alternative = closed_loop.controller_parameters(SSP, "alternative_gains")
    analyses = {name: gains.analyse(g["alpha"], g["beta"], g["gamma"], g["mu"]) for name, g in
                (("paper", paper), ("alternative", alternative))}
    texts = {name: gains.describe(g["alpha"], g["beta"], g["gamma"], g["mu"]) for name, g in
             (("paper", paper), ("alternative", alternative))}
    print("checking the surface against the independent reference", flush=True)
    surface = surface_check(traces["fosmc_nominal"], paper, min(stop, 5.0))
    print("running fmpy's simulate_ssp", flush=True)
    fmpy_ssp = fmpy_simulate_ssp(SSP, min(stop, 1.0), step, seidel)
    sweeps = run_sweeps(args, results, stop)
    measured = {"surface": surface, "fmpy_simulate_ssp": fmpy_ssp, "plant_mode_frequency": omega, "sweeps": sweeps}
    (args.out / "checks.json").write_text(json.dumps(measured, indent=2, sort_keys=True))
    text = report.reproduction(results, table, analyses, texts, paper, alternative, step, stop, measured)
    (args.docs / "REPRODUCTION.md").write_text(text)
    print(table)
    print(f"wrote {args.out}/*.csv, {args.out}/metrics.md, {args.docs}/figures/*.png, {args.docs}/REPRODUCTION.md "
          f"in {time.perf_counter() - job_started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
