"""The sweeps of cosim.sweep: their draws, their two backends, and Dask distributed (a 2-worker LocalCluster:
the same table as a serial run, divergence and errors recorded, a worker killed mid-sweep)."""

import math
import re
import pathlib
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cosim import closed_loop, metrics, sweep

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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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


def synthetic(records, study):
    return sweep.to_table(records, {"study": study})


def test_robustness_findings_on_a_table_with_known_answers():
    rng = np.random.default_rng(0)
    records = []
    for part in range(100):
        d_k_yy = rng.uniform(-0.1, 0.1)
        for mode in sweep.MODES:
            # RMS error 1 + 5 d_k_yy: the parts with |d_k_yy| <= 0.02 (a fifth) are within 10 % of the nominal 1.
            records.append({"run": len(records), "stage": 0, "label": f"part {part}", "mode": mode,
                            "d_k_yy": d_k_yy, "Omega_z": rng.uniform(), "status": "ok", "diverged_at": None,
                            "error": None, "rms_e": 1 + 5 * d_k_yy, "max_u": 10.0 + part})
    records[0].update(status="diverged", diverged_at=0.3, rms_e=None, max_u=None)
    found = sweep.robustness_findings(synthetic(records, "robustness"), {"fosmc": 1.0, "fosmc_stc": 1.0})
    d = np.array([r["d_k_yy"] for r in records[2::2]])  # the parts that completed in FOSMC
    f, c = found["fosmc"], found["fosmc_stc"]
    assert (f["parts"], f["ok"], f["diverged"], f["failed"]) == (100, 99, 1, 0)
    assert f["within_10_percent"] == np.sum(np.abs(5 * d) <= 0.1) / 100
    assert f["rms_e_median"] == np.median(1 + 5 * d) and f["rms_e_max"] == np.max(1 + 5 * d)
    assert f["max_u_median"] == 60.0 and f["tracking"] == 0.0
    assert f["strongest_input"] == c["strongest_input"] == "d_k_yy" and f["strongest_rho"] == pytest.approx(1.0)
    every = np.array([r["d_k_yy"] for r in records[1::2]])
    assert c["ok"] == 100 and c["within_10_percent"] == np.sum(np.abs(5 * every) <= 0.1) / 100


def test_gains_findings_on_a_table_with_known_answers():
    def run(i, label, rms_e, rms_u, stable, status="ok", stage=0):
        return {"run": i, "stage": stage, "label": label, "mode": "fosmc_stc", **dict.fromkeys(sweep.GAIN_NAMES, 1.0 + i),
                "status": status, "diverged_at": None, "error": None, "rms_e": rms_e if status == "ok" else None,
                "rms_u": rms_u if status == "ok" else None, "matignon_stable": stable, "matignon_margin_deg": 1.0}
    records = [run(0, "drawn", 0.05, 100.0, True), run(1, "drawn", 0.5, 50.0, True), run(2, "drawn", 2.0, 10.0, False),
               run(3, "drawn", 0.08, 300.0, False), run(4, "drawn", 0, 0, False, status="diverged"),
               run(5, "paper", 3.0, 200.0, True), run(6, "alternative", 0.06, 90.0, True),
               run(7, "refined around run 0", 0.01, 120.0, True, stage=1)]
    g = sweep.gains_findings(synthetic(records, "gains"))
    assert (g["drawn"], g["refined"]) == (5, 1)
    assert (g["stable"], g["diverged"], g["tracking"]) == (0.4, 0.2, 0.4)
    assert (g["tracking_if_stable"], g["tracking_if_unstable"]) == (0.5, 1 / 3)
    assert g["best"]["run"] == 7 and g["best"]["rms_e"] == 0.01
    # Among the 5 completed searched runs (drawn and refined): paper beaten in error by all 5, in both
    # error and effort by runs 0, 1, 2 and 7; the alternative beaten in error by 0.05 and 0.01 only, and in
    # both by none.
    assert g["paper"] == {"status": "ok", "rms_e": 3.0, "rms_u": 200.0, "better_error": 1.0, "dominated_by": 4}
    assert g["alternative"]["better_error"] == 0.4 and g["alternative"]["dominated_by"] == 0
    # (error, effort): (0.01, 120), (0.05, 100), (0.5, 50) and (2.0, 10); (0.08, 300) is beaten by (0.05, 100).
    assert g["pareto_size"] == 4


def test_every_sweep_placeholder_of_the_report_template_is_filled():
    import re
    from cosim import report
    records = [{"run": i, "stage": 0, "label": f"part {i // 2}", "mode": sweep.MODES[i % 2], "d_k_xx": 0.01 * i,
                "status": "ok", "diverged_at": None, "error": None, "rms_e": 1.0 + 0.1 * i, "max_u": 5.0} for i in range(8)]
    robustness = sweep.robustness_findings(synthetic(records, "robustness"), {"fosmc": 1.0, "fosmc_stc": 1.0})
    cases = sweep.gains_cases(3, seed=0)
    gain_records = [sweep.with_verdicts({"run": c.run, "stage": 0, "label": c.label, "mode": c.mode, **c.inputs,
                                         "status": "ok", "diverged_at": None, "error": None, "rms_e": 1.0 / (1 + c.run),
                                         "rms_u": 10.0 + c.run}, 2.5) for c in cases]
    gains_found = sweep.gains_findings(synthetic(gain_records, "gains"))
    extra = {"command": "python -m cosim.sweep ...", "wall_seconds": 1.0, "runs": 8}
    values = report.sweep_values({"robustness_paper": {**robustness, **extra}, "robustness_alternative": {**robustness, **extra},
                                  "gains": {**gains_found, **extra}})
    wanted = set(re.findall(r"\$\{(sweep_[a-z0-9_]+)\}", report.TEMPLATE.read_text()))
    assert wanted and wanted <= set(values), sorted(wanted - set(values))


@pytest.mark.slow
def test_workers_run_from_the_payload_not_from_the_client_files(cluster, tmp_path):
    """The SSP's bytes and the master's travel with the work: a worker runs a case whose SSP file is gone."""
    import shutil
    from dask.distributed import Client
    copy = tmp_path / "loop.ssp"
    shutil.copy(closed_loop.SSP, copy)
    payload = sweep.make_payload(copy, "native", STOP)
    omega = sweep.metrics.plant_mode_frequency(copy)
    copy.unlink()
    case = sweep.robustness_cases(1, seed=3)[0]
    with Client(cluster.scheduler_address) as client:
        record = client.submit(sweep.run_case, case, payload, omega, pure=False).result()
    serial = sweep.sweep("robustness", 1, seed=3, serial=True, stop=STOP, **quiet()).to_pylist()[0]
    assert record["status"] == "ok"
    assert {k: v for k, v in record.items() if k != "seconds"} == {k: v for k, v in serial.items() if k != "seconds"}


