"""cosim/report.py on made-up measurements with hand-computed answers: the metrics table, the sweep
placeholders, and every placeholder of docs/REPRODUCTION.template.md, verdicts both ways."""

import copy
import math
import re
import types

import pytest

from cosim import report

PLACEHOLDER = re.compile(r"\$\{(\w+)\}")


def metrics(**values):
    """A run's metrics: every column of the table, 1.0 unless given."""
    m = {key: 1.0 for key, _, _ in report.COLUMNS}
    m.update(completed=True, stop=10.0, seconds=4.0, max_E=0.0)
    m.update(values)
    return m


def axes(key, x, y):
    return {f"{key}_x": x, f"{key}_y": y}


def measured_runs():
    f = metrics(**axes("rms_e", 0.30, 0.40), **axes("max_e", 0.9, 0.8), overshoot_x=0.5, undershoot_x=0.6,
                overshoot_y=0.7, undershoot_y=0.4, **axes("max_u", 100.0, 200.0), **axes("rms_u", 10.0, 20.0),
                **axes("tv_u", 1000.0, 2000.0), **axes("hf_u", 0.2, 0.1), seconds=2.0)
    # Each peak of FOSMC+STC a different fraction of FOSMC's: 0.5, 0.6, 0.7, 0.8.
    c = metrics(**axes("rms_e", 0.31, 0.41), **axes("max_e", 0.8, 0.7), overshoot_x=0.25, undershoot_x=0.36,
                overshoot_y=0.49, undershoot_y=0.32, **axes("max_u", 110.0, 210.0), **axes("rms_u", 11.0, 21.0),
                **axes("tv_u", 400.0, 500.0), **axes("hf_u", 0.01, 0.02), seconds=3.0)
    runs = {name: metrics() for name in report.LABELS}
    runs.update({
        "fosmc_nominal": f, "stc_nominal": c,
        "stc_disturbance": metrics(**axes("rms_e", 0.42, 0.3), max_E=0.5),
        "stc_plus10": metrics(**axes("rms_e", 0.779, 0.2)),  # 1.9 times the nominal: a 90 % mismatch
        "stc_minus10": metrics(**axes("rms_e", 0.39, 0.1)),
        "fosmc_alternative": metrics(**axes("rms_e", 0.03, 0.025)),
        "stc_alternative": metrics(**axes("rms_e", 0.02, 0.018), **axes("max_u", 300.0, 250.0), undershoot_y=0.07),
        "stc_alternative_disturbance": metrics(seconds=7.5),
        # Faster and slower than every other run: the run times quoted leave these two out.
        "stc_jacobi": metrics(**axes("rms_e", 0.5, 0.6), **axes("max_u", 120.0, 230.0), seconds=0.5,
                              **axes("delta_e", 1e-3, 2e-3), **axes("delta_u", 0.5, 0.25)),
        "stc_extrapolated": metrics(**axes("rms_e", 0.33, 0.45059), **axes("max_u", 150.0, 250.0), **axes("tv_u", 600.0, 700.0),
                                    **axes("hf_u", 0.03, 0.04), **axes("delta_e", 3e-4, 1e-4), **axes("delta_u", 0.1, 0.2),
                                    seconds=90.0),
    })
    return runs


def analysis(modes, margin):
    return types.SimpleNamespace(modes=modes, margin_degrees=lambda: margin)


def robustness_found(scale, tag):
    def mode(offset):
        return {"parts": 200 + offset, "diverged": 1 + offset, "failed": 2, "rms_e_p5": scale * 1.01, "rms_e_median": scale * 2.02,
                "rms_e_p95": scale * 3.03, "rms_e_max": scale * 4.04, "max_u_median": 123.456 + offset, "max_u_p95": 234.567,
                "within_10_percent": 0.5612 + 0.1 * offset, "tracking": 0.25 * offset, "strongest_input": f"d_k_yy_{tag}{offset}",
                "strongest_rho": -0.987 + offset}
    return {"command": f"python -m cosim.sweep robustness {tag}", "runs": 400, "wall_seconds": 83.6, "fosmc": mode(0), "fosmc_stc": mode(1)}


