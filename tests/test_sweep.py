"""The sweeps of cosim.sweep: their draws, their two backends, and Dask distributed (a 2-worker LocalCluster:
the same table as a serial run, divergence and errors recorded, a worker killed mid-sweep)."""

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cosim import closed_loop, sweep

from conftest import PAPER, ROOT

STOP = 1.5  # past t = 1, where the RMS error starts to be measured


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        yield c


def quiet(**kwargs):
    return dict(stream=open(os.devnull, "w"), **kwargs)


def test_robustness_draws_stay_within_the_stated_ranges_and_repeat_with_the_seed():
    cases = sweep.robustness_cases(400, seed=7, tolerance=0.05, omega_range=(0.02, 0.3), amplitude_max=0.2)
    assert len(cases) == 800 and [c.mode for c in cases[:4]] == ["fosmc", "fosmc_stc"] * 2
    parts = cases[::2]
    for name in sweep.PLANT_COEFFICIENTS:
        d = np.array([c.inputs[f"d_{name}"] for c in parts])
        assert d.min() >= -0.05 and d.max() <= 0.05 and d.max() - d.min() > 0.09
        applied = np.array([float(c.overrides[f"plant.{name}"]) for c in parts])
        np.testing.assert_allclose(applied, PAPER[name] * (1 + d), rtol=1e-15)
    omega = np.array([c.inputs["Omega_z"] for c in parts])
    assert omega.min() >= 0.02 and omega.max() <= 0.3
    for axis in "xy":
        a = np.array([c.inputs[f"E_{axis}_amplitude"] for c in parts])
        phase = np.array([c.inputs[f"E_{axis}_phase"] for c in parts])
        assert a.min() >= 0 and a.max() <= 0.2 and phase.min() >= 0 and phase.max() < 2 * math.pi
        assert {c.overrides[f"excitation.E_{axis}_shape"] for c in parts} == {"3"}
    # A part is one fabricated gyroscope: both modes see the same plant.
    assert all(cases[2 * i].overrides == cases[2 * i + 1].overrides for i in range(400))
    again = sweep.robustness_cases(400, seed=7, tolerance=0.05, omega_range=(0.02, 0.3), amplitude_max=0.2)
    assert [c.overrides for c in again] == [c.overrides for c in cases]
    fewer = sweep.robustness_cases(10, seed=7, tolerance=0.05, omega_range=(0.02, 0.3), amplitude_max=0.2)
    assert [c.overrides for c in fewer] == [c.overrides for c in cases[:20]], "part i does not depend on N"
    other = sweep.robustness_cases(400, seed=8, tolerance=0.05, omega_range=(0.02, 0.3), amplitude_max=0.2)
    assert other[0].overrides != cases[0].overrides


def test_latin_hypercube_puts_one_draw_in_each_stratum_of_each_gain():
    cases = sweep.gains_cases(50, seed=11)
    drawn = [c for c in cases if c.label == "drawn"]
    assert len(drawn) == 50 and [c.label for c in cases[50:]] == ["paper", "alternative"]
    for gain, (low, high) in sweep.DEFAULT_GAIN_RANGES.items():
        unit = (np.log([c.inputs[gain] for c in drawn]) - math.log(low)) / (math.log(high) - math.log(low))
        assert sorted(np.floor(unit * 50).astype(int)) == list(range(50)), gain
    assert cases[50].inputs == {"alpha": 40.0, "beta": 50.0, "gamma": 60.0, "K_s": 10.0, "k_1": 20.0, "k_2": 20.0}
    assert cases[51].inputs["gamma"] == 2000.0


def test_grid_covers_every_combination_of_levels_including_the_range_ends():
    cases = sweep.gains_cases(800, seed=0, design="grid", ranges={"alpha": (0.1, 10.0)})
    drawn = [c.inputs for c in cases if c.label == "drawn"]
    assert len(drawn) == 3 ** 6  # 4^6 = 4096 > 800
    assert len({tuple(d.values()) for d in drawn}) == 729
    np.testing.assert_allclose(sorted({d["alpha"] for d in drawn}), [0.1, 1.0, 10.0], rtol=1e-14)


