"""cosim/metrics.py on signals whose figures are known in closed form: every verdict of the report comes
from these functions."""
import numpy as np
import pytest

from cosim import metrics


def run_of(t, e_x, u_x, e_y=None, u_y=None):
    zeros = np.zeros_like(t)
    return {"time": t, "e_x": e_x, "u_x": u_x, "e_y": zeros if e_y is None else e_y, "u_y": zeros if u_y is None else u_y}


def test_rms_of_a_sine_over_whole_periods():
    t = np.arange(0, 11 + 1e-9, 1e-3)  # [1, 11] holds 10 whole periods
    m = metrics.compute(run_of(t, 3.0 * np.sin(2 * np.pi * t), np.zeros_like(t)), omega=1.0)
    assert m["rms_e_x"] == pytest.approx(3.0 / np.sqrt(2), rel=1e-3)
    assert m["max_e_x"] == pytest.approx(3.0, rel=1e-5)


def test_total_variation_of_a_triangle_wave():
    amplitude, period = 2.0, 0.5
    t = np.arange(0, 10 + 1e-9, 1e-3)
    phase = (t / period) % 1.0
    triangle = amplitude * (4 * np.abs(phase - 0.5) - 1)  # from +A down to -A and back each period
    m = metrics.compute(run_of(t, np.zeros_like(t), triangle), omega=1.0)
    assert m["tv_u_x"] == pytest.approx(4 * amplitude / period, rel=1e-3)
    assert m["max_u_x"] == pytest.approx(amplitude)


def test_high_frequency_energy_of_two_tones():
    t = np.arange(0, 21 - 1e-3 / 2, 1e-3)  # [1, 21): whole periods of both tones
    low, high = 1.5 * np.sin(2 * np.pi * 1.0 * t), 0.5 * np.sin(2 * np.pi * 20.0 * t)
    m = metrics.compute(run_of(t, np.zeros_like(t), low + high), omega=2 * np.pi * 5.0)
    assert m["hf_u_x"] == pytest.approx(0.5**2 / (1.5**2 + 0.5**2), rel=1e-6)


def test_overshoot_of_a_damped_step_response():
    sigma, omega_d = 1.2, 6.0
    t = np.arange(0, 5, 1e-5)
    e = -np.exp(-sigma * t) * np.cos(omega_d * t)  # starts at -1, first crosses zero at pi / (2 omega_d)
    peak_time = (np.pi - np.arctan(sigma / omega_d)) / omega_d
    peak = -np.exp(-sigma * peak_time) * np.cos(omega_d * peak_time)
    m = metrics.compute(run_of(t, e, np.zeros_like(t)), omega=1.0)
    assert m["overshoot_x"] == pytest.approx(peak, rel=1e-8)
    trough_time = peak_time + np.pi / omega_d
    assert m["undershoot_x"] == pytest.approx(np.exp(-sigma * trough_time) * np.cos(omega_d * trough_time), rel=1e-8)