def test_a_native_master_that_dies_is_a_recorded_error(tmp_path):
    """A master killed without a word (here a stand-in that kills itself) is an error record, not a crash."""
    payload = stand_in_payload(tmp_path / "killed", "#!/bin/sh\nkill -9 $$\n")
    record = sweep.run_case(sweep.robustness_cases(1, seed=0)[0], payload, 1.0)
    assert record["status"] == "error" and record["error"] == "RuntimeError: the native master ended with killed by signal 9 and said nothing"
    assert record["rms_e"] is None and record["diverged_at"] is None


@pytest.mark.slow
def test_a_sweep_on_a_local_cluster_leaves_this_process_importing_its_own_package(cluster):
    """The package goes to the workers only: the scheduler, in this process, must not replace it."""
    import importlib
    import cosim
    before = pathlib.Path(cosim.__file__).resolve()
    sweep.sweep("robustness", 1, seed=1, scheduler=cluster.scheduler_address, stop=0.01, modes=("fosmc",), **quiet())
    report = importlib.import_module("cosim.report")
    assert pathlib.Path(cosim.__file__).resolve() == before == ROOT / "cosim" / "__init__.py"
    assert pathlib.Path(report.__file__).resolve().parent == ROOT / "cosim" and report.TEMPLATE.exists()


@pytest.mark.slow
def test_the_dashboard_address_serves_the_dashboard(cluster):
    """The address a sweep prints is a live page (bokeh is installed for it), not a bare URL."""
    import urllib.request
    with urllib.request.urlopen(cluster.dashboard_link, timeout=30) as response:
        assert response.status == 200 and "Dask" in response.read().decode(errors="replace")


# The pieces, on short runs and without a cluster but one of one worker (the mutation runs use these)

SHORT = 1.05  # just past t = 1, so that every metric has samples


def test_a_serial_sweep_records_each_run_as_the_fmpy_runner_measures_it(tmp_path):
    from cosim import metrics
    seen, stream = [], tmp_path / "progress.txt"
    out = tmp_path / "sub" / "robustness.parquet"
    with open(stream, "w") as progress_stream:
        table = sweep.sweep("robustness", 2, seed=5, serial=True, stop=SHORT, out=out, progress=seen.append,
                            stream=progress_stream, command="the command", tolerance=0.05)
    rows = table.to_pylist()
    assert [r["run"] for r in rows] == [0, 1, 2, 3] and [r["mode"] for r in rows] == ["fosmc", "fosmc_stc"] * 2
    assert [r["label"] for r in rows] == ["part 0", "part 0", "part 1", "part 1"] and {r["stage"] for r in rows} == {0}
    assert [r["run"] for r in seen] == [0, 1, 2, 3]
    cases = sweep.robustness_cases(2, seed=5, tolerance=0.05)
    omega = metrics.plant_mode_frequency()
    for row, case in zip(rows, cases):
        assert row["status"] == "ok" and row["error"] is None and row["diverged_at"] is None and row["seconds"] > 0
        assert {k: row[k] for k in case.inputs} == case.inputs
        alone = metrics.compute(closed_loop.run(closed_loop.Scenario("alone", [case.mode], stop=SHORT, overrides=case.overrides)), omega)
        for key in ("rms_e_x", "rms_e_y", "max_e_x", "max_u_y", "rms_u_x", "tv_u_y", "hf_u_x", "overshoot_x", "undershoot_y"):
            assert row[key] == pytest.approx(alone[key], rel=1e-12, abs=1e-300), key
        assert row["rms_e"] == max(row["rms_e_x"], row["rms_e_y"]) and row["hf_u"] == max(row["hf_u_x"], row["hf_u_y"])
    again, info = sweep.read(out)
    assert again.equals(table)
    assert info["study"] == "robustness" and info["runs"] == 2 and info["seed"] == 5 and info["backend"] == "native"
    assert info["stop"] == SHORT and info["executor"] == "serial" and info["command"] == "the command"
    import hashlib
    assert info["ssp_sha256"] == hashlib.sha256(closed_loop.SSP.read_bytes()).hexdigest()
    assert info["options"] == {"tolerance": 0.05, "refine": 0, "refine_runs": 2}
    assert info["setup_seconds"] >= 0 and info["wall_seconds"] > 0
    last = stream.read_text().splitlines()[-1]
    assert re.fullmatch(r"\[4/4\] 100\.0 %, \d+\.\d\d runs/s, 0 diverged, 0 failed", last), last


def test_a_serial_gain_sweep_refines_around_its_best_draws_and_carries_the_verdicts(tmp_path):
    from cosim import gains
    from test_closed_loop import rewritten_ssp
    # The SSP's own paper gains (alpha 41 here) and the given ranges, also for the refinement.
    ssp = rewritten_ssp(tmp_path, r'(<ssv:Parameter name="controller.alpha">\s*<ssv:Real value=")40(")', r"\g<1>41\g<2>",
                        member="resources/paper.ssv")
    progress = tmp_path / "progress.txt"
    started = time.perf_counter()
    with open(progress, "w") as stream:
        table = sweep.sweep("gains", 3, seed=2, serial=True, stop=SHORT, refine=2, refine_runs=3, mode="fosmc",
                            extra=[{"gamma": 7.0}], ranges={"alpha": (1.0, 2.0)}, ssp_path=ssp, stream=stream)
    took = time.perf_counter() - started
    rows = table.to_pylist()
    assert [r["alpha"] for r in rows[3:6]] == [41.0, 0.05, 41.0], "the paper's, the alternative, the extra set on the paper's"
    assert all(1.0 <= r["alpha"] <= 2.0 for r in rows[:3] + rows[6:])
    drawn = [c.inputs for c in sweep.gains_cases(3, seed=2, ranges={"alpha": (1.0, 2.0)}, ssp_path=ssp)][:3]
    assert [{g: r[g] for g in sweep.GAIN_NAMES} for r in rows[:3]] == drawn
    assert not any(r["status"] == "error" for r in rows), [r["error"] for r in rows]
    assert progress.read_text().splitlines()[-1].startswith("[9/9] 100.0 %"), "the total counts the refinement"
    assert 0 < sweep.read_info(table)[1]["wall_seconds"] <= took
    assert [r["label"] for r in rows][:6] == ["drawn"] * 3 + ["paper", "alternative", "extra"]
    assert [r["run"] for r in rows] == list(range(9)) and [r["stage"] for r in rows] == [0] * 6 + [1] * 3
    assert {r["mode"] for r in rows} == {"fosmc"}
    best = sorted((r for r in rows[:3] if r["status"] == "ok"), key=lambda r: r["rms_e"])[:2]
    assert {r["label"] for r in rows[6:]} == {f"refined around run {r['run']}" for r in best}
    assert rows[5]["gamma"] == 7.0
    mu = closed_loop.controller_parameters(ssp)["mu"]
    for r in rows:
        a = gains.analyse(r["alpha"], r["beta"], r["gamma"], mu)
        assert r["matignon_stable"] == a.stable and r["matignon_margin_deg"] == a.margin_degrees()
        assert r["poles_re"] == [m.real for m in a.modes] and r["poles_im"] == [m.imag for m in a.modes]
        slowest = max(a.modes, key=lambda m: m.real)
        assert (r["slowest_pole_re"], r["slowest_pole_im"]) == (slowest.real, abs(slowest.imag))
    assert table.schema.field("matignon_stable").type == "bool" and table.schema.field("run").type == "int64"
    assert str(table.schema.field("poles_re").type) == "list<item: double>"


