"""Sweeps of the closed loop of dist/GyroscopeLoop.ssp over many runs, serially or on Dask distributed.

Two studies, each of N runs drawn from a seed:
  robustness  fabricated parts: every stiffness and damping coefficient of the plant within +-tolerance of
              the paper's (the controller keeps its nominal model), Omega_z within a range, a sine
              disturbance E of random amplitude and phase on each axis; each part in both control modes (or
              the one chosen);
  gains       alpha, beta, gamma, K_s, k_1, k_2 drawn log-uniformly over stated ranges, by Latin
              hypercube or a grid, optionally refined around the best runs; the paper's and the report's
              alternative gains are always run beside them; each draw carries the gain analysis's verdict.

Every run records the closed-loop table's metrics; a diverging run is recorded as diverged with the time it
did, a run that raises with its error, and neither stops the sweep. The draws are made on the client from
the seed, before anything is sent to a worker, and each run is deterministic, so the same seed gives the
same table whatever the number of workers. The SSP (with its FMUs), the native master's executable and this
package travel to the workers with the work: nothing assumes a shared file system. The workers need the
Python packages of requirements.txt and, for the native backend, the same platform (linux64) as the client.

    python -m cosim.sweep robustness --runs 1000 --seed 1 --out results/sweeps/robustness.parquet
    python -m cosim.sweep gains --runs 500 --seed 1 --refine 5 --scheduler tcp://host:8786 --out gains.parquet
    python -m cosim.sweep plot results/sweeps/robustness.parquet --out docs/figures
"""

import argparse
import atexit
import dataclasses
import hashlib
import io
import json
import math
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from . import closed_loop, gains, metrics

ROOT = closed_loop.ROOT
NATIVE_MASTER = ROOT / "target" / "release" / "cosim-master"
METADATA_KEY = b"gyroscope_sweep"
# Control mode -> the SSP's parameter set that selects it.
MODES = ("fosmc", "fosmc_stc")
PLANT_COEFFICIENTS = ("k_xx", "k_yy", "k_xy", "d_xx", "d_yy", "d_xy")
GAIN_NAMES = ("alpha", "beta", "gamma", "K_s", "k_1", "k_2")
# Log-uniform ranges: a few decades around the paper's gains (40, 50, 60, 10, 20, 20) and the
# alternative set (alpha 0.05, beta 10, gamma 2000).
DEFAULT_GAIN_RANGES = {"alpha": (1e-2, 1e2), "beta": (1e-1, 1e3), "gamma": (1e0, 1e4),
                       "K_s": (1e-1, 1e2), "k_1": (1e-1, 1e2), "k_2": (1e-1, 1e2)}
# Seconds to wait for a --scheduler to answer.
SCHEDULER_TIMEOUT = 10
# What the table's verdicts aggregate: the larger of the two axes, as the report does.
SUMMARY = ("rms_e", "max_e", "max_u", "rms_u", "tv_u", "hf_u")
REFINE_WIDTH = 0.1  # of each range's log-width, around a refined run


@dataclasses.dataclass
class Case:
    """One run: its place in the table, the SSP's parameter sets, the overrides it applies, and the
    drawn quantities it records (the inputs of the table)."""
    run: int
    mode: str
    label: str
    inputs: dict
    overrides: dict
    stage: int = 0
    # The SSP's parameter sets applied after the mode's, before the overrides.
    sets: tuple = ()


# ---------------------------------------------------------------------------------------------- studies

def robustness_cases(runs, seed, tolerance=0.1, omega_range=(0.05, 0.15), amplitude_max=0.5, frequency=1.0,
                     modes=MODES, parameter_sets=(), ssp_path=closed_loop.SSP):
    """N parts, each run in each mode, with the SSP's parameter_sets (for example alternative_gains).
    Inputs: the relative deviation of each plant coefficient (uniform in [-tolerance, tolerance]), Omega_z
    (uniform over omega_range), and per axis a sine disturbance E = a sin(frequency t + phi), a uniform in
    [0, amplitude_max], phi uniform in [0, 2 pi)."""
    _check_modes(modes)
    if not (runs >= 1 and tolerance >= 0 and omega_range[0] <= omega_range[1] and amplitude_max >= 0):
        raise ValueError("robustness: need runs >= 1, tolerance >= 0, a range low <= high, amplitude >= 0")
    nominal = closed_loop.start_values(ssp_path, "plant")
    cases = []
    for part in range(runs):
        # Each part from its own stream of the seed: part i is the same part in a sweep of any size.
        rng = np.random.default_rng([seed, part])
        deviations = rng.uniform(-tolerance, tolerance, size=len(PLANT_COEFFICIENTS))
        omega = float(rng.uniform(omega_range[0], omega_range[1]))
        amplitudes = rng.uniform(0.0, amplitude_max, size=2)
        phases = rng.uniform(0.0, 2 * math.pi, size=2)
        inputs = {f"d_{name}": float(deviations[i]) for i, name in enumerate(PLANT_COEFFICIENTS)}
        inputs["Omega_z"] = omega
        overrides = {f"plant.{name}": repr(float(nominal[name] * (1 + deviations[i])))
                     for i, name in enumerate(PLANT_COEFFICIENTS)}
        overrides["excitation.Omega_z_offset"] = repr(omega)
        for a, axis in enumerate("xy"):
            inputs[f"E_{axis}_amplitude"] = float(amplitudes[a])
            inputs[f"E_{axis}_phase"] = float(phases[a])
            overrides.update({f"excitation.E_{axis}_shape": "3",
                              f"excitation.E_{axis}_amplitude": repr(float(amplitudes[a])),
                              f"excitation.E_{axis}_frequency": repr(float(frequency)),
                              f"excitation.E_{axis}_phase": repr(float(phases[a]))})
        for mode in modes:
            cases.append(Case(len(cases), mode, f"part {part}", inputs, overrides, sets=tuple(parameter_sets)))
    return cases


