"""Figures, the metrics table and docs/REPRODUCTION.md from the measured runs."""

import pathlib
import string

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLUMNS = [
    ("completed", "ran to T", "{}"),
    ("rms_e_x", "RMS e_x [1,T]", "{:.3g}"),
    ("rms_e_y", "RMS e_y [1,T]", "{:.3g}"),
    ("max_e_x", "max abs e_x t>0.5", "{:.3g}"),
    ("max_e_y", "max abs e_y t>0.5", "{:.3g}"),
    ("overshoot_x", "overshoot x", "{:.3g}"),
    ("undershoot_x", "undershoot x", "{:.3g}"),
    ("overshoot_y", "overshoot y", "{:.3g}"),
    ("undershoot_y", "undershoot y", "{:.3g}"),
    ("max_u_x", "max abs u_x", "{:.4g}"),
    ("max_u_y", "max abs u_y", "{:.4g}"),
    ("rms_u_x", "RMS u_x", "{:.4g}"),
    ("rms_u_y", "RMS u_y", "{:.4g}"),
    ("tv_u_x", "TV(u_x)/T", "{:.4g}"),
    ("tv_u_y", "TV(u_y)/T", "{:.4g}"),
    ("hf_u_x", "HF energy u_x", "{:.2e}"),
    ("hf_u_y", "HF energy u_y", "{:.2e}"),
]

LABELS = {
    "fosmc_nominal": "FOSMC, nominal",
    "stc_nominal": "FOSMC+STC, nominal",
    "fosmc_disturbance": "FOSMC, E = 0.5 [sin t, cos t]",
    "stc_disturbance": "FOSMC+STC, E = 0.5 [sin t, cos t]",
    "fosmc_plus10": "FOSMC, plant k, d +10 %",
    "stc_plus10": "FOSMC+STC, plant k, d +10 %",
    "fosmc_minus10": "FOSMC, plant k, d -10 %",
    "stc_minus10": "FOSMC+STC, plant k, d -10 %",
    "fosmc_alternative": "FOSMC, alternative gains",
    "stc_alternative": "FOSMC+STC, alternative gains",
    "fosmc_alternative_disturbance": "FOSMC, alternative gains, E",
    "stc_alternative_disturbance": "FOSMC+STC, alternative gains, E",
    "stc_jacobi": "FOSMC+STC, Jacobi master",
    "stc_extrapolated": "FOSMC+STC, master extrapolates u linearly",
}