@pytest.mark.slow  # a LocalCluster does not start in mutmut's forked test processes: left out of mutation runs
def test_a_one_worker_cluster_gives_the_serial_table():
    serial = sweep.sweep("robustness", 1, seed=9, serial=True, stop=SHORT, **quiet())
    distributed = sweep.sweep("robustness", 1, seed=9, workers=1, stop=SHORT, **quiet())
    assert sweep.comparable(distributed).equals(sweep.comparable(serial))
    assert sweep.read_info(distributed)[1]["executor"] == "LocalCluster of 1 workers"


def test_the_command_line_runs_a_sweep_and_says_what_came_of_it(tmp_path, capsys):
    out = tmp_path / "r.parquet"
    table = sweep.main(["robustness", "--runs", "1", "--seed", "2", "--serial", "--stop", str(SHORT), "--mode", "fosmc",
                        "--parameter-set", "alternative_gains", "--out", str(out)])
    assert capsys.readouterr().out.splitlines()[-1] == f"1 runs: 1 ok, 0 diverged, 0 failed; wrote {out}"
    row = table.to_pylist()[0]
    assert row["mode"] == "fosmc" and row["rms_e"] < 0.1, "the alternative gains track"
    assert sweep.read(out)[0].equals(table)


class Recorder:
    """Stands in for sweep.sweep (and sweep.plot): records the call, returns a table of three runs."""

    def __init__(self):
        self.calls = []

    def sweep(self, *args, **kwargs):
        self.calls.append((args, kwargs))
        return sweep.to_table([{"run": i, "status": s} for i, s in enumerate(("ok", "diverged", "error"))], {"study": "x"})

    def plot(self, table, folder, prefix):
        self.calls.append(((table.num_rows, folder, prefix), {}))
        return [pathlib.Path(folder) / f"{prefix}_a.png", pathlib.Path(folder) / f"{prefix}_b.png"]


def test_the_command_line_passes_every_option(tmp_path, capsys, monkeypatch):
    record = Recorder()
    monkeypatch.setattr(sweep, "sweep", record.sweep)
    monkeypatch.setattr(sweep, "plot", record.plot)
    out, plots, ssp = tmp_path / "r.parquet", tmp_path / "plots", tmp_path / "other.ssp"
    argv = ["robustness", "--runs", "3", "--seed", "2", "--workers", "5", "--backend", "fmpy", "--stop", "1.5",
            "--ssp", str(ssp), "--mode", "fosmc", "--tolerance", "0.02", "--omega-range", "0.2:0.3",
            "--amplitude-max", "0.1", "--parameter-set", "alternative_gains", "--parameter-set", "disturbance",
            "--out", str(out), "--plots", str(plots)]
    sweep.main(argv)
    args, kwargs = record.calls[0]
    assert args == ("robustness", 3, 2)
    assert kwargs == {"workers": 5, "scheduler": None, "backend": "fmpy", "out": out, "stop": 1.5, "serial": False,
                      "ssp_path": ssp, "command": "python -m cosim.sweep " + " ".join(argv), "tolerance": 0.02,
                      "omega_range": (0.2, 0.3), "amplitude_max": 0.1, "modes": ("fosmc",),
                      "parameter_sets": ["alternative_gains", "disturbance"]}
    assert record.calls[1] == ((3, plots, "r"), {})
    assert capsys.readouterr().out.splitlines() == [f"3 runs: 1 ok, 1 diverged, 1 failed; wrote {out}",
                                                    str(plots / "r_a.png"), str(plots / "r_b.png")]
    sweep.main(["robustness", "--runs", "1", "--seed", "0", "--scheduler", "tcp://host:8786", "--out", str(out)])
    args, kwargs = record.calls[2]
    assert kwargs["scheduler"] == "tcp://host:8786" and kwargs["workers"] is None and kwargs["backend"] == "native"
    assert kwargs["stop"] is None and kwargs["ssp_path"] == closed_loop.SSP and len(record.calls) == 3
    assert (kwargs["tolerance"], kwargs["omega_range"], kwargs["amplitude_max"], kwargs["modes"], kwargs["parameter_sets"]) == (
        0.1, (0.05, 0.15), 0.5, sweep.MODES, [])
    argv = ["gains", "--runs", "4", "--seed", "1", "--serial", "--design", "grid", "--range", "alpha=1:2", "--range",
            "k_2=3:4", "--also", "gamma=7,k_2=3", "--also", "beta=2", "--mode", "fosmc", "--refine", "2",
            "--refine-runs", "6", "--out", str(out)]
    sweep.main(argv)
    args, kwargs = record.calls[3]
    assert args == ("gains", 4, 1) and kwargs["serial"] is True
    assert {k: kwargs[k] for k in ("design", "mode", "extra", "refine", "refine_runs", "ranges")} == {
        "design": "grid", "mode": "fosmc", "extra": [{"gamma": 7.0, "k_2": 3.0}, {"beta": 2.0}], "refine": 2,
        "refine_runs": 6, "ranges": {"alpha": (1.0, 2.0), "k_2": (3.0, 4.0)}}
    sweep.main(["gains", "--runs", "4", "--seed", "1", "--out", str(out)])
    _, kwargs = record.calls[4]
    assert {k: kwargs[k] for k in ("design", "mode", "extra", "refine", "refine_runs", "ranges")} == {
        "design": "lhs", "mode": "fosmc_stc", "extra": [], "refine": 0, "refine_runs": None, "ranges": {}}
    # plot: the figures of a written table, redrawn.
    import pyarrow.parquet as pq
    written = tmp_path / "written.parquet"
    pq.write_table(sweep.to_table([{"run": 0, "status": "ok"}, {"run": 1, "status": "ok"}], {"study": "robustness"}), written)
    capsys.readouterr()
    again = sweep.main(["plot", str(written), "--out", str(plots)])
    assert again.num_rows == 2 and record.calls[5] == ((2, plots, "written"), {})
    assert capsys.readouterr().out.splitlines() == [str(plots / "written_a.png"), str(plots / "written_b.png")]