def latin_hypercube(runs, dimensions, seed):
    """Points in [0, 1)^d with exactly one point in each of the runs strata of every coordinate."""
    from scipy.stats import qmc
    return qmc.LatinHypercube(d=dimensions, seed=np.random.default_rng(seed)).random(runs)


def grid(runs, dimensions):
    """The full grid of L levels per coordinate (0 and 1 included) with L^d <= runs, L >= 2."""
    levels = 2
    while (levels + 1) ** dimensions <= runs:
        levels += 1
    axes = np.linspace(0.0, 1.0, levels)
    return np.array(np.meshgrid(*([axes] * dimensions), indexing="ij")).reshape(dimensions, -1).T


def _log_bounds(ranges):
    """The logarithms of each gain's range ends, in GAIN_NAMES order."""
    return np.log([ranges[g][0] for g in GAIN_NAMES]), np.log([ranges[g][1] for g in GAIN_NAMES])


def _from_unit(unit, ranges):
    """Unit-cube points to gains, log-uniformly over each range."""
    low, high = _log_bounds(ranges)
    return np.exp(low + unit * (high - low))


def reference_gains(ssp_path=closed_loop.SSP):
    """The paper's gains and the report's alternative ones, from the SSP's parameter sets."""
    return {"paper": closed_loop.controller_parameters(ssp_path),
            "alternative": closed_loop.controller_parameters(ssp_path, "alternative_gains")}


def gain_case(run, label, gain_values, mode, stage=0):
    inputs = {g: float(gain_values[g]) for g in GAIN_NAMES}
    overrides = {f"controller.{g}": repr(float(gain_values[g])) for g in GAIN_NAMES}
    return Case(run, mode, label, inputs, overrides, stage)


def gains_cases(runs, seed, design="lhs", ranges=None, mode="fosmc_stc", extra=(), ssp_path=closed_loop.SSP):
    """The drawn gains (stage 0), then the paper's, the alternative and any extra gain sets (each a dict of
    some gains; the paper's fill the rest)."""
    _check_modes([mode])
    ranges = {**DEFAULT_GAIN_RANGES, **(ranges or {})}
    for g, (low, high) in ranges.items():
        if g not in GAIN_NAMES or not 0 < low <= high:
            raise ValueError(f"gain range {g} = ({low}, {high}): need a gain of {GAIN_NAMES} and 0 < low <= high")
    references = reference_gains(ssp_path)
    if design == "lhs":
        unit = latin_hypercube(runs, len(GAIN_NAMES), seed)
    elif design == "grid":
        unit = grid(runs, len(GAIN_NAMES))
    else:
        raise ValueError(f"design {design!r} is neither 'lhs' nor 'grid'")
    drawn = _from_unit(unit, ranges)
    cases = [gain_case(i, "drawn", dict(zip(GAIN_NAMES, row)), mode) for i, row in enumerate(drawn)]
    for label, values in (("paper", references["paper"]), ("alternative", references["alternative"])):
        cases.append(gain_case(len(cases), label, values, mode))
    for values in extra:
        unknown = set(values) - set(GAIN_NAMES)
        if unknown:
            raise ValueError(f"extra gains {sorted(unknown)}: the study varies {GAIN_NAMES}")
        cases.append(gain_case(len(cases), "extra", {**references["paper"], **values}, mode))
    return cases