def test_pareto_front_is_what_no_other_point_beats():
    rng = np.random.default_rng(3)
    error, effort = rng.lognormal(size=300), rng.lognormal(size=300)
    front = set(sweep.pareto_front(error, effort))
    for i in range(300):
        beaten = np.any((error <= error[i]) & (effort <= effort[i]) & ((error < error[i]) | (effort < effort[i])))
        assert (i in front) == (not beaten)


def test_refinement_draws_inside_a_tenth_of_each_range_around_the_best_runs():
    records = [{"run": i, "label": "drawn", "status": "ok", "mode": "fosmc_stc", "rms_e": float(10 - i),
                **{g: math.sqrt(low * high) * (1.5 if i == 9 else 1.0) for g, (low, high) in sweep.DEFAULT_GAIN_RANGES.items()}}
               for i in range(10)]
    records[8]["status"] = "diverged"  # not a candidate, however low its error field
    cases = sweep.refinement_cases(records, runs=9, best=2, seed=1, first_run=10)
    assert len(cases) == 9 and [c.run for c in cases] == list(range(10, 19)) and {c.stage for c in cases} == {1}
    assert [c.label for c in cases].count("refined around run 9") == 5
    assert [c.label for c in cases].count("refined around run 7") == 4
    for c in cases:
        centre = records[int(c.label.rsplit(" ", 1)[1])]
        for g, (low, high) in sweep.DEFAULT_GAIN_RANGES.items():
            width = math.log(high) - math.log(low)
            assert abs(math.log(c.inputs[g]) - math.log(centre[g])) <= sweep.REFINE_WIDTH * width / 2 + 1e-12


def test_fmpy_and_native_backends_give_the_same_numbers(cluster):
    native = sweep.sweep("robustness", 2, seed=4, serial=True, stop=STOP, **quiet())
    fmpy_serial = sweep.sweep("robustness", 2, seed=4, serial=True, stop=STOP, backend="fmpy", **quiet())
    fmpy_on_workers = sweep.sweep("robustness", 1, seed=4, scheduler=cluster.scheduler_address, stop=STOP,
                                  backend="fmpy", **quiet())
    assert native.column("status").to_pylist() == ["ok"] * 4
    assert sweep.comparable(native).equals(sweep.comparable(fmpy_serial))
    assert sweep.comparable(native.slice(0, 2)).equals(sweep.comparable(fmpy_on_workers))
    # And the numbers are the closed loop's: the first part's FOSMC run recomputed by the fmpy runner.
    case = sweep.robustness_cases(2, seed=4)[0]
    result = closed_loop.run(closed_loop.Scenario("check", [case.mode], stop=STOP, overrides=case.overrides))
    late = result["time"] >= 1.0
    assert native.column("rms_e_x")[0].as_py() == float(np.sqrt(np.mean(result["e_x"][late] ** 2)))
    assert native.column("max_u")[0].as_py() == float(max(np.max(np.abs(result["u_x"])), np.max(np.abs(result["u_y"]))))