def test_the_command_line_takes_its_defaults_by_name_and_records_how_it_was_called(monkeypatch):
    record = Recorder()
    monkeypatch.setattr(sweep, "sweep", record.sweep)
    sweep.main(["robustness", "--runs", "1", "--seed", "0", "--backend", "native", "--mode", "both", "--out", "r.parquet"])
    sweep.main(["gains", "--runs", "1", "--seed", "0", "--design", "lhs", "--mode", "fosmc_stc", "--out", "g.parquet"])
    assert record.calls[0][1]["backend"] == "native" and record.calls[0][1]["modes"] == sweep.MODES
    assert record.calls[1][1]["design"] == "lhs" and record.calls[1][1]["mode"] == "fosmc_stc"
    monkeypatch.setattr(sys, "argv", ["/somewhere/cosim/sweep.py", "robustness", "--runs", "1", "--seed", "0", "--out", "r.parquet"])
    sweep.main()
    assert record.calls[2][1]["command"] == "python -m cosim.sweep robustness --runs 1 --seed 0 --out r.parquet"


def test_the_command_line_refuses_two_places_to_run():
    with pytest.raises(SystemExit):
        sweep.main(["robustness", "--runs", "1", "--seed", "0", "--serial", "--workers", "2", "--out", "x.parquet"])


def stand_in_payload(folder, script):
    """A payload whose native master is the given script."""
    folder.mkdir(parents=True, exist_ok=True)
    master = folder / "cosim-master"
    master.write_text(script)
    master.chmod(0o755)
    return sweep.Payload(closed_loop.SSP.read_bytes(), master.read_bytes(), folder.name, 1.0, "native")


def test_a_native_run_that_ends_early_without_diverging_is_an_error(tmp_path):
    case = sweep.robustness_cases(1, seed=0)[0]
    early = stand_in_payload(tmp_path / "early", f"#!{sys.executable}\nimport struct, sys\nsys.stdin.readline()\n"
                             "trace = b'time,x\\ndiverged_at -\\n' + struct.pack('<6d', 0.0, 1.0, 0.25, 2.0, 0.5, 3.0)\n"
                             "sys.stdout.buffer.write(b'ok %d\\n' % len(trace) + trace)\n")
    record = sweep.run_case(case, early, 1.0)
    assert record["status"] == "error" and record["error"] == "RuntimeError: the run ended at t = 0.5, before the stop time 1.0"
    said = stand_in_payload(tmp_path / "said", "#!/bin/sh\necho 'first line' >&2\necho 'error: no such parameter set' >&2\nexit 3\n")
    assert sweep.run_case(case, said, 1.0)["error"] == "RuntimeError: error: no such parameter set"
    quiet_exit = stand_in_payload(tmp_path / "quiet", "#!/bin/sh\nexit 4\n")
    assert sweep.run_case(case, quiet_exit, 1.0)["error"] == "RuntimeError: the native master ended with exit status 4 and said nothing"


def test_a_served_master_that_writes_much_to_standard_error_keeps_serving(tmp_path):
    """The FMUs' warnings go to the master's standard error over all its runs: far more than a pipe holds
    (64 KiB here) must not stop it, and the last of it is the message when it ends."""
    case = sweep.robustness_cases(1, seed=0)[0]
    chatty = tmp_path / "cosim-master"
    chatty.write_text(f"#!{sys.executable}\nimport struct, sys\n"
                      "trace = b'time,x\\ndiverged_at -\\n' + struct.pack('<4d', 0.0, 1.0, 1.0, 2.0)\n"
                      "for n, line in enumerate(sys.stdin):\n"
                      "    sys.stderr.write('warning: a step\\n' * 20000)\n"
                      "    sys.stderr.flush()\n"
                      "    if n == 2:\n"
                      "        sys.stderr.write('error: gave up\\n')\n"
                      "        sys.exit(5)\n"
                      "    sys.stdout.buffer.write(b'ok %d\\n' % len(trace) + trace)\n"
                      "    sys.stdout.flush()\n")
    chatty.chmod(0o755)
    sweep._stop_servers()
    for _ in range(2):
        trace = sweep.run_native(chatty, "loop.ssp", case, 1.0)
        assert list(trace["time"]) == [0.0, 1.0] and trace["diverged_at"] is None
    with pytest.raises(RuntimeError, match="^error: gave up$"):
        sweep.run_native(chatty, "loop.ssp", case, 1.0)
    assert sweep._SERVERS == {}


def test_a_native_run_passes_the_cases_sets_and_overrides(tmp_path):
    echo = tmp_path / "cosim-master"
    echo.write_text(f"#!{sys.executable}\nimport sys\n"
                    "sys.stderr.write(' '.join(sys.argv[1:]) + ' | ' + sys.stdin.readline().rstrip('\\n').replace('\\t', ' '))\n"
                    "sys.exit(1)\n")
    echo.chmod(0o755)
    case = sweep.Case(0, "fosmc", "one", {}, {"plant.k_xx": "1.5", "controller.k_2": "2"}, sets=("alternative_gains", "disturbance"))
    with pytest.raises(RuntimeError) as said:
        sweep.run_native(echo, "loop.ssp", case, 0.25)
    assert str(said.value) == ("--serve --ssp loop.ssp --backend fmi --format binary | --stop 0.25 --parameter-set fosmc "
                               "--parameter-set alternative_gains --parameter-set disturbance "
                               "--set plant.k_xx=1.5 --set controller.k_2=2 --columns time,e_x,e_y,u_x,u_y")