def refinement_cases(records, runs, best, seed, ranges=None, first_run=0):
    """runs new draws, shared among the best (lowest RMS error) completed drawn runs, by Latin hypercube in a
    box a tenth of each range's log-width wide around each, clipped to the ranges."""
    ranges = {**DEFAULT_GAIN_RANGES, **(ranges or {})}
    done = [r for r in records if r["status"] == "ok" and r["label"] == "drawn"]
    done.sort(key=lambda r: (r["rms_e"], r["run"]))
    centres = done[:best]
    if not centres:
        return []
    low, high = _log_bounds(ranges)
    cases = []
    per_centre = [runs // len(centres) + (1 if i < runs % len(centres) else 0) for i in range(len(centres))]
    for i, (centre, count) in enumerate(zip(centres, per_centre)):
        if count == 0:
            continue
        c = np.log([centre[g] for g in GAIN_NAMES])
        half = REFINE_WIDTH * (high - low) / 2
        box_low, box_high = np.maximum(c - half, low), np.minimum(c + half, high)
        unit = latin_hypercube(count, len(GAIN_NAMES), [seed, i])
        for row in np.exp(box_low + unit * (box_high - box_low)):
            cases.append(gain_case(first_run + len(cases), f"refined around run {centre['run']}",
                                   dict(zip(GAIN_NAMES, row)), centre["mode"], stage=1))
    return cases


def _check_modes(modes):
    for mode in modes:
        if mode not in MODES:
            raise ValueError(f"mode {mode!r}: choose from {MODES}")


# ------------------------------------------------------------------------------------------------- runs

@dataclasses.dataclass
class Payload:
    """What a worker needs besides the code: the SSP's bytes (which hold the FMUs) and the native master's
    executable. Sent to the workers once per sweep; a worker writes them into its own temporary folder."""
    ssp: bytes
    master: bytes
    digest: str
    stop: float
    backend: str


def make_payload(ssp_path, backend, stop):
    if backend not in ("fmpy", "native"):
        raise ValueError(f"backend {backend!r} is neither 'fmpy' nor 'native'")
    ssp = pathlib.Path(ssp_path).read_bytes()
    master = b""
    if backend == "native":
        if not NATIVE_MASTER.exists():
            raise FileNotFoundError(f"{NATIVE_MASTER} is missing: cargo build --release -p packaging")
        master = NATIVE_MASTER.read_bytes()
    digest = hashlib.sha256(ssp + master).hexdigest()
    stop = closed_loop.read_experiment(ssp_path).stop if stop is None else float(stop)
    return Payload(ssp, master, digest, stop, backend)


_FILES = {}


@atexit.register
def _remove_files():
    """The payload folders of this process (a worker's, or the serial sweep's), removed when it ends."""
    for ssp, _ in _FILES.values():
        shutil.rmtree(ssp.parent, ignore_errors=True)
    _FILES.clear()


def _files(payload):
    """The payload written once per worker process: (ssp path, master path)."""
    if payload.digest not in _FILES:
        # On a Dask worker, inside the worker's own folder, which Dask removes when the worker closes (its
        # processes end without running atexit); elsewhere a private folder removed at exit.
        try:
            from distributed import get_worker
            base = get_worker().local_directory
        except (ImportError, ValueError):
            base = None
        folder = pathlib.Path(tempfile.mkdtemp(prefix="gyroscope-sweep-", dir=base))
        ssp = folder / "GyroscopeLoop.ssp"
        ssp.write_bytes(payload.ssp)
        master = None
        if payload.master:
            master = folder / "cosim-master"
            master.write_bytes(payload.master)
            master.chmod(0o755)
        _FILES[payload.digest] = (ssp, master)
    return _FILES[payload.digest]


def _case_arguments(case, stop):
    arguments = ["--stop", repr(stop), "--parameter-set", case.mode]
    for name in case.sets:
        arguments += ["--parameter-set", name]
    for name, text in case.overrides.items():
        arguments += ["--set", f"{name}={text}"]
    return arguments


def _trace(data):
    """A binary trace as the native master writes it: the CSV header, the diverged_at line, the rows."""
    header, diverged, data = data.split(b"\n", 2)
    columns = header.decode().split(",")
    text = diverged.decode().split(" ", 1)[1]
    rows = np.frombuffer(data, dtype="<f8").reshape(-1, len(columns))
    result = {c: rows[:, i].copy() for i, c in enumerate(columns)}
    result["diverged_at"] = None if text == "-" else float(text)
    return result


_SERVERS = {}


def _close(server):
    try:
        server.stdin.close()
    except BrokenPipeError:
        pass
    server.said.close()


@atexit.register
def _stop_servers():
    """Ends this process's native masters: each ends when its input does."""
    for server in _SERVERS.values():
        _close(server)
        server.wait()
    _SERVERS.clear()


def run_native(master, ssp, case, stop):
    """The native master over the SSP's FMUs (their C ABI), its trace read back exactly. One master
    process per worker serves all its runs (`cosim-master --serve`): it unpacks the archives once, and
    the controller's library keeps its memory designs from run to run."""
    key = (str(master), str(ssp))
    server = _SERVERS.get(key)
    if server is None or server.poll() is not None:
        # Its standard error (the FMUs' warnings, over all its runs) goes to a file: a pipe nobody reads
        # while the runs go on would fill and stop the master.
        said = tempfile.TemporaryFile()
        server = subprocess.Popen([str(master), "--serve", "--ssp", str(ssp), "--backend", "fmi", "--format", "binary"],
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=said)
        server.said = said
        _SERVERS[key] = server
    try:
        arguments = [*_case_arguments(case, stop), "--columns", ",".join(metrics.SIGNALS)]
        server.stdin.write(("\t".join(arguments) + "\n").encode())
        server.stdin.flush()
        answer = server.stdout.readline().decode(errors="replace").rstrip("\n")
    except BrokenPipeError:
        answer = ""
    if not answer:
        # The process ended (a crash in an FMU, a signal): this run fails, the next one starts a new one.
        del _SERVERS[key]
        code = server.wait()
        server.said.seek(0)
        said = server.said.read().decode(errors="replace").strip().splitlines()
        _close(server)
        how = f"killed by signal {-code}" if code < 0 else f"exit status {code}"
        raise RuntimeError(said[-1] if said else f"the native master ended with {how} and said nothing")
    kind, _, rest = answer.partition(" ")
    if kind != "ok":
        raise RuntimeError(rest)
    return _trace(server.stdout.read(int(rest)))


def run_fmpy(ssp, case, stop):
    return closed_loop.run(closed_loop.Scenario(f"run {case.run}", [case.mode, *case.sets], None, stop, overrides=case.overrides), ssp)


def run_case(case, payload, omega):
    """One run's record: its inputs, status ("ok", "diverged" or "error"), metrics, and how long it took.
    Never raises for a run that fails: the failure is the record."""
    started = time.perf_counter()
    record = {"run": case.run, "stage": case.stage, "label": case.label, "mode": case.mode, **case.inputs,
              "status": "ok", "diverged_at": None, "error": None}
    # None (a Parquet null) where a value does not apply: the metrics of a run that did not complete, a
    # metric with no samples (over [1, T] when T < 1), the time of divergence of a run that did not diverge.
    values = dict.fromkeys(_metric_names())
    try:
        ssp, master = _files(payload)
        if payload.backend == "native":
            result = run_native(master, ssp, case, payload.stop)
        else:
            result = run_fmpy(ssp, case, payload.stop)
        if result["diverged_at"] is not None:
            record["status"] = "diverged"
            record["diverged_at"] = float(result["diverged_at"])
        elif abs(result["time"][-1] - payload.stop) > 1e-9 * max(1.0, payload.stop):
            raise RuntimeError(f"the run ended at t = {result['time'][-1]}, before the stop time {payload.stop}")
        else:
            values.update({k: None if math.isnan(v) else v for k, v in summarize(metrics.compute(result, omega)).items()})
    except Exception as error:  # a run that raises is a record, not the end of the sweep
        record["status"] = "error"
        record["error"] = f"{type(error).__name__}: {error}"
    record.update(values)
    record["seconds"] = time.perf_counter() - started
    return record


def summarize(m):
    """The per-axis metrics, and each aggregated over the axes as the larger of the two."""
    out = {k: v for k, v in m.items() if k != "stop"}
    for key in SUMMARY:
        out[key] = max(m[f"{key}_x"], m[f"{key}_y"]) if not math.isnan(m[f"{key}_x"] + m[f"{key}_y"]) else math.nan
    return out


def _metric_names():
    names = [f"{k}_{a}" for k in ("rms_e", "max_e", "overshoot", "undershoot", "max_u", "rms_u", "tv_u", "hf_u")
             for a in ("x", "y")]
    return names + list(SUMMARY)


def with_verdicts(record, mu):
    """A gain record with the gain analysis of its surface: Matignon's verdict, margin and poles."""
    a = gains.analyse(record["alpha"], record["beta"], record["gamma"], mu)
    slowest = max(a.modes, key=lambda m: m.real) if a.modes else complex(math.nan, math.nan)
    return {**record, "matignon_stable": a.stable, "matignon_margin_deg": a.margin_degrees(),
            "slowest_pole_re": slowest.real, "slowest_pole_im": abs(slowest.imag),
            "poles_re": [m.real for m in a.modes], "poles_im": [m.imag for m in a.modes]}


# ------------------------------------------------------------------------------------------- executors

def _package_zip():
    """This package as a zip, for Dask's UploadFile worker plugin: the workers import it from the zip."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for path in sorted(pathlib.Path(__file__).parent.glob("*.py")):
            archive.write(path, f"cosim/{path.name}")
    folder = pathlib.Path(tempfile.mkdtemp(prefix="gyroscope-sweep-client-"))
    path = folder / "cosim.zip"
    path.write_bytes(buffer.getvalue())
    return path


class Progress:
    """Progress on standard error: done / total, runs per second, diverged and failed runs."""

    # stream None: standard error as it is when the line is printed (pytest replaces and closes it).
    def __init__(self, total, stream=None, every=2.0):
        self.total, self.stream, self.every = total, stream, every
        self.done = self.diverged = self.failed = 0
        self.started = self.last = time.perf_counter()

    def __call__(self, record):
        self.done += 1
        self.diverged += record["status"] == "diverged"
        self.failed += record["status"] == "error"
        now = time.perf_counter()
        if now - self.last >= self.every or self.done == self.total:
            self.last = now
            rate = self.done / max(now - self.started, 1e-9)
            print(f"[{self.done:{len(str(self.total))}d}/{self.total}] {100 * self.done / self.total:5.1f} %, "
                  f"{rate:.2f} runs/s, {self.diverged} diverged, {self.failed} failed",
                  file=self.stream or sys.stderr, flush=True)


def run_serial(cases, payload, omega, on_record):
    records = []
    for case in cases:
        records.append(run_case(case, payload, omega))
        on_record(records[-1])
    return records


class DaskExecutor:
    """A Dask client: a LocalCluster of the given number of single-threaded worker processes, or an
    existing cluster at a scheduler address. Lost workers' tasks are rerun by the scheduler; a task is
    also retried on an error outside run_case's own handling."""

    def __init__(self, workers=None, scheduler=None, stream=None):
        from dask.distributed import Client, LocalCluster
        self.cluster = None
        if scheduler:
            try:
                self.client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
            except (OSError, TimeoutError) as e:
                raise RuntimeError(f"cannot reach a Dask scheduler at {scheduler} within {SCHEDULER_TIMEOUT} s: {e}") from None
        else:
            self.cluster = LocalCluster(n_workers=workers or os.cpu_count(), threads_per_worker=1,
                                        processes=True, dashboard_address=":0")
            self.client = Client(self.cluster)
        print(f"Dask dashboard: {self.client.dashboard_link}", file=stream or sys.stderr, flush=True)
        # To the workers only, also those that join later: Client.upload_file would also import the zip
        # into the scheduler, which a LocalCluster runs in this process, replacing this very package.
        from dask.distributed import UploadFile
        self.package = _package_zip()
        self.client.register_plugin(UploadFile(str(self.package)), name="cosim-package")
        # One scattered copy per payload for the executor's life: scattering it again under the same key
        # while an earlier future of it is being released would lose it under the tasks that need it.
        self.shared = {}

    def run(self, cases, payload, omega, on_record):
        from dask.distributed import as_completed
        if payload.digest not in self.shared:
            [self.shared[payload.digest]] = self.client.scatter([payload], broadcast=True)
        shared = self.shared[payload.digest]
        futures = [self.client.submit(run_case, case, shared, omega, key=f"run-{payload.digest[:8]}-{case.stage}-{case.run}",
                                      retries=2, pure=False) for case in cases]
        records = []
        for future in as_completed(futures):
            records.append(future.result())
            on_record(records[-1])
            future.release()
        return sorted(records, key=lambda r: r["run"])

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        shutil.rmtree(self.package.parent, ignore_errors=True)


# ------------------------------------------------------------------------------------------------ sweep

def sweep(study, runs, seed, workers=None, scheduler=None, backend="native", out=None, stop=None, serial=False,
          ssp_path=closed_loop.SSP, progress=None, stream=None, command=None, **options):
    """Runs a study and returns its table (pyarrow), written to out (Parquet) when given.
    serial=True runs in this process without Dask; otherwise on a LocalCluster of `workers` processes or on
    the cluster at `scheduler`. progress(record) is called after each run (default: a line on stream every
    2 s). Options of the robustness study: tolerance, omega_range, amplitude_max, frequency, modes; of the
    gains study: design ("lhs" or "grid"), ranges ({gain: (low, high)}), mode, extra (gain sets to run as
    well), refine (how many of the best runs to refine around; 0: none) and refine_runs (default: runs)."""
    options = dict(options)
    refine = options.pop("refine", 0)
    refine_runs = options.pop("refine_runs", None) or runs
    if study == "robustness":
        cases = robustness_cases(runs, seed, ssp_path=ssp_path, **options)
    elif study == "gains":
        cases = gains_cases(runs, seed, ssp_path=ssp_path, **options)
    else:
        raise ValueError(f"study {study!r} is neither 'robustness' nor 'gains'")
    payload = make_payload(ssp_path, backend, stop)
    omega = metrics.plant_mode_frequency(ssp_path)
    total = len(cases) + (refine_runs if study == "gains" and refine else 0)
    report = Progress(total, stream)

    def on_record(record):
        report(record)
        if progress is not None:
            progress(record)

    # setup: the cluster started or reached and the code uploaded; wall: from then to the last record.
    started = time.perf_counter()
    executor = None if serial else DaskExecutor(workers, scheduler, stream)
    setup = time.perf_counter() - started
    try:
        execute = run_serial if executor is None else executor.run
        records = execute(cases, payload, omega, on_record)
        if study == "gains" and refine:
            more = refinement_cases(records, refine_runs, refine, seed, options.get("ranges"), first_run=len(cases))
            records += execute(more, payload, omega, on_record)
        wall = time.perf_counter() - started - setup
    finally:
        if executor is not None:
            executor.close()
    if study == "gains":
        mu = reference_gains(ssp_path)["paper"]["mu"]
        records = [with_verdicts(r, mu) for r in records]
    where = "serial" if serial else (scheduler or f"LocalCluster of {workers or os.cpu_count()} workers")
    info = {"study": study, "runs": runs, "seed": seed, "backend": backend, "stop": payload.stop,
            "ssp_sha256": hashlib.sha256(payload.ssp).hexdigest(), "executor": where, "setup_seconds": setup,
            "wall_seconds": wall,
            "options": {k: v for k, v in {**options, "refine": refine, "refine_runs": refine_runs}.items()},
            "command": command}
    table = to_table(records, info)
    if out is not None:
        out = pathlib.Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, out)
    return table


