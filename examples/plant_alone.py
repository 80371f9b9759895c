"""Simulate the gyroscope plant alone under an input of your own: a step force along x, held, with the
paper's angular rate. Time and positions are nondimensional (one time unit = 1 ms at omega_0 = 1000 rad/s).

    .venv/bin/python examples/plant_alone.py
"""
import pathlib

from fmpy import simulate_fmu

plant = pathlib.Path(__file__).parent.parent / "dist" / "GyroscopePlant.fmu"
result = simulate_fmu(
    str(plant),
    stop_time=2.0,
    output_interval=1e-3,  # the plant integrates each step exactly, any step size
    start_values={"x0": 0.0, "y0": 0.0, "u_x": 1.0, "Omega_z": 0.1},
    output=["x", "y", "v_x", "v_y"],
)
last = result[-1]
print(f"t = {last['time']:.3f}: x = {last['x']:.6f}, y = {last['y']:.6f} (y moves through Coriolis coupling)")