def gains_found(best=True):
    found = {"command": "python -m cosim.sweep gains", "runs": 252, "drawn": 200, "refined": 50, "wall_seconds": 120.4,
             "stable": 0.55, "diverged": 0.2, "failed": 0.0, "tracking": 0.05, "tracking_if_stable": 0.0909,
             "tracking_if_unstable": 0.0, "pareto_size": 17,
             "paper": {"rms_e": 3.5678, "rms_u": 431.23, "better_error": 0.555, "dominated_by": 116},
             "alternative": {"rms_e": 0.017512, "rms_u": 430.94, "better_error": 0.11, "dominated_by": 2}}
    if best:
        found["best"] = {"run": 42, "rms_e": 0.0018421, "rms_u": 435.51, "alpha": 0.034512, "beta": 5.7531, "gamma": 4917.3,
                         "K_s": 0.13912, "k_1": 0.29187, "k_2": 26.213, "matignon_margin_deg": 3.2987}
    return found


def sweeps():
    return {"robustness_paper": robustness_found(1.0, "p"), "robustness_alternative": robustness_found(0.01, "a"),
            "gains": gains_found()}


def measurements():
    return {"surface": {"deviation": 0.00792, "peak": 0.8, "horizon": 5.0},
            "fmpy_simulate_ssp": {"stop": 1.0, "seconds": 12.34, **axes("delta_e", 1e-5, 2e-5), **axes("delta_u", 0.1, 0.3),
                                  **axes("late_delta_e", 1e-6, 3e-6), **axes("late_delta_u", 0.01, 0.02),
                                  "first_u_x": 1.23456e8, "our_first_u_x": 55.5},
            "plant_mode_frequency": 18.8496, "sweeps": sweeps()}


def render(monkeypatch, tmp_path, runs, measured=None):
    """reproduction() through a template of every placeholder of the real one, read back as a dict."""
    names = sorted(set(PLACEHOLDER.findall(report.TEMPLATE.read_text())))
    template = tmp_path / "template.md"
    template.write_text("\x1e".join(f"{n}=${{{n}}}" for n in names))
    monkeypatch.setattr(report, "TEMPLATE", template)
    analyses = {"paper": analysis([complex(-0.5, 3.0), complex(-0.06, 2.0)], 2.5),
                "alternative": analysis([complex(-10.0, 0.0), complex(-2.0, -4.0)], 40.0)}
    text = report.reproduction(runs, "TABLE", analyses, {"paper": "PAPER TEXT", "alternative": "ALT TEXT"}, {"alpha": 40.0},
                               {"alpha": 0.05, "beta": 10.0, "gamma": 2000.0}, 1e-4, 10.0, measured or measurements())
    return dict(entry.split("=", 1) for entry in text.split("\x1e"))


EXPECTED = {
    "stop": "10", "step": "0.0001", "table": "TABLE",
    "rms_f": "0.4", "rms_c": "0.41", "tracking_verdict": "**does not hold**",
    "hf_f": "20.00%", "hf_c": "2.00%", "tv_f": "2000", "tv_c": "500", "tv_ratio": "0.250",
    "chattering_verdict": "**holds**", "stc_verdict": "**holds**",
    "peak_change": "0.800", "peaks_verdict": "**holds**", "peak_percent": "20.0",
    "worst_robust": "0.779", "disturbance_effect": "0.01", "mismatch_percent": "90",
    "bounded_verdict": "every run stays bounded", "max_e_f": "0.9", "rms_ca": "0.02", "rms_fa": "0.03",
    "run_seconds_min": "2", "run_seconds_max": "7.5", "omega": "18.8",
    "slow_re": "-0.0600", "slow_im": "2.0000", "slow_period": "3.1", "slow_tau": "17",
    "rms_fx": "0.3", "rms_fy": "0.4",
    "surface_deviation": "0.0079", "surface_peak": "0.8", "surface_percent": "0.99", "surface_horizon": "5",
    "max_u_f": "200", "overshoot_fx": "0.5", "overshoot_cx": "0.25", "undershoot_fy": "0.4", "undershoot_cy": "0.32",
    "e_ratio": "2.4e-03", "rms_plus": "0.779", "rms_minus": "0.39",
    "paper_gains": "PAPER TEXT", "alternative_gains": "ALT TEXT", "margin": "2.50",
    "alt_alpha": "0.05", "alt_beta": "10", "alt_gamma": "2000",
    "slow_alt_decay": "2.00", "slow_decay": "0.060", "max_u_ca": "300", "undershoot_cay": "0.07",
    "alt_damping": "0.45", "alt_frequency": "4.0",
    "rms_j": "0.6", "max_u_j": "230", "max_u_c": "210", "delta_e_j": "0.002", "delta_u_j": "0.5", "jacobi_time_ratio": "0.17",
    "rms_x": "0.451", "max_u_x": "250", "tv_x": "700", "hf_x": "4.00%", "delta_e_x": "0.0003", "delta_u_x": "0.2",
    "rms_change_x": "+9.9",
    "fmpy_stop": "1", "fmpy_seconds": "12.3", "fmpy_delta_e": "2e-05", "fmpy_delta_u": "0.3",
    "fmpy_late_delta_e": "3e-06", "fmpy_late_delta_u": "0.02", "fmpy_first_u": "1.235e+08", "our_first_u": "55.5",
}