TEXT_COLUMNS = ("label", "mode", "status", "error")


def to_table(records, info):
    """The records as a table of fixed types (a column with no value in any run is still float64)."""
    def kind(name):
        if name in ("run", "stage"):
            return pa.int64()
        if name in TEXT_COLUMNS:
            return pa.string()
        if name == "matignon_stable":
            return pa.bool_()
        if name.startswith("poles_"):
            return pa.list_(pa.float64())
        return pa.float64()
    names = list(records[0]) if records else []
    schema = pa.schema([(n, kind(n)) for n in names], metadata={METADATA_KEY: json.dumps(info, default=str).encode()})
    return pa.Table.from_pylist(records, schema=schema)


def read(path):
    """A sweep's table and what it was run with, from its Parquet file."""
    return read_info(pq.read_table(path))


def read_info(table):
    return table, json.loads(table.schema.metadata[METADATA_KEY])


def comparable(table):
    """The table without what depends on the machine rather than the runs (each run's duration)."""
    return table.drop_columns(["seconds"]).replace_schema_metadata(None)


# --------------------------------------------------------------------------------------------- findings

# A run tracks when its RMS error is below a tenth of the smaller amplitude of q_d (1 and 1.2).
TRACKS = 0.1


def input_columns(table):
    """The varied quantities of a sweep's table, in the order it drew them."""
    return [c for c in table.column_names if c.startswith(("d_", "E_")) or c == "Omega_z" or c in GAIN_NAMES]