def test_a_cluster_gives_the_serial_table_and_records_divergence_and_errors(cluster, tmp_path):
    options = dict(stop=STOP, extra=[{"gamma": 1e7}, {"gamma": -1.0}], refine=1, refine_runs=2)
    out = tmp_path / "gains.parquet"
    on_cluster = sweep.sweep("gains", 4, seed=2, scheduler=cluster.scheduler_address, out=out, **options, **quiet())
    serial = sweep.sweep("gains", 4, seed=2, serial=True, **options, **quiet())
    assert sweep.comparable(on_cluster).equals(sweep.comparable(serial))
    rows = on_cluster.to_pylist()
    assert [r["label"] for r in rows[:8]] == ["drawn"] * 4 + ["paper", "alternative", "extra", "extra"]
    assert [r["stage"] for r in rows[8:]] == [1, 1]
    diverged, failed = rows[6], rows[7]
    assert diverged["status"] == "diverged" and diverged["rms_e"] is None
    # Where the fmpy runner, a master written apart, sees it leave the bound.
    alone = closed_loop.run(closed_loop.Scenario("diverging", ["fosmc_stc"], stop=STOP,
                                                 overrides={f"controller.{g}": repr(v) for g, v in
                                                            {**sweep.reference_gains()["paper"], "gamma": 1e7}.items()
                                                            if g in sweep.GAIN_NAMES}))
    assert diverged["diverged_at"] == alone["diverged_at"] and 0 < diverged["diverged_at"] < STOP
    assert failed["status"] == "error" and "gamma" in failed["error"] and "outside the range" in failed["error"]
    assert all(r["status"] == "ok" for r in rows[:6] + rows[8:])
    # The gain analysis rides with every draw: a negative gamma has a root in the unstable sector.
    assert diverged["matignon_stable"] is False and failed["matignon_stable"] is False
    assert rows[4]["matignon_stable"] is True and 1.8 < rows[4]["matignon_margin_deg"] < 1.9
    # The Parquet file holds the same table, with what it was run with.
    table, info = sweep.read(out)
    assert sweep.comparable(table).equals(sweep.comparable(on_cluster))
    assert info["study"] == "gains" and info["seed"] == 2 and info["stop"] == STOP and info["backend"] == "native"


def test_a_worker_killed_mid_sweep_loses_no_run(cluster):
    serial = sweep.sweep("robustness", 6, seed=9, serial=True, stop=3.0, **quiet())
    scheduler = cluster.scheduler  # in this process: its view of the workers, read without a second client
    killed = {}

    def kill_once(record):
        for address, worker in sorted(scheduler.workers.items()):
            if not killed and worker.processing:
                killed.update(worker=address, pid=worker.pid, tasks=[t.key for t in worker.processing])
                os.kill(worker.pid, signal.SIGKILL)

    on_cluster = sweep.sweep("robustness", 6, seed=9, scheduler=cluster.scheduler_address, stop=3.0,
                             progress=kill_once, **quiet())
    assert killed["tasks"], "a worker was killed while it ran a task"
    assert on_cluster.num_rows == 12 and sweep.comparable(on_cluster).equals(sweep.comparable(serial))
    # The nanny started a new worker process in its place.
    for _ in range(600):
        pids = [w.pid for w in scheduler.workers.values()]
        if len(pids) == 2 and killed["pid"] not in pids:
            break
        time.sleep(0.1)
    assert len(pids) == 2 and killed["pid"] not in pids


def test_command_runs_on_a_local_cluster_prints_the_dashboard_and_redraws_from_parquet(tmp_path):
    out = tmp_path / "robustness.parquet"
    done = subprocess.run([sys.executable, "-m", "cosim.sweep", "robustness", "--runs", "2", "--seed", "5",
                           "--workers", "2", "--stop", str(STOP), "--mode", "fosmc", "--out", str(out),
                           "--plots", str(tmp_path / "figures")], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Dask dashboard: http://" in done.stderr and "[2/2] 100.0 %" in done.stderr
    table, info = sweep.read(out)
    assert table.num_rows == 2 and table.column("mode").to_pylist() == ["fosmc", "fosmc"]
    assert info["command"].startswith("python -m cosim.sweep robustness --runs 2")
    serial = sweep.sweep("robustness", 2, seed=5, serial=True, stop=STOP, modes=("fosmc",), **quiet())
    assert sweep.comparable(table).equals(sweep.comparable(serial))
    redrawn = subprocess.run([sys.executable, "-m", "cosim.sweep", "plot", str(out), "--out", str(tmp_path / "again")],
                             cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert redrawn.returncode == 0, redrawn.stderr
    for name in ("robustness_distributions.png", "robustness_error_vs_inputs.png"):
        for folder in ("figures", "again"):
            assert (tmp_path / folder / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
