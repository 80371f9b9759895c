"""cosim/main.py, the main job, piece by piece on short runs (the mutation runs use these), and once whole
at a small scale: every run the report names, each run's metrics and CSV, the surface check, the
comparison with fmpy's own SSP master, and the sweeps the report cites."""

import argparse
import json
import time

import numpy as np
import pytest

from conftest import ROOT
from cosim import closed_loop, main, metrics, report, surface_reference, sweep
from cosim.closed_loop import Scenario


def test_the_runs_are_those_the_report_names():
    runs = main.scenarios(5e-4, 2.0)
    assert sorted(r.name for r in runs) == sorted(report.LABELS)
    by_name = {r.name: r for r in runs}
    assert by_name["fosmc_nominal"].parameter_sets == ["fosmc"]
    assert by_name["stc_alternative_disturbance"].parameter_sets == ["fosmc_stc", "alternative_gains", "disturbance"]
    assert by_name["fosmc_minus10"].parameter_sets == ["fosmc", "plant_minus10"]
    assert by_name["stc_jacobi"].parameter_sets == by_name["stc_extrapolated"].parameter_sets == ["fosmc_stc"]
    assert [r.name for r in runs if r.jacobi] == ["stc_jacobi"]
    assert [r.name for r in runs if r.extrapolate] == ["stc_extrapolated"]
    assert {(r.step, r.stop, r.clock, r.announce_stop) for r in runs} == {(5e-4, 2.0, "grid", True)}
    assert all(r.overrides == {} for r in runs)


def test_one_run_writes_its_trace_and_measures_it(tmp_path):
    scenario = Scenario("stc_disturbance", ["fosmc_stc", "disturbance"], 1e-3, 1.1)
    started = time.perf_counter()
    name, m = main.run_one(scenario, tmp_path, 100.0)
    took = time.perf_counter() - started
    assert name == "stc_disturbance"
    trace = main.load(tmp_path, name)
    result = closed_loop.run(scenario)
    assert list(trace) == closed_loop.columns_of(result)
    for column in trace:
        assert np.array_equal(trace[column], result[column]), column
    expected = metrics.compute(result, 100.0)
    assert {k: m[k] for k in expected} == pytest.approx(expected, rel=0, abs=0, nan_ok=True)
    assert expected["hf_u_x"] != metrics.compute(result)["hf_u_x"], "the cutoff given is the one used"
    assert m["completed"] is True and 0 < m["seconds"] <= took
    assert m["max_E"] == max(np.max(np.abs(result["E_x"])), np.max(np.abs(result["E_y"]))) and m["max_E"] > 0.05


def test_a_run_that_diverges_or_ends_early_is_not_completed(tmp_path):
    diverging = Scenario("explicit", ["fosmc_stc"], stop=0.1, overrides={"controller.implicit_top_order": "false"})
    _, m = main.run_one(diverging, tmp_path, 1.0)
    assert m["completed"] is False and m["stop"] < 0.1
    # Diverging at the very last point is diverging too.
    diverging.stop = closed_loop.run(diverging)["diverged_at"]
    _, m = main.run_one(diverging, tmp_path, 1.0)
    assert m["completed"] is False and main.load(tmp_path, "explicit")["time"][-1] == diverging.stop
    _, m = main.run_one(Scenario("short", ["fosmc"], stop=0.001), tmp_path, 1.0)
    assert m["completed"] is True and m["max_E"] == 0.0


def test_the_surface_check_measures_the_largest_gap_to_the_reference():
    g = {"alpha": 40.0, "beta": 50.0, "gamma": 60.0, "K_s": 10.0, "mu": 2.5, "exponent_r": 6.0, "exponent_m": 5.0}
    e0, w0 = 0.3, -0.2
    t, e = surface_reference.solve(e0, w0, 40.0, 50.0, 60.0, 10.0, 2.5, 1.2, 0.5, 1e-3)
    # A trace sampled twice as finely, linear between the reference's points: interpolation gives them back.
    fine = np.linspace(0.0, 0.5, 1001)
    # s_x is w0 at the start only: the reference starts from the first sample's surface value.
    trace = {"time": fine, "e_x": np.interp(fine, t, e), "s_x": np.concatenate([[w0], np.full(fine.size - 1, 5.0)])}
    found = main.surface_check(trace, g, 0.5)
    assert found["horizon"] == 0.5 and found["deviation"] < 1e-15 and found["peak"] == np.max(np.abs(e))
    trace["e_x"] = trace["e_x"] + np.where(fine > 0.25, 0.01, 0.0)
    assert main.surface_check(trace, g, 0.5)["deviation"] == pytest.approx(0.01, rel=1e-9)
    shorter = main.surface_check(trace, g, 0.2)
    assert shorter["horizon"] == 0.2 and shorter["deviation"] < 1e-15
    trace["e_x"][0] += 1.0  # the reference starts from the trace's first error
    assert main.surface_check(trace, g, 0.2)["deviation"] > 0.01