def test_every_placeholder_of_the_report_is_the_hand_computed_value(monkeypatch, tmp_path):
    values = render(monkeypatch, tmp_path, measured_runs())
    sweep_keys = {k for k in values if k.startswith("sweep_")}
    assert {k: values[k] for k in values if k not in sweep_keys} == EXPECTED
    expected_sweeps = report.sweep_values(sweeps())
    assert {k: values[k] for k in sweep_keys} == {k: expected_sweeps[k] for k in sweep_keys}


def test_the_verdicts_turn_with_the_measurements(monkeypatch, tmp_path):
    runs = measured_runs()
    for name in ("fosmc_nominal", "stc_nominal"):
        runs[name].update(axes("rms_e", 0.01, 0.049))
    runs["fosmc_nominal"].update(axes("hf_u", 0.04, 0.05))      # FOSMC no longer chatters (0.05 is not above 0.05)
    runs["stc_nominal"].update(tv_u_y=1000.0)                    # TV of STC not below half of FOSMC's
    runs["stc_nominal"].update(undershoot_y=0.4)                 # one peak no lower
    runs["stc_minus10"].update(completed=False)
    values = render(monkeypatch, tmp_path, runs)
    assert values["tracking_verdict"] == "**holds**"
    assert values["chattering_verdict"] == "**does not hold**"
    assert values["stc_verdict"] == "**does not hold**"
    assert values["peaks_verdict"] == "**does not hold**" and values["peak_change"] == "1.000" and values["peak_percent"] == "0.0"
    assert values["bounded_verdict"] == "**some runs diverge**"
    # Each half of the STC verdict alone: the HF energy not below half of FOSMC's.
    runs = measured_runs()
    runs["stc_nominal"].update(hf_u_y=0.1)
    assert render(monkeypatch, tmp_path, runs)["stc_verdict"] == "**does not hold**"
    # Tracking needs both laws below 0.05 on both axes.
    runs = measured_runs()
    runs["stc_nominal"].update(axes("rms_e", 0.01, 0.02))
    runs["fosmc_nominal"].update(axes("rms_e", 0.01, 0.05))
    assert render(monkeypatch, tmp_path, runs)["tracking_verdict"] == "**does not hold**"
    runs["fosmc_nominal"].update(axes("rms_e", 0.01, 0.0499))
    assert render(monkeypatch, tmp_path, runs)["tracking_verdict"] == "**holds**"
    for rms_stc in (0.05, 0.5):
        runs["stc_nominal"].update(axes("rms_e", 0.01, rms_stc))
        assert render(monkeypatch, tmp_path, runs)["tracking_verdict"] == "**does not hold**", rms_stc


def test_the_real_template_is_filled_without_a_placeholder_left(tmp_path):
    analyses = {"paper": analysis([complex(-0.06, 1.0)], 2.5), "alternative": analysis([complex(-2.0, 4.0)], 40.0)}
    text = report.reproduction(measured_runs(), "| run |\n", analyses, {"paper": "P", "alternative": "A"}, {},
                               {"alpha": 0.05, "beta": 10.0, "gamma": 2000.0}, 1e-4, 10.0, measurements())
    assert "$" not in text.replace("$$", "")
    assert "RMS error over [1, 10]: FOSMC 0.4, FOSMC+STC 0.41" in text