def rank_correlation(x, y):
    """Spearman's rho (no ties among drawn values)."""
    rx, ry = np.argsort(np.argsort(x)), np.argsort(np.argsort(y))
    return float(np.corrcoef(rx, ry)[0, 1])


def _share(count, total):
    return count / total if total else math.nan


def robustness_findings(table, nominal_rms):
    """Per mode: how many parts ran, diverged or failed; percentiles of RMS e and max |u|; the share of parts
    within 10 % of the nominal part's RMS error (nominal_rms[mode]) and the share that track; the input
    whose rank correlation with the RMS error is strongest."""
    d = table.to_pydict()
    out = {}
    for mode in sorted(set(d["mode"])):
        rows = [i for i, m in enumerate(d["mode"]) if m == mode]
        ok = [i for i in rows if d["status"][i] == "ok"]
        e = np.array([d["rms_e"][i] for i in ok])
        u = np.array([d["max_u"][i] for i in ok])
        rho = {name: rank_correlation(np.array([d[name][i] for i in ok]), e) for name in input_columns(table)} if len(ok) > 2 else {}
        strongest = max(rho, key=lambda k: abs(rho[k])) if rho else None
        out[mode] = {
            "parts": len(rows), "ok": len(ok),
            "diverged": sum(d["status"][i] == "diverged" for i in rows),
            "failed": sum(d["status"][i] == "error" for i in rows),
            **{f"rms_e_{name}": float(np.percentile(e, q)) if ok else math.nan
               for name, q in (("p5", 5), ("median", 50), ("p95", 95), ("max", 100))},
            **{f"max_u_{name}": float(np.percentile(u, q)) if ok else math.nan for name, q in (("median", 50), ("p95", 95))},
            "within_10_percent": _share(int(np.sum(np.abs(e / nominal_rms[mode] - 1) <= 0.1)), len(rows)),
            "tracking": _share(int(np.sum(e < TRACKS)), len(rows)),
            "strongest_input": strongest, "strongest_rho": rho.get(strongest, math.nan),
        }
    return out