def metrics_table(results):
    names = [n for n in LABELS if n in results]
    header = "| run | " + " | ".join(label for _, label, _ in COLUMNS) + " |"
    rule = "|---|" + "---|" * len(COLUMNS)
    rows = [header, rule]
    for name in names:
        m = results[name]
        cells = []
        for key, _, fmt in COLUMNS:
            value = m[key]
            cells.append("yes" if value is True else (f"no (t = {m['stop']:.3g})" if value is False else fmt.format(value)))
        rows.append(f"| {LABELS[name]} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"




def _pair(traces, names, columns, ylabels, path, title, reference=None):  # pragma: no mutate block (a figure: judged by eye; the tests check it is written)
    fig, axes = plt.subplots(len(columns), 1, figsize=(9, 3.2 * len(columns)), sharex=True)
    for ax, column, ylabel in zip(axes, columns, ylabels):
        if reference is not None:
            t = traces[names[0]]["time"]
            ax.plot(t, reference(t, column), "k--", lw=1.2, label="desired")
        for name in names:
            tr = traces[name]
            ax.plot(tr["time"], tr[column], lw=0.9, label=LABELS[name])
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[0].set_title(title)
    axes[-1].set_xlabel("model time t (units of 1/omega_0)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figures(traces, folder):  # pragma: no mutate block (a figure: judged by eye; the tests check it is written)
    modes = ["fosmc_nominal", "stc_nominal"]

    def desired(t, column):
        tr = traces["fosmc_nominal"]
        return tr["x_d"] if column == "x" else tr["y_d"]

    def desired_v(t, column):
        return np.gradient(desired(t, "x" if column == "v_x" else "y"), t)

    _pair(traces, modes, ["x", "y"], ["x", "y"], folder / "fig2_positions.png",
          "Fig. 2: position tracking, paper's parameters", desired)
    _pair(traces, modes, ["e_x", "e_y"], ["e_x", "e_y"], folder / "fig3_errors.png",
          "Fig. 3: tracking errors, paper's parameters")
    _pair(traces, modes, ["v_x", "v_y"], ["v_x", "v_y"], folder / "fig5_velocities.png",
          "Fig. 5: velocities, paper's parameters", desired_v)
    _pair(traces, modes, ["u_x", "u_y"], ["u_x", "u_y"], folder / "fig_control.png",
          "Control inputs, paper's parameters")
    _pair(traces, modes, ["s_x", "s_y"], ["s_x", "s_y"], folder / "fig_sliding.png",
          "Sliding variables, paper's parameters")
    robust = ["stc_nominal", "stc_disturbance", "stc_plus10", "stc_minus10"]
    _pair(traces, robust, ["e_x", "e_y"], ["e_x", "e_y"], folder / "fig_robustness.png",
          "FOSMC+STC under disturbance and plant mismatch")
    alternative = ["fosmc_alternative", "stc_alternative"]
    _pair(traces, alternative, ["x", "y"], ["x", "y"], folder / "fig2_alternative_positions.png",
          "Fig. 2 with the alternative gains", desired)
    _pair(traces, alternative + ["stc_alternative_disturbance"], ["e_x", "e_y"], ["e_x", "e_y"],
          folder / "fig3_alternative_errors.png", "Fig. 3 with the alternative gains")
    _pair(traces, alternative, ["u_x", "u_y"], ["u_x", "u_y"], folder / "fig_alternative_control.png",
          "Control inputs with the alternative gains")
    if "stc_jacobi" in traces:
        jacobi, seidel = traces["stc_jacobi"], traces["stc_nominal"]
        n = min(len(jacobi["time"]), len(seidel["time"]))
        fig, ax = plt.subplots(figsize=(9, 3.2))
        for column in ("u_x", "e_x"):
            difference = np.abs(jacobi[column][:n] - seidel[column][:n])
            ax.semilogy(jacobi["time"][1:n], np.maximum(difference[1:], 1e-16), lw=0.9, label=f"|{column} Jacobi - {column} Gauss-Seidel|")
        ax.set_xlabel("model time t")
        ax.set_title("What a Jacobi master (u delayed by one step) changes, FOSMC+STC")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(folder / "fig_jacobi.png", dpi=110)
        plt.close(fig)


def _ratio(a, b):
    return a / b if b else float("inf")


def _both(m, key):
    return max(m[f"{key}_x"], m[f"{key}_y"])


TEMPLATE = pathlib.Path(__file__).resolve().parent.parent / "docs" / "REPRODUCTION.template.md"


def _percent(x):
    return f"{100 * x:.1f} %"


def sweep_values(sweeps):
    """The template's sweep placeholders from the main job's sweep findings (cosim.sweep)."""
    values = {}
    for name in ("robustness_paper", "robustness_alternative"):
        found = sweeps[name]
        tag = name.split("_", 1)[1]
        values[f"sweep_{tag}_command"] = found["command"]
        values[f"sweep_{tag}_runs"] = str(found["runs"])
        values[f"sweep_{tag}_seconds"] = f"{found['wall_seconds']:.0f}"
        for mode, short in (("fosmc", "f"), ("fosmc_stc", "c")):
            m = found[mode]
            prefix = f"sweep_{tag}_{short}"
            values[f"{prefix}_parts"] = str(m["parts"])
            values[f"{prefix}_diverged"] = str(m["diverged"] + m["failed"])
            for key in ("rms_e_p5", "rms_e_median", "rms_e_p95", "rms_e_max"):
                values[f"{prefix}_{key}"] = f"{m[key]:.3g}"
            values[f"{prefix}_max_u_median"] = f"{m['max_u_median']:.4g}"
            values[f"{prefix}_max_u_p95"] = f"{m['max_u_p95']:.4g}"
            values[f"{prefix}_within"] = _percent(m["within_10_percent"])
            values[f"{prefix}_tracking"] = _percent(m["tracking"])
            values[f"{prefix}_input"] = m["strongest_input"]
            values[f"{prefix}_rho"] = f"{m['strongest_rho']:+.2f}"
    g = sweeps["gains"]
    values.update({
        "sweep_gains_command": g["command"], "sweep_gains_runs": str(g["runs"]), "sweep_gains_drawn": str(g["drawn"]),
        "sweep_gains_refined": str(g["refined"]), "sweep_gains_seconds": f"{g['wall_seconds']:.0f}",
        "sweep_gains_stable": _percent(g["stable"]), "sweep_gains_diverged": _percent(g["diverged"]),
        "sweep_gains_failed": _percent(g["failed"]), "sweep_gains_tracking": _percent(g["tracking"]),
        "sweep_gains_tracking_stable": _percent(g["tracking_if_stable"]),
        "sweep_gains_tracking_unstable": _percent(g["tracking_if_unstable"]),
        "sweep_gains_pareto": str(g["pareto_size"]),
        "sweep_paper_rms": f"{g['paper']['rms_e']:.3g}", "sweep_paper_rms_u": f"{g['paper']['rms_u']:.4g}",
        "sweep_paper_better": _percent(g["paper"]["better_error"]), "sweep_paper_dominated": str(g["paper"]["dominated_by"]),
        "sweep_alt_rms": f"{g['alternative']['rms_e']:.3g}", "sweep_alt_rms_u": f"{g['alternative']['rms_u']:.4g}",
        "sweep_alt_better": _percent(g["alternative"]["better_error"]),
        "sweep_alt_dominated": str(g["alternative"]["dominated_by"]),
    })
    best = g.get("best")
    values["sweep_best"] = ("no draw completed" if best is None else
                            "alpha = {alpha:.3g}, beta = {beta:.3g}, gamma = {gamma:.4g}, K_s = {K_s:.3g}, k_1 = {k_1:.3g}, "
                            "k_2 = {k_2:.3g} (run {run}): RMS error {rms_e:.3g}, RMS u {rms_u:.4g}, Matignon margin "
                            "{matignon_margin_deg:+.2f} degrees".format(**best))
    return values


def reproduction(results, table, analyses, gain_texts, paper, alternative, step, stop, measured):
    """docs/REPRODUCTION.md: the template filled with what this run measured."""
    f, c = results["fosmc_nominal"], results["stc_nominal"]
    fa, ca = results["fosmc_alternative"], results["stc_alternative"]
    tracking_ok = _both(c, "rms_e") < 0.05 and _both(f, "rms_e") < 0.05
    hf_f, hf_c = _both(f, "hf_u"), _both(c, "hf_u")
    tv_f, tv_c = _both(f, "tv_u"), _both(c, "tv_u")
    chattering_f = hf_f > 0.05
    stc_removes = tv_c < 0.5 * tv_f and hf_c < 0.5 * hf_f
    lower_peaks = all(c[f"{k}_{a}"] < f[f"{k}_{a}"] for k in ("overshoot", "undershoot") for a in ("x", "y"))
    peak_change = max(_ratio(c[f"{k}_{a}"], f[f"{k}_{a}"]) for k in ("overshoot", "undershoot") for a in ("x", "y"))
    robust_runs = ("stc_disturbance", "stc_plus10", "stc_minus10")
    worst_robust = max(_both(results[n], "rms_e") for n in robust_runs)
    disturbance_effect = abs(_both(results["stc_disturbance"], "rms_e") - _both(c, "rms_e"))
    mismatch_effect = max(abs(_both(results[n], "rms_e") / _both(c, "rms_e") - 1) for n in ("stc_plus10", "stc_minus10"))
    all_bounded = all(m["completed"] for m in results.values())
    jacobi = results["stc_jacobi"]
    extrapolated = results["stc_extrapolated"]
    slow = max(analyses["paper"].modes, key=lambda m: m.real)
    slow_alt = max(analyses["alternative"].modes, key=lambda m: m.real)
    surface, fmpy_ssp = measured["surface"], measured["fmpy_simulate_ssp"]
    seconds = [m["seconds"] for n, m in results.items() if n not in ("stc_jacobi", "stc_extrapolated")]

    def verdict(holds):
        return "**holds**" if holds else "**does not hold**"

    values = {
        "stop": f"{stop:g}", "step": f"{step:g}", "table": table,
        "rms_f": f"{_both(f, 'rms_e'):.3g}", "rms_c": f"{_both(c, 'rms_e'):.3g}",
        "tracking_verdict": verdict(tracking_ok),
        "hf_f": f"{hf_f:.2%}", "hf_c": f"{hf_c:.2%}", "tv_f": f"{tv_f:.4g}", "tv_c": f"{tv_c:.4g}",
        "tv_ratio": f"{_ratio(tv_c, tv_f):.3f}", "chattering_verdict": verdict(chattering_f),
        "stc_verdict": verdict(stc_removes), "peak_change": f"{peak_change:.3f}",
        "peaks_verdict": verdict(lower_peaks), "peak_percent": f"{100 * (1 - peak_change):.1f}",
        "worst_robust": f"{worst_robust:.3g}", "disturbance_effect": f"{disturbance_effect:.2g}",
        "mismatch_percent": f"{100 * mismatch_effect:.0f}",
        "bounded_verdict": "every run stays bounded" if all_bounded else "**some runs diverge**",
        "max_e_f": f"{_both(f, 'max_e'):.2g}", "rms_ca": f"{_both(ca, 'rms_e'):.3g}", "rms_fa": f"{_both(fa, 'rms_e'):.3g}",
        "run_seconds_min": f"{min(seconds):.2g}", "run_seconds_max": f"{max(seconds):.2g}",
        "omega": f"{measured['plant_mode_frequency']:.1f}",
        "slow_re": f"{slow.real:.4f}", "slow_im": f"{abs(slow.imag):.4f}",
        "slow_period": f"{2 * 3.141592653589793 / abs(slow.imag):.1f}", "slow_tau": f"{-1 / slow.real:.0f}",
        "rms_fx": f"{f['rms_e_x']:.2g}", "rms_fy": f"{f['rms_e_y']:.2g}",
        "surface_deviation": f"{surface['deviation']:.2g}", "surface_peak": f"{surface['peak']:.3g}",
        "surface_percent": f"{100 * surface['deviation'] / surface['peak']:.2g}", "surface_horizon": f"{surface['horizon']:g}",
        "max_u_f": f"{_both(f, 'max_u'):.4g}",
        "overshoot_fx": f"{f['overshoot_x']:.3g}", "overshoot_cx": f"{c['overshoot_x']:.3g}",
        "undershoot_fy": f"{f['undershoot_y']:.3g}", "undershoot_cy": f"{c['undershoot_y']:.3g}",
        "e_ratio": f"{results['stc_disturbance']['max_E'] / _both(c, 'max_u'):.1e}",
        "rms_plus": f"{_both(results['stc_plus10'], 'rms_e'):.3g}", "rms_minus": f"{_both(results['stc_minus10'], 'rms_e'):.3g}",
        "paper_gains": gain_texts["paper"], "alternative_gains": gain_texts["alternative"],
        "margin": f"{analyses['paper'].margin_degrees():.2f}",
        "alt_alpha": f"{alternative['alpha']:g}", "alt_beta": f"{alternative['beta']:g}", "alt_gamma": f"{alternative['gamma']:g}",
        "slow_alt_decay": f"{-slow_alt.real:.2f}", "slow_decay": f"{-slow.real:.3f}",
        "max_u_ca": f"{_both(ca, 'max_u'):.4g}", "undershoot_cay": f"{ca['undershoot_y']:.3g}",
        "alt_damping": f"{-slow_alt.real / abs(slow_alt):.2f}", "alt_frequency": f"{abs(slow_alt.imag):.1f}",
        "rms_j": f"{_both(jacobi, 'rms_e'):.3g}", "max_u_j": f"{_both(jacobi, 'max_u'):.4g}", "max_u_c": f"{_both(c, 'max_u'):.4g}",
        "delta_e_j": f"{max(jacobi['delta_e_x'], jacobi['delta_e_y']):.2g}", "delta_u_j": f"{max(jacobi['delta_u_x'], jacobi['delta_u_y']):.3g}",
        "jacobi_time_ratio": f"{jacobi['seconds'] / c['seconds']:.2f}",
        "rms_x": f"{_both(extrapolated, 'rms_e'):.3g}", "max_u_x": f"{_both(extrapolated, 'max_u'):.4g}",
        "tv_x": f"{_both(extrapolated, 'tv_u'):.4g}", "hf_x": f"{_both(extrapolated, 'hf_u'):.2%}",
        "delta_e_x": f"{max(extrapolated['delta_e_x'], extrapolated['delta_e_y']):.2g}",
        "delta_u_x": f"{max(extrapolated['delta_u_x'], extrapolated['delta_u_y']):.3g}",
        "rms_change_x": f"{100 * (_both(extrapolated, 'rms_e') / _both(c, 'rms_e') - 1):+.2g}",
        "fmpy_stop": f"{fmpy_ssp['stop']:g}", "fmpy_seconds": f"{fmpy_ssp['seconds']:.1f}",
        "fmpy_delta_e": f"{max(fmpy_ssp['delta_e_x'], fmpy_ssp['delta_e_y']):.2g}",
        "fmpy_delta_u": f"{max(fmpy_ssp['delta_u_x'], fmpy_ssp['delta_u_y']):.3g}",
        "fmpy_late_delta_e": f"{max(fmpy_ssp['late_delta_e_x'], fmpy_ssp['late_delta_e_y']):.2g}",
        "fmpy_late_delta_u": f"{max(fmpy_ssp['late_delta_u_x'], fmpy_ssp['late_delta_u_y']):.3g}",
        "fmpy_first_u": f"{fmpy_ssp['first_u_x']:.4g}", "our_first_u": f"{fmpy_ssp['our_first_u_x']:.4g}",
        **sweep_values(measured["sweeps"]),
    }
    return string.Template(TEMPLATE.read_text()).substitute(values)