def test_one_native_master_serves_a_workers_runs_as_separate_runs_would(tmp_path):
    """The served runs are the very traces of one-shot runs of the same cases, in the columns the metrics
    read, one process serves them all, and a case it refuses is that run's error, not the end of the
    process."""
    master = ROOT / "target" / "release" / "cosim-master"
    cases = [sweep.robustness_cases(1, seed=4)[0], sweep.Case(1, "fosmc", "nominal", {}, {"plant.k_xx": "1.05"})]
    sweep._stop_servers()
    served = [sweep.run_native(master, closed_loop.SSP, case, SHORT) for case in cases]
    [server] = sweep._SERVERS.values()
    with pytest.raises(RuntimeError, match="no resources/nonexistent.ssv in the SSP"):
        sweep.run_native(master, closed_loop.SSP, sweep.Case(2, "fosmc", "bad", {}, {}, sets=("nonexistent",)), SHORT)
    again = sweep.run_native(master, closed_loop.SSP, cases[0], SHORT)
    assert list(sweep._SERVERS.values()) == [server] and server.poll() is None
    for case, result in zip(cases + [cases[0]], served + [again]):
        once = subprocess.run([str(master), "--ssp", str(closed_loop.SSP), "--backend", "fmi", "--format", "binary",
                               *sweep._case_arguments(case, SHORT)], capture_output=True, check=True)
        alone = sweep._trace(once.stdout)
        assert list(result) == [*metrics.SIGNALS, "diverged_at"] and len(alone) > len(result)
        assert alone["diverged_at"] == result["diverged_at"]
        for column in metrics.SIGNALS:
            assert np.array_equal(alone[column], result[column]), column
    sweep._stop_servers()
    assert server.returncode == 0


def test_the_fmpy_backend_runs_the_same_case_with_its_sets():
    case = sweep.robustness_cases(1, seed=3, parameter_sets=("alternative_gains",))[1]
    native = sweep.run_case(case, sweep.make_payload(closed_loop.SSP, "native", SHORT), 1.0)
    through_fmpy = sweep.run_case(case, sweep.make_payload(closed_loop.SSP, "fmpy", SHORT), 1.0)
    assert native["status"] == through_fmpy["status"] == "ok" and native["rms_e"] < 0.1
    assert {k: v for k, v in native.items() if k != "seconds"} == {k: v for k, v in through_fmpy.items() if k != "seconds"}


def test_a_payload_holds_the_ssp_and_the_master_and_names_them_by_digest(tmp_path, monkeypatch):
    import hashlib
    native = sweep.make_payload(closed_loop.SSP, "native", None)
    assert native.stop == 10.0 and native.backend == "native" and native.ssp == closed_loop.SSP.read_bytes()
    assert native.master == sweep.NATIVE_MASTER.read_bytes()
    assert native.digest == hashlib.sha256(native.ssp + native.master).hexdigest()
    fmpy_payload = sweep.make_payload(closed_loop.SSP, "fmpy", "2")
    assert fmpy_payload.master == b"" and fmpy_payload.stop == 2.0
    ssp, master = sweep._files(native)
    assert ssp.read_bytes() == native.ssp and master.read_bytes() == native.master and os.access(master, os.X_OK)
    assert sweep._files(native) == (ssp, master), "written once per process"
    assert sweep._files(fmpy_payload)[1] is None
    with pytest.raises(ValueError, match="^backend 'ssh' is neither 'fmpy' nor 'native'$"):
        sweep.make_payload(closed_loop.SSP, "ssh", None)
    monkeypatch.setattr(sweep, "NATIVE_MASTER", tmp_path / "nowhere")
    with pytest.raises(FileNotFoundError, match="nowhere is missing: cargo build --release -p packaging"):
        sweep.make_payload(closed_loop.SSP, "native", None)


def test_the_metric_columns_are_those_the_metrics_give():
    from cosim import metrics
    result = closed_loop.run(closed_loop.Scenario("columns", ["fosmc"], stop=0.01))
    summary = sweep.summarize(metrics.compute(result, 1.0))
    assert set(summary) == set(sweep._metric_names())
    assert all(math.isnan(summary[k]) for k in ("rms_e", "rms_e_x", "max_e")), "no samples after t = 1 (and 0.5)"
    assert summary["max_u"] == max(summary["max_u_x"], summary["max_u_y"]) and not math.isnan(summary["max_u"])


def test_progress_lines_count_runs_diverged_and_failed(tmp_path):
    path = tmp_path / "p.txt"
    with open(path, "w") as stream:
        every = sweep.Progress(10, stream, every=0.0)
        for status in ("ok", "diverged", "error"):
            every({"status": status})
        rare = sweep.Progress(2, stream, every=3600.0)
        rare({"status": "ok"})
        rare({"status": "error"})
    lines = path.read_text().splitlines()
    pattern = r"\[ ?{}/{}\] +{} %, \d+\.\d\d runs/s, {} diverged, {} failed"
    expected = [(1, 10, "10.0", 0, 0), (2, 10, "20.0", 1, 0), (3, 10, "30.0", 1, 1), (2, 2, "100.0", 0, 1)]
    assert len(lines) == 4, "a slow progress prints only the last"
    for line, values in zip(lines, expected):
        assert re.fullmatch(pattern.format(*values), line), line
    assert lines[0].startswith("[ 1/10]  10.0 %")


def test_the_table_has_fixed_types_and_the_machine_dependent_parts_can_be_dropped():
    records = [{"run": 0, "stage": 1, "label": "a", "mode": "fosmc", "status": "ok", "error": None, "rms_e": None,
                "matignon_stable": True, "poles_re": [1.0], "seconds": 0.5}]
    table = sweep.to_table(records, {"study": "x"})
    types_ = {f.name: str(f.type) for f in table.schema}
    assert types_ == {"run": "int64", "stage": "int64", "label": "string", "mode": "string", "status": "string",
                      "error": "string", "rms_e": "double", "matignon_stable": "bool", "poles_re": "list<item: double>",
                      "seconds": "double"}
    assert sweep.read_info(table)[1] == {"study": "x"}
    assert sweep.comparable(table).column_names == [n for n in table.column_names if n != "seconds"]
    assert sweep.comparable(table).schema.metadata is None
    assert sweep.to_table([], {"study": "x"}).num_columns == 0