def gains_findings(table):
    """The drawn gain sets (stage 0): the shares that are Matignon-stable, diverge, fail and track, and the
    shares that track among the stable and the unstable; over all completed draws (refinement included)
    the best; where the paper's and the alternative gains stand among them; the Pareto front's size."""
    d = table.to_pydict()
    n = len(d["run"])
    drawn = [i for i in range(n) if d["label"][i] == "drawn"]
    searched = [i for i in range(n) if d["label"][i] == "drawn" or d["stage"][i] == 1]
    ok = [i for i in searched if d["status"][i] == "ok"]

    def tracks(i):
        return d["status"][i] == "ok" and d["rms_e"][i] < TRACKS

    stable = [i for i in drawn if d["matignon_stable"][i]]
    unstable = [i for i in drawn if not d["matignon_stable"][i]]
    error = np.array([d["rms_e"][i] for i in ok])
    effort = np.array([d["rms_u"][i] for i in ok])
    out = {"drawn": len(drawn), "refined": sum(d["stage"][i] == 1 for i in range(n)),
           "stable": _share(len(stable), len(drawn)),
           "diverged": _share(sum(d["status"][i] == "diverged" for i in drawn), len(drawn)),
           "failed": _share(sum(d["status"][i] == "error" for i in drawn), len(drawn)),
           "tracking": _share(sum(map(tracks, drawn)), len(drawn)),
           "tracking_if_stable": _share(sum(map(tracks, stable)), len(stable)),
           "tracking_if_unstable": _share(sum(map(tracks, unstable)), len(unstable)),
           "pareto_size": len(pareto_front(error, effort)) if ok else 0}
    if ok:
        best = ok[int(np.argmin(error))]
        out["best"] = {"run": d["run"][best], "rms_e": d["rms_e"][best], "rms_u": d["rms_u"][best],
                       **{g: d[g][best] for g in GAIN_NAMES}, "matignon_margin_deg": d["matignon_margin_deg"][best]}
    for label in ("paper", "alternative"):
        i = d["label"].index(label)
        e, u = d["rms_e"][i], d["rms_u"][i]
        out[label] = {"status": d["status"][i], "rms_e": e, "rms_u": u,
                      "better_error": _share(int(np.sum(error < e)), len(ok)) if e is not None else math.nan,
                      "dominated_by": int(np.sum((error < e) & (effort < u))) if e is not None else None}
    return out