def test_sweep_placeholders_are_the_findings_formatted():
    values = report.sweep_values(sweeps())
    assert {k: v for k, v in values.items() if k.startswith("sweep_paper_f_")} == {
        "sweep_paper_f_parts": "200", "sweep_paper_f_diverged": "3", "sweep_paper_f_rms_e_p5": "1.01",
        "sweep_paper_f_rms_e_median": "2.02", "sweep_paper_f_rms_e_p95": "3.03", "sweep_paper_f_rms_e_max": "4.04",
        "sweep_paper_f_max_u_median": "123.5", "sweep_paper_f_max_u_p95": "234.6", "sweep_paper_f_within": "56.1 %",
        "sweep_paper_f_tracking": "0.0 %", "sweep_paper_f_input": "d_k_yy_p0", "sweep_paper_f_rho": "-0.99"}
    assert {k: v for k, v in values.items() if k.startswith("sweep_alternative_c_")} == {
        "sweep_alternative_c_parts": "201", "sweep_alternative_c_diverged": "4", "sweep_alternative_c_rms_e_p5": "0.0101",
        "sweep_alternative_c_rms_e_median": "0.0202", "sweep_alternative_c_rms_e_p95": "0.0303",
        "sweep_alternative_c_rms_e_max": "0.0404", "sweep_alternative_c_max_u_median": "124.5",
        "sweep_alternative_c_max_u_p95": "234.6", "sweep_alternative_c_within": "66.1 %", "sweep_alternative_c_tracking": "25.0 %",
        "sweep_alternative_c_input": "d_k_yy_a1", "sweep_alternative_c_rho": "+0.01"}
    others = {k: v for k, v in values.items() if not re.match(r"sweep_(paper|alternative)_[fc]_", k)}
    assert others == {
        "sweep_paper_command": "python -m cosim.sweep robustness p", "sweep_paper_runs": "400", "sweep_paper_seconds": "84",
        "sweep_alternative_command": "python -m cosim.sweep robustness a", "sweep_alternative_runs": "400",
        "sweep_alternative_seconds": "84",
        "sweep_gains_command": "python -m cosim.sweep gains", "sweep_gains_runs": "252", "sweep_gains_drawn": "200",
        "sweep_gains_refined": "50", "sweep_gains_seconds": "120", "sweep_gains_stable": "55.0 %",
        "sweep_gains_diverged": "20.0 %", "sweep_gains_failed": "0.0 %", "sweep_gains_tracking": "5.0 %",
        "sweep_gains_tracking_stable": "9.1 %", "sweep_gains_tracking_unstable": "0.0 %", "sweep_gains_pareto": "17",
        "sweep_paper_rms": "3.57", "sweep_paper_rms_u": "431.2", "sweep_paper_better": "55.5 %", "sweep_paper_dominated": "116",
        "sweep_alt_rms": "0.0175", "sweep_alt_rms_u": "430.9", "sweep_alt_better": "11.0 %", "sweep_alt_dominated": "2",
        "sweep_best": "alpha = 0.0345, beta = 5.75, gamma = 4917, K_s = 0.139, k_1 = 0.292, k_2 = 26.2 (run 42): "
                      "RMS error 0.00184, RMS u 435.5, Matignon margin +3.30 degrees"}
    found = sweeps()
    found["gains"] = gains_found(best=False)
    assert report.sweep_values(found)["sweep_best"] == "no draw completed"


def test_the_metrics_table_has_a_row_per_run_in_the_reports_order():
    runs = {"stc_nominal": metrics(rms_e_x=0.0123456, hf_u_x=0.000123, max_u_x=12345.678),
            "fosmc_nominal": metrics(completed=False, stop=2.71828)}
    table = report.metrics_table(runs).splitlines()
    assert table[0] == "| run | " + " | ".join(label for _, label, _ in report.COLUMNS) + " |"
    assert table[1] == "|---|" + "---|" * len(report.COLUMNS)
    assert len(table) == 4, "one row per run measured, none for the others"
    assert table[2].startswith("| FOSMC, nominal | no (t = 2.72) | 1 | ")
    cells = table[3].split(" | ")
    assert cells[0] == "| FOSMC+STC, nominal" and cells[1] == "yes" and cells[2] == "0.0123"
    assert cells[10] == "1.235e+04" and cells[16] == "1.23e-04" and cells[17] == "1.00e+00 |"
    assert report.metrics_table(runs).endswith(" |\n")


def test_helpers():
    assert report._ratio(1.0, 4.0) == 0.25 and report._ratio(1.0, 0.0) == math.inf
    assert report._both({"a_x": 1.0, "a_y": 2.0}, "a") == 2.0 and report._both({"a_x": 3.0, "a_y": -2.0}, "a") == 3.0
    assert report._percent(0.1234) == "12.3 %" and report._percent(1.0) == "100.0 %"


def test_the_figures_are_written(tmp_path):
    import numpy as np
    t = np.linspace(0.0, 10.0, 1001)
    trace = {"time": t, **{c: np.sin(t) for c in ("x", "y", "x_d", "y_d", "v_x", "v_y", "e_x", "e_y", "u_x", "u_y", "s_x", "s_y")}}
    traces = {name: copy.deepcopy(trace) for name in report.LABELS}
    report.figures(traces, tmp_path)
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs and all((tmp_path / p).stat().st_size > 10_000 for p in pngs), pngs
    assert "fig_jacobi.png" in pngs