def test_the_studies_refuse_what_they_cannot_run():
    with pytest.raises(ValueError, match=r"^mode 'pid': choose from \('fosmc', 'fosmc_stc'\)$"):
        sweep.robustness_cases(1, 0, modes=("pid",))
    for bad in (dict(runs=0), dict(tolerance=-0.1), dict(omega_range=(0.2, 0.1)), dict(amplitude_max=-1.0)):
        with pytest.raises(ValueError, match="^robustness: need runs >= 1"):
            sweep.robustness_cases(**{"runs": 1, "seed": 0, **bad})
    assert len(sweep.robustness_cases(1, 0, tolerance=0.0, omega_range=(0.1, 0.1), amplitude_max=0.0)) == 2
    for ranges in ({"alpha": (0.0, 1.0)}, {"alpha": (2.0, 1.0)}, {"delta": (1.0, 2.0)}):
        with pytest.raises(ValueError, match="^gain range "):
            sweep.gains_cases(2, 0, ranges=ranges)
    assert sweep.gains_cases(2, 0, ranges={"alpha": (3.0, 3.0)})[0].inputs["alpha"] == pytest.approx(3.0, rel=1e-15)
    with pytest.raises(ValueError, match="^design 'sobol' is neither 'lhs' nor 'grid'$"):
        sweep.gains_cases(2, 0, design="sobol")
    with pytest.raises(ValueError, match=r"^extra gains \['mu'\]: the study varies"):
        sweep.gains_cases(2, 0, extra=[{"mu": 2.5}])
    with pytest.raises(ValueError, match="^study 'speed' is neither 'robustness' nor 'gains'$"):
        sweep.sweep("speed", 1, 0, serial=True)
    assert sweep.refinement_cases([{"status": "diverged", "label": "drawn", "rms_e": 1.0, "run": 0}], 3, 1, 0) == []


def test_the_grid_has_the_most_levels_that_fit():
    assert len(sweep.grid(63, 6)) == 64, "never fewer than two levels"
    assert len(sweep.grid(728, 6)) == 64 and len(sweep.grid(729, 6)) == 729
    assert sorted(set(sweep.grid(9, 2)[:, 0])) == [0.0, 0.5, 1.0]
    assert sweep._range("0.5:2") == (0.5, 2.0) and sweep._gains("alpha=1,k_2=3.5") == {"alpha": 1.0, "k_2": 3.5}


def test_progress_goes_to_standard_error_as_it_is_when_printed(monkeypatch, tmp_path):
    """Not the standard error of when the module was imported, which pytest (or a caller) may since have closed."""
    path = tmp_path / "err.txt"
    with open(path, "w") as later:
        monkeypatch.setattr(sys, "stderr", later)
        sweep.Progress(1)({"status": "ok"})
    assert path.read_text().startswith("[1/1] 100.0 %")


def test_a_diverging_run_is_recorded_with_the_time_it_diverged():
    """A FOSMC+STC run with the explicit top order (which diverges, tests/test_ssp.py): diverged at the time
    the fmpy runner finds, with no metrics."""
    case = sweep.Case(0, "fosmc_stc", "explicit", {}, {"controller.implicit_top_order": "false"})
    alone = closed_loop.run(closed_loop.Scenario("explicit", ["fosmc_stc"], stop=0.2, overrides=case.overrides))
    for backend in ("native", "fmpy"):
        record = sweep.run_case(case, sweep.make_payload(closed_loop.SSP, backend, 0.2), 1.0)
        assert record["status"] == "diverged" and record["error"] is None, backend
        assert record["diverged_at"] == alone["diverged_at"] < 0.2
        assert all(record[k] is None for k in sweep._metric_names())


def test_both_backends_run_the_payloads_ssp(tmp_path):
    from test_closed_loop import rewritten_ssp
    later = rewritten_ssp(tmp_path, 'startTime="0"', 'startTime="0.5"')
    case = sweep.robustness_cases(1, seed=3)[1]
    native = sweep.run_case(case, sweep.make_payload(later, "native", 0.6), 1.0)
    through_fmpy = sweep.run_case(case, sweep.make_payload(later, "fmpy", 0.6), 1.0)
    from_zero = sweep.run_case(case, sweep.make_payload(closed_loop.SSP, "fmpy", 0.6), 1.0)
    assert native["status"] == through_fmpy["status"] == from_zero["status"] == "ok"
    assert native["max_u_x"] == through_fmpy["max_u_x"] != from_zero["max_u_x"]


def test_the_grid_varies_the_last_gain_fastest_and_ranks_correlate_as_spearman_says():
    assert sweep.grid(9, 2).tolist() == [[0.0, 0.0], [0.0, 0.5], [0.0, 1.0], [0.5, 0.0], [0.5, 0.5], [0.5, 1.0],
                                         [1.0, 0.0], [1.0, 0.5], [1.0, 1.0]]
    assert sweep.rank_correlation(np.array([1.0, 2.0, 3.0, 4.0]), np.array([40.0, 30.0, 20.0, 10.0])) == pytest.approx(-1.0)
    # 1 - 6 sum d^2 / (n (n^2 - 1)) with d = (0, 1, -1, 0): 1 - 12 / 60.
    assert sweep.rank_correlation(np.array([1.0, 2.0, 3.0, 4.0]), np.array([0.1, 0.3, 0.2, 0.4])) == pytest.approx(0.8)


def test_an_axis_without_samples_leaves_the_larger_of_the_two_undefined():
    nan, inf = math.nan, math.inf
    per_axis = {f"{k}_{a}": 1.0 for k in sweep.SUMMARY for a in "xy"}
    per_axis.update(rms_e_x=2.0, rms_e_y=nan, max_e_x=nan, max_e_y=3.0, max_u_x=inf, max_u_y=inf, tv_u_y=4.0, stop=9.0)
    out = sweep.summarize(per_axis)
    assert math.isnan(out["rms_e"]) and math.isnan(out["max_e"]) and out["max_u"] == inf and out["tv_u"] == 4.0
    assert "stop" not in out and out["rms_e_x"] == 2.0