def test_the_comparison_with_fmpys_ssp_master_aligns_its_rows_one_step_later():
    """simulate_ssp's row k holds the outputs at t_(k+1): a Gauss-Seidel trace built from its rows, one
    row later (and one row longer than needed), differs by nothing, and by exactly what is added to a row;
    rows from stop / 2 on (that instant included) are the late ones."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv
    stop, step = 0.01, 1e-4
    theirs = simulate_ssp(str(closed_loop.SSP), stop_time=stop, step_size=step,
                          parameter_set=read_ssv(str(closed_loop.SSP), resource="resources/paper.ssv"))
    n = theirs.size
    seidel = {"time": np.arange(n + 2) * step}
    seidel["time"][50] = stop / 2
    for column in ("e_x", "e_y", "u_x", "u_y"):
        seidel[column] = np.concatenate([[123.0], theirs[f"controller.{column}"], [999.0]])
    started = time.perf_counter()
    found = main.fmpy_simulate_ssp(closed_loop.SSP, stop, step, seidel)
    assert 0 < found["seconds"] <= time.perf_counter() - started
    assert found["stop"] == stop and found["step"] == step and found["rows"] == n == 101, "fmpy's 100 steps of 1e-4 sum to below 0.01: a 101st"
    assert all(found[f"{kind}_{c}"] == 0.0 for kind in ("delta", "late_delta") for c in ("e_x", "e_y", "u_x", "u_y"))
    assert found["first_u_x"] == theirs["controller.u_x"][0] == found["our_first_u_x"]
    for column, row, change in (("u_y", 10, 2.0), ("e_y", 40, 0.125), ("u_x", 50, 0.25), ("e_x", n, -0.5)):
        seidel[column] = seidel[column].copy()
        seidel[column][row] += change
    found = main.fmpy_simulate_ssp(closed_loop.SSP, stop, step, seidel)
    assert (found["delta_u_y"], found["late_delta_u_y"]) == (2.0, 0.0), "t = 0.001 is early"
    assert (found["delta_e_y"], found["late_delta_e_y"]) == (0.125, 0.0), "t = 0.004 is early"
    assert (found["delta_u_x"], found["late_delta_u_x"]) == (0.25, 0.25), "t = stop / 2 is late"
    assert (found["delta_e_x"], found["late_delta_e_x"]) == (0.5, 0.5), "the last row is compared"
    exact = {k: v[: n + 1] for k, v in seidel.items()}
    assert main.fmpy_simulate_ssp(closed_loop.SSP, stop, step, exact)["delta_e_x"] == 0.5, "as long as fmpy's: the last row too"
    # A trace shorter than fmpy's (a run that diverged) is compared over its length.
    cut = {k: v[: 3 * n // 4] for k, v in seidel.items()}
    found = main.fmpy_simulate_ssp(closed_loop.SSP, stop, step, cut)
    assert (found["delta_u_y"], found["delta_e_x"], found["late_delta_e_x"]) == (2.0, 0.0, 0.0)
    early_stop = main.fmpy_simulate_ssp(closed_loop.SSP, stop, step, {k: v[:20] for k, v in seidel.items()})
    assert early_stop["delta_u_y"] == 2.0 and np.isnan(early_stop["late_delta_u_y"])


def test_fmpys_ssp_master_is_told_the_step_the_controller_samples_at():
    """At a step other than the SSP's, fmpy's master (which adds the step to the time) leaves the
    controller's sample grid by t = 0.5 unless the controller's sample period is the step."""
    seidel = closed_loop.run(Scenario("coarse", step=1e-3, stop=0.5))
    found = main.fmpy_simulate_ssp(closed_loop.SSP, 0.5, 1e-3, seidel)
    assert found["rows"] == 500 and np.isfinite(found["late_delta_e_x"])


def test_the_sweeps_the_report_cites_run_by_their_commands(tmp_path, monkeypatch, capsys):
    """Each sweep by its command; here run serially instead of on a cluster of --jobs workers (the slow
    end-to-end test below runs them on clusters)."""
    commands, real_main = [], sweep.main

    def serially(argv):
        commands.append(list(argv))
        at = argv.index("--workers")
        return real_main(argv[:at] + ["--serial"] + argv[at + 2:])

    monkeypatch.setattr(sweep, "main", serially)
    drawn = []
    monkeypatch.setattr(sweep, "plot", lambda table, folder, prefix: drawn.append((folder, prefix)) or [])
    # The commands recorded name the files relative to the checkout.
    monkeypatch.setattr(main, "ROOT", tmp_path)
    args = argparse.Namespace(out=tmp_path / "results", docs=tmp_path / "docs", jobs=3, sweep_parts=2, sweep_gains=4)
    results = {name: {"rms_e_x": 3.0, "rms_e_y": 3.5} for name in ("fosmc_nominal", "stc_nominal")}
    results.update({name: {"rms_e_x": 0.02, "rms_e_y": 0.01} for name in ("fosmc_alternative", "stc_alternative")})
    found = main.run_sweeps(args, results, 1.05)
    assert set(found) == {"robustness_paper", "robustness_alternative", "gains"}
    for name, runs in (("robustness_paper", 4), ("robustness_alternative", 4), ("gains", 7)):
        table, info = sweep.read(tmp_path / "results" / "sweeps" / f"{name}.parquet")
        assert found[name]["runs"] == table.num_rows == runs and found[name]["wall_seconds"] == info["wall_seconds"]
        assert found[name]["command"].startswith("python -m cosim.sweep ") and str(tmp_path) not in found[name]["command"]
        assert found[name]["command"].endswith(f" --plots docs/figures --out results/sweeps/{name}.parquet")
        assert "--seed 1 --serial --stop 1.05" in found[name]["command"] and info["stop"] == 1.05
    figures, parquet = str(tmp_path / "docs" / "figures"), str(tmp_path / "results" / "sweeps")
    common = ["--seed", "1", "--workers", "3", "--stop", "1.05", "--plots", figures]
    assert commands == [["robustness", "--runs", "2", *common, "--out", f"{parquet}/robustness_paper.parquet"],
                        ["robustness", "--runs", "2", "--parameter-set", "alternative_gains", *common,
                         "--out", f"{parquet}/robustness_alternative.parquet"],
                        ["gains", "--runs", "4", "--refine", "5", "--refine-runs", "1", *common,
                         "--out", f"{parquet}/gains.parquet"]]
    assert "--parameter-set alternative_gains" in found["robustness_alternative"]["command"]
    assert "--refine 5 --refine-runs 1" in found["gains"]["command"] and found["gains"]["refined"] == 1
    paper, _ = sweep.read(tmp_path / "results" / "sweeps" / "robustness_paper.parquet")
    assert found["robustness_paper"] == {**sweep.robustness_findings(paper, {"fosmc": 3.5, "fosmc_stc": 3.5}),
                                         **{k: found["robustness_paper"][k] for k in ("command", "wall_seconds", "runs")}}
    alternative, _ = sweep.read(tmp_path / "results" / "sweeps" / "robustness_alternative.parquet")
    assert found["robustness_alternative"]["fosmc"] == sweep.robustness_findings(alternative, {"fosmc": 0.02, "fosmc_stc": 0.02})["fosmc"]
    printed = [line for line in capsys.readouterr().out.splitlines() if line.startswith("sweep: ")]
    assert printed == ["sweep: python -m cosim.sweep " + " ".join(c) for c in commands]
    assert drawn == [(tmp_path / "docs" / "figures", name) for name in ("robustness_paper", "robustness_alternative", "gains")]


@pytest.mark.slow
def test_the_main_job_writes_every_result_and_the_report(tmp_path):
    out, docs = tmp_path / "results", tmp_path / "docs"
    assert main.main(["--stop", "1.05", "--step", "1e-3", "--out", str(out), "--docs", str(docs), "--jobs", "2",
                      "--sweep-parts", "1", "--sweep-gains", "4"]) == 0
    measured = json.loads((out / "metrics.json").read_text())
    assert sorted(measured) == sorted(report.LABELS)
    assert all(m["completed"] for m in measured.values())
    for name in report.LABELS:
        trace = main.load(out, name)
        assert trace["time"][-1] == pytest.approx(1.05) and len(trace["time"]) == 1051
    assert measured["stc_jacobi"]["delta_u_x"] > 0 and measured["stc_extrapolated"]["delta_e_x"] > 0
    checks = json.loads((out / "checks.json").read_text())
    assert checks["surface"]["horizon"] == 1.05 and checks["fmpy_simulate_ssp"]["stop"] == 1.0
    text = (docs / "REPRODUCTION.md").read_text()
    assert "T = 1.05" in text and "h = 0.001" in text and "${" not in text
    assert (out / "metrics.md").read_text() == report.metrics_table(measured)
    assert (docs / "figures" / "fig_jacobi.png").exists()
