"""The figures of merit of a closed-loop run."""

import numpy as np
# scipy's FFT keeps its plans: a sweep's runs all have the same length, and numpy's, the same pocketfft
# without the cache, takes twice as long on them for the same bits.
import scipy.fft

from .closed_loop import SSP, start_values

# The signals `compute` reads: a sweep's native runs record only these.
SIGNALS = ("time", "e_x", "e_y", "u_x", "u_y")


def plant_mode_frequency(ssp_path=SSP):
    """The highest undamped natural frequency of the plant with its start values (the paper's), rad per
    unit of model time."""
    p = start_values(ssp_path, "plant")
    s = p["m"] * p["omega_0"] ** 2
    K = np.array([[p["k_xx"], p["k_xy"]], [p["k_xy"], p["k_yy"]]]) / s
    return float(np.sqrt(np.max(np.linalg.eigvalsh(K))))


def energy_above(signal, step, omega):
    """Fraction of the energy of signal - mean at angular frequencies above omega."""
    x = signal - np.mean(signal)
    spectrum = np.abs(scipy.fft.rfft(x)) ** 2
    frequencies = 2 * np.pi * scipy.fft.rfftfreq(x.size, step)
    total = np.sum(spectrum)
    return float(np.sum(spectrum[frequencies > omega]) / total) if total > 0 else 0.0


def after_first_crossing(e):
    """The part of the error after it first changes sign: where q has first reached q_d."""
    signs = np.sign(e)
    changes = np.nonzero(signs[1:] * signs[0] < 0)[0]
    return e[changes[0] + 1:] if changes.size else e[-1:]


def compute(result, omega=None):
    """Per axis: RMS error over [1, T], max |e| after t = 0.5, overshoot (largest e above zero) and
    undershoot (largest e below zero) after the error first changes sign, max and RMS |u|, total
    variation of u per unit time, and the fraction of u's energy (over [1, T]) above the plant's
    highest mode."""
    t = result["time"]
    step = t[1] - t[0]
    stop = t[-1]
    late = t >= 1.0
    settled = t > 0.5
    omega = plant_mode_frequency() if omega is None else omega
    out = {"stop": float(stop)}
    for axis in ("x", "y"):
        e = result[f"e_{axis}"]
        u = result[f"u_{axis}"]
        out[f"rms_e_{axis}"] = float(np.sqrt(np.mean(e[late] ** 2))) if late.any() else float("nan")
        out[f"max_e_{axis}"] = float(np.max(np.abs(e[settled]))) if settled.any() else float("nan")
        crossed = after_first_crossing(e)
        out[f"overshoot_{axis}"] = float(max(np.max(crossed), 0.0))
        out[f"undershoot_{axis}"] = float(max(-np.min(crossed), 0.0))
        out[f"max_u_{axis}"] = float(np.max(np.abs(u)))
        out[f"rms_u_{axis}"] = float(np.sqrt(np.mean(u ** 2)))
        out[f"tv_u_{axis}"] = float(np.sum(np.abs(np.diff(u))) / stop)
        out[f"hf_u_{axis}"] = energy_above(u[late], step, omega) if late.sum() > 2 else float("nan")
    return out