def test_robustness_findings_at_their_boundaries():
    """Three modes: three completed parts (and one diverged, one failed), two completed parts, none."""
    def part(mode, e, u, omega, d_k_xx, amplitude, status="ok"):
        return {"run": 0, "mode": mode, "d_k_xx": d_k_xx, "Omega_z": omega, "E_x_amplitude": amplitude, "status": status,
                "rms_e": e if status == "ok" else None, "max_u": u if status == "ok" else None}
    records = [part("fosmc", 0.05, 10.0, 3.0, 1.0, 2.0), part("fosmc", 0.1, 20.0, 2.0, 3.0, 1.0),
               part("fosmc", 2.1, 40.0, 1.0, 2.0, 3.0), part("fosmc", 0, 0, 0.5, 0.5, 0.5, "diverged"),
               part("fosmc", 0, 0, 0.5, 0.5, 0.5, "error"),
               part("fosmc_stc", 1.0, 1.0, 1.0, 1.0, 1.0), part("fosmc_stc", 2.0, 2.0, 2.0, 2.0, 2.0),
               part("none", 0, 0, 1.0, 1.0, 1.0, "diverged")]
    table = sweep.to_table(records, {"study": "robustness"})
    assert sweep.input_columns(table) == ["d_k_xx", "Omega_z", "E_x_amplitude"]
    found = sweep.robustness_findings(table, {"fosmc": 2.0, "fosmc_stc": 1.0, "none": 1.0})
    f = found["fosmc"]
    assert (f["parts"], f["ok"], f["diverged"], f["failed"]) == (5, 3, 1, 1)
    e, u = [0.05, 0.1, 2.1], [10.0, 20.0, 40.0]
    assert f["rms_e_p5"] == pytest.approx(0.055) and f["rms_e_median"] == 0.1 and f["rms_e_max"] == 2.1
    assert f["rms_e_p95"] == pytest.approx(np.percentile(e, 95)) and f["max_u_p95"] == pytest.approx(38.0)
    assert f["max_u_median"] == 20.0
    assert f["within_10_percent"] == pytest.approx(0.2), "2.1 is within 10 % of 2; 0.05 and 0.1 are not"
    assert f["tracking"] == pytest.approx(0.2), "0.05 tracks, 0.1 does not (below a tenth)"
    # Omega_z falls as the error rises (rho -1); the others correlate by 0.5.
    assert f["strongest_input"] == "Omega_z" and f["strongest_rho"] == pytest.approx(-1.0)
    c = found["fosmc_stc"]
    assert c["strongest_input"] is None and math.isnan(c["strongest_rho"]), "two parts are too few to rank"
    n = found["none"]
    assert (n["parts"], n["ok"], n["tracking"]) == (1, 0, 0.0) and all(math.isnan(n[k]) for k in ("rms_e_median", "max_u_p95"))
    assert sweep.input_columns(sweep.to_table([{"e_x": 1.0, "alpha": 2.0, "omega_z": 0.0, "E_y_phase": 1.0}], {})) == [
        "alpha", "E_y_phase"]


def test_gains_findings_at_their_boundaries():
    def run(i, label, rms_e, rms_u, stable=True, status="ok", stage=0):
        return {"run": i, "stage": stage, "label": label, **dict.fromkeys(sweep.GAIN_NAMES, 1.0 + i), "status": status,
                "rms_e": rms_e if status == "ok" else None, "rms_u": rms_u if status == "ok" else None,
                "matignon_stable": stable, "matignon_margin_deg": 1.0}
    records = [run(0, "drawn", 0.1, 50.0), run(1, "drawn", 2.0, 90.0), run(2, "drawn", 1.0, 100.0),
               run(3, "drawn", 0, 0, status="error"), run(4, "paper", 2.0, 100.0),
               run(5, "alternative", 0, 0, status="diverged")]
    g = sweep.gains_findings(sweep.to_table(records, {}))
    assert (g["failed"], g["tracking"]) == (0.25, 0.0), "an RMS error of exactly a tenth does not track"
    assert math.isnan(g["tracking_if_unstable"]), "no unstable draw"
    # The paper's (2.0, 100): beaten in error by 0.1 and 1.0 (2.0 only ties), in both by 0.1 alone (1.0
    # only ties its effort, 2.0 its error).
    assert g["paper"]["better_error"] == pytest.approx(2 / 3) and g["paper"]["dominated_by"] == 1
    alternative = dict(g["alternative"])
    assert math.isnan(alternative.pop("better_error"))
    assert alternative == {"status": "diverged", "rms_e": None, "rms_u": None, "dominated_by": None}
    none_done = sweep.gains_findings(sweep.to_table([run(0, "drawn", 0, 0, status="diverged"), run(1, "paper", 1.0, 1.0),
                                                     run(2, "alternative", 1.0, 1.0)], {}))
    assert none_done["pareto_size"] == 0 and "best" not in none_done
    assert sweep.pareto_front(np.array([1.0, 1.0, 0.5]), np.array([1.0, 2.0, 3.0])) == [0, 2], "a tie in error is beaten"


def test_refinement_fills_its_box_and_numbers_from_zero():
    low, high = (math.log(v) for v in sweep.DEFAULT_GAIN_RANGES["alpha"])
    half = sweep.REFINE_WIDTH * (high - low) / 2
    middle = {g: math.sqrt(a * b) for g, (a, b) in sweep.DEFAULT_GAIN_RANGES.items()}
    edge = {**middle, "alpha": sweep.DEFAULT_GAIN_RANGES["alpha"][0]}
    records = [{"run": 0, "label": "drawn", "status": "ok", "mode": "fosmc", "rms_e": 1.0, **middle},
               {"run": 1, "label": "drawn", "status": "ok", "mode": "fosmc", "rms_e": 2.0, **edge}]
    cases = sweep.refinement_cases(records, runs=100, best=2, seed=4)
    assert [c.run for c in cases] == list(range(100)) and {c.mode for c in cases} == {"fosmc"}
    around_middle = np.log([c.inputs["alpha"] for c in cases if c.label == "refined around run 0"]) - math.log(middle["alpha"])
    assert -half <= around_middle.min() < -0.95 * half and 0.95 * half < around_middle.max() <= half
    around_edge = np.log([c.inputs["alpha"] for c in cases if c.label == "refined around run 1"]) - low
    assert 0 <= around_edge.min() < 0.05 * half and 0.95 * half < around_edge.max() <= half, "clipped to the range"
    again = sweep.refinement_cases(records, runs=100, best=2, seed=4)
    assert [c.inputs for c in again] == [c.inputs for c in cases]
    assert sweep.refinement_cases(records, runs=100, best=2, seed=5)[0].inputs != cases[0].inputs


def test_draws_repeat_with_their_seed():
    assert np.array_equal(sweep.latin_hypercube(5, 2, 3), sweep.latin_hypercube(5, 2, 3))
    assert not np.array_equal(sweep.latin_hypercube(5, 2, 3), sweep.latin_hypercube(5, 2, 4))
    assert [c.inputs for c in sweep.gains_cases(3, seed=1)] == [c.inputs for c in sweep.gains_cases(3, seed=1)]