# ------------------------------------------------------------------------------------------------ plots

def pareto_front(error, effort):
    """Indices of the points that no other point beats in both error and effort (lower is better), by
    increasing effort."""
    order = np.lexsort((error, effort))
    front, best = [], math.inf
    for i in order:
        if error[i] < best:
            front.append(int(i))
            best = error[i]
    return front


def plot(table, folder, prefix):  # pragma: no mutate block (a figure: judged by eye; the tests check it is written)
    """The PNG figures of a sweep: the distributions of RMS error and of max |u| per mode, the error against
    each varied input, and for the gain study the Pareto front of error against effort. Returns the paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    data = table.to_pydict()
    status = np.array(data["status"])
    ok = status == "ok"
    mode = np.array(data["mode"])
    paths = []

    figure, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in ((axes[0], "rms_e", "RMS tracking error (larger axis) over [1, T]"),
                           (axes[1], "max_u", "max |u| (larger axis)")):
        values = np.array(data[key], dtype=float)
        positive = values[ok & (values > 0)]
        bins = np.logspace(np.log10(positive.min()), np.log10(positive.max()), 40) if positive.size and positive.min() < positive.max() else 20
        for m in sorted(set(mode)):
            chosen = values[ok & (mode == m)]
            ax.hist(chosen, bins=bins, alpha=0.6, label=f"{m} ({chosen.size} runs)")
        ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.legend()
    figure.suptitle(f"{prefix}: distributions ({int((status == 'diverged').sum())} diverged, "
                    f"{int((status == 'error').sum())} failed, not shown)")
    figure.tight_layout()
    paths.append(folder / f"{prefix}_distributions.png")
    figure.savefig(paths[-1], dpi=110)
    plt.close(figure)

    inputs = input_columns(table)
    columns = min(4, len(inputs))
    rows = math.ceil(len(inputs) / columns)
    figure, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 2.8 * rows), squeeze=False)
    error = np.array(data["rms_e"], dtype=float)
    for ax, name in zip(axes.flat, inputs):
        x = np.array(data[name], dtype=float)
        for m in sorted(set(mode)):
            chosen = ok & (mode == m)
            ax.scatter(x[chosen], error[chosen], s=6, alpha=0.6, label=m)
        if name in GAIN_NAMES:
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(name)
        ax.set_ylabel("RMS e")
    for ax in list(axes.flat)[len(inputs):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    figure.suptitle(f"{prefix}: RMS tracking error against each varied input")
    figure.tight_layout()
    paths.append(folder / f"{prefix}_error_vs_inputs.png")
    figure.savefig(paths[-1], dpi=110)
    plt.close(figure)

    if "alpha" in table.column_names:
        effort = np.array(data["rms_u"], dtype=float)
        labels = np.array(data["label"])
        figure, ax = plt.subplots(figsize=(7, 5))
        ax.scatter(effort[ok], error[ok], s=6, alpha=0.4, color="0.5", label="runs")
        idx = np.nonzero(ok)[0]
        front = idx[pareto_front(error[ok], effort[ok])]
        ax.plot(effort[front], error[front], "-o", ms=3, color="C3", label="Pareto front")
        for name, marker in (("paper", "*"), ("alternative", "D")):
            chosen = ok & (labels == name)
            ax.scatter(effort[chosen], error[chosen], marker=marker, s=120, zorder=3, label=f"{name} gains")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("control effort: RMS u (larger axis)")
        ax.set_ylabel("RMS tracking error (larger axis)")
        ax.legend()
        ax.set_title(f"{prefix}: tracking error against control effort")
        figure.tight_layout()
        paths.append(folder / f"{prefix}_pareto.png")
        figure.savefig(paths[-1], dpi=110)
        plt.close(figure)
    return paths


# -------------------------------------------------------------------------------------------- command

def _count(least):
    def count(text):
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
        if n < least:
            raise argparse.ArgumentTypeError(f"{n} is less than {least}")
        return n
    return count


def _fraction(text):
    x = closed_loop.not_negative(text)
    if not x < 1:
        raise argparse.ArgumentTypeError(f"{text} is not below 1: a stiffness or damping would reach zero")
    return x


def _range(text):
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"'{text}' is not LOW:HIGH")
    low, high = (closed_loop.finite_number(x) for x in parts)
    if low > high:
        raise argparse.ArgumentTypeError(f"{text}: LOW is above HIGH")
    return low, high


def _gain(name):
    if name not in DEFAULT_GAIN_RANGES:
        raise argparse.ArgumentTypeError(f"'{name}' is none of the gains {', '.join(DEFAULT_GAIN_RANGES)}")
    return name


def _gain_range(text):
    name, _, bounds = text.partition("=")
    _gain(name)
    low, high = _range(bounds)
    if not low > 0:
        raise argparse.ArgumentTypeError(f"{text}: the gains are drawn log-uniformly, so LOW must be positive")
    return name, (low, high)


def _gains(text):
    gains = {}
    for pair in text.split(","):
        name, _, value = pair.partition("=")
        gains[_gain(name)] = closed_loop.finite_number(value)
    return gains


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m cosim.sweep",
        description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="study", required=True)
    for study in ("robustness", "gains"):
        p = commands.add_parser(study)
        p.add_argument("--runs", type=_count(1), required=True,
                       help="robustness: parts; gains: drawn gain sets")
        p.add_argument("--seed", type=_count(0), required=True)
        where = p.add_mutually_exclusive_group()
        where.add_argument("--workers", type=_count(1),
                           help="LocalCluster worker processes (default: the cores)")
        where.add_argument("--scheduler",
                           metavar="ADDRESS",
                           help="an existing Dask cluster's scheduler")
        where.add_argument("--serial", action="store_true",
                           help="in this process, without Dask")
        p.add_argument("--backend", choices=("fmpy", "native"), default="native")
        p.add_argument("--stop", type=closed_loop.positive,
                       help="stop time, positive (default: the SSP's)")
        p.add_argument("--ssp", type=pathlib.Path, default=closed_loop.SSP)
        p.add_argument("--out", type=pathlib.Path, required=True,
                       help="the Parquet file to write")
        p.add_argument("--plots", type=pathlib.Path,
                       help="also write the PNG figures into this folder")
    robustness = commands.choices["robustness"]
    robustness.add_argument("--tolerance", type=_fraction, default=0.1,
                            help="relative, on each k and d (default 0.1)")
    robustness.add_argument("--omega-range", type=_range, default=(0.05, 0.15),
                            metavar="LOW:HIGH")
    robustness.add_argument("--amplitude-max", type=closed_loop.not_negative, default=0.5,
                            help="of each axis's sine E")
    robustness.add_argument("--mode", choices=MODES + ("both",), default="both")
    robustness.add_argument("--parameter-set", action="append", default=[],
                            metavar="NAME",
                            help="an SSP parameter set applied to every run (e.g. alternative_gains); repeatable")
    g = commands.choices["gains"]
    g.add_argument("--design", choices=("lhs", "grid"), default="lhs")
    g.add_argument("--range", action="append", default=[], type=_gain_range,
                   metavar="GAIN=LOW:HIGH",
                   help=f"override a range (defaults: {DEFAULT_GAIN_RANGES})")
    g.add_argument("--mode", choices=MODES, default="fosmc_stc")
    g.add_argument("--refine", type=_count(0), default=0,
                   metavar="K",
                   help="refine around the K best runs")
    g.add_argument("--refine-runs", type=_count(1),
                   help="runs of the refinement (default: --runs)")
    g.add_argument("--also", action="append", default=[], type=_gains,
                   metavar="GAIN=V,...",
                   help="a gain set to run as well; repeatable")
    p = commands.add_parser("plot",
                            help="redraw the figures of a sweep's Parquet file")
    p.add_argument("table", type=pathlib.Path)
    p.add_argument("--out", type=pathlib.Path, required=True)
    args = parser.parse_args(argv)
    # The output's folder is checked before the sweep, not found out after it.
    folder = args.out.parent if args.study != "plot" else args.out
    if args.study != "plot" and not folder.is_dir():
        parser.error(f"--out {args.out}: the folder {folder} does not exist")

    if args.study == "plot":
        table, info = read(args.table)
        for path in plot(table, args.out, args.table.stem):
            print(path)
        return table
    if args.study == "robustness":
        options = dict(tolerance=args.tolerance, omega_range=args.omega_range, amplitude_max=args.amplitude_max,
                       modes=MODES if args.mode == "both" else (args.mode,), parameter_sets=args.parameter_set)
    else:
        options = dict(design=args.design, mode=args.mode, extra=args.also, refine=args.refine,
                       refine_runs=args.refine_runs,
                       ranges=dict(args.range))
    table = sweep(args.study, args.runs, args.seed, workers=args.workers, scheduler=args.scheduler,
                  backend=args.backend, out=args.out, stop=args.stop, serial=args.serial, ssp_path=args.ssp,
                  command="python -m cosim.sweep " + " ".join(argv if argv is not None else sys.argv[1:]), **options)
    status = table.column("status").to_pylist()
    print(f"{len(status)} runs: {status.count('ok')} ok, {status.count('diverged')} diverged, "
          f"{status.count('error')} failed; wrote {args.out}")
    if args.plots:
        for path in plot(table, args.plots, args.out.stem):
            print(path)
    return table


def _command_line():
    """main() as a process: errors on standard error without a traceback, and a non-zero exit when every
    run failed (a diverging run is a result; a run that could not be made is not)."""
    # SIGTERM unwinds like an exception, so that the executor closes and the payload folders are removed.
    signal.signal(signal.SIGTERM, closed_loop._terminate_as_exit)
    try:
        table = main()
    except (OSError, ValueError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    if hasattr(table, "column") and "status" in table.column_names:
        status = table.column("status").to_pylist()
        if status and status.count("error") == len(status):
            errors = table.column("error").to_pylist()
            print(f"error: every run failed; the first: {errors[0]}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(_command_line())