def test_a_gain_set_without_modes_has_no_slowest_pole(monkeypatch):
    from cosim import gains
    monkeypatch.setattr(gains, "analyse", lambda *args: gains.Analysis(0.5, [1.0], np.array([-1.0]), True, []))
    r = sweep.with_verdicts({"alpha": 1.0, "beta": 1.0, "gamma": 1.0}, 2.5)
    assert math.isnan(r["slowest_pole_re"]) and math.isnan(r["slowest_pole_im"]) and r["poles_re"] == r["poles_im"] == []


@pytest.mark.parametrize("argv", [
    ["robustness", "--seed", "0", "--out", "x.parquet"],
    ["robustness", "--runs", "1", "--out", "x.parquet"],
    ["robustness", "--runs", "1", "--seed", "0"],
    ["robustness", "--runs", "1", "--seed", "0", "--out", "x.parquet", "--backend", "ssh"],
    ["robustness", "--runs", "1", "--seed", "0", "--out", "x.parquet", "--mode", "pid"],
    ["gains", "--runs", "1", "--seed", "0", "--out", "x.parquet", "--design", "sobol"],
    ["gains", "--runs", "1", "--seed", "0", "--out", "x.parquet", "--mode", "both"],
    ["plot", "x.parquet"],
    [],
], ids=["no runs", "no seed", "no out", "backend", "mode", "design", "gain mode", "plot without out", "no study"])
def test_the_command_line_refuses_what_it_cannot_run(argv, monkeypatch):
    monkeypatch.setattr(sweep, "sweep", Recorder().sweep)
    with pytest.raises(SystemExit) as refused:
        sweep.main(argv)
    assert refused.value.code == 2


def test_the_package_zip_holds_every_module_under_cosim(tmp_path, monkeypatch):
    import zipfile
    monkeypatch.chdir(tmp_path)  # wherever the client runs from
    path = sweep._package_zip()
    try:
        assert path.name == "cosim.zip" and path.parent.name.startswith("gyroscope-sweep-client-")
        modules = sorted(p.name for p in (ROOT / "cosim").glob("*.py"))
        with zipfile.ZipFile(path) as archive:
            assert archive.namelist() == [f"cosim/{m}" for m in modules] and "sweep.py" in modules
            assert archive.read("cosim/sweep.py") == (ROOT / "cosim" / "sweep.py").read_bytes()
    finally:
        import shutil
        shutil.rmtree(path.parent)


def test_progress_prints_every_two_seconds_at_the_rate_since_the_start(monkeypatch, tmp_path):
    clock = iter([100.0, 101.0, 102.5, 104.5, 105.0, 106.0])
    monkeypatch.setattr(sweep.time, "perf_counter", lambda: next(clock))
    path = tmp_path / "p.txt"
    with open(path, "w") as stream:
        progress = sweep.Progress(5, stream)
        for _ in range(5):
            progress({"status": "ok"})
    # Printed at 102.5 (2.5 s after the start), 104.5 (2 s after that) and at the last run, not at 101 or 105.
    assert path.read_text().splitlines() == ["[2/5]  40.0 %, 0.80 runs/s, 0 diverged, 0 failed",
                                             "[3/5]  60.0 %, 0.67 runs/s, 0 diverged, 0 failed",
                                             "[5/5] 100.0 %, 0.83 runs/s, 0 diverged, 0 failed"]


def test_the_tables_metadata_takes_what_json_does_not(tmp_path):
    table = sweep.to_table([{"run": 0}], {"ssp": tmp_path / "loop.ssp"})
    assert sweep.read_info(table)[1] == {"ssp": str(tmp_path / "loop.ssp")}


def test_robustness_draws_cover_their_default_ranges():
    cases = sweep.robustness_cases(300, seed=2)[::2]
    d = np.array([[c.inputs[f"d_{n}"] for n in sweep.PLANT_COEFFICIENTS] for c in cases])
    assert d.min() >= -0.1 and d.max() <= 0.1 and d.min() < -0.099 and d.max() > 0.099
    omega = np.array([c.inputs["Omega_z"] for c in cases])
    assert omega.min() >= 0.05 and omega.max() <= 0.15 and omega.min() < 0.051 and omega.max() > 0.149
    for axis in "xy":
        a = np.array([c.inputs[f"E_{axis}_amplitude"] for c in cases])
        phase = np.array([c.inputs[f"E_{axis}_phase"] for c in cases])
        assert a.max() <= 0.5 and a.max() > 0.49 and phase.min() < 0.05 and phase.max() > 2 * math.pi - 0.05
        assert {c.overrides[f"excitation.E_{axis}_frequency"] for c in cases} == {"1.0"}


def test_a_master_that_says_something_undecodable_is_quoted_with_replacements(tmp_path):
    said = stand_in_payload(tmp_path / "bytes", "#!/bin/sh\nprintf 'bad \\377 byte' >&2\nexit 1\n")
    assert sweep.run_case(sweep.robustness_cases(1, seed=0)[0], said, 1.0)["error"] == "RuntimeError: bad \ufffd byte"


def test_progress_counts_no_refinement_when_none_is_asked_and_a_rate_within_the_first_second(monkeypatch, tmp_path):
    path = tmp_path / "p.txt"
    with open(path, "w") as stream:
        sweep.sweep("gains", 1, seed=0, serial=True, stop=0.001, stream=stream)
    assert path.read_text().splitlines()[-1].startswith("[3/3] 100.0 %"), "one draw, the paper's and the alternative"
    clock = iter([10.0, 10.25])
    monkeypatch.setattr(sweep.time, "perf_counter", lambda: next(clock))
    with open(path, "w") as stream:
        sweep.Progress(1, stream)({"status": "ok"})
    assert path.read_text() == "[1/1] 100.0 %, 4.00 runs/s, 0 diverged, 0 failed\n"


def test_a_record_has_no_value_where_a_metric_does_not_apply_and_its_own_duration():
    case = sweep.robustness_cases(1, seed=0)[0]
    started = time.perf_counter()
    record = sweep.run_case(case, sweep.make_payload(closed_loop.SSP, "native", 0.01), 1.0)
    took = time.perf_counter() - started
    assert record["status"] == "ok" and record["rms_e"] is None and record["rms_e_x"] is None, "no samples after t = 1"
    assert record["max_u"] is not None and 0 < record["seconds"] <= took
