"""Run the closed loop from the SSP (plant, controller, excitation, connected as the SSP says) with gains
of your own on top of the SSP's parameter sets, through fmpy's FMU2Slave in a Gauss-Seidel loop.

    .venv/bin/python examples/closed_loop_own_gains.py
"""
import numpy as np

from cosim.closed_loop import Scenario, run

# The SSP's sets: "fosmc_stc" chooses the compound law; then single values override them.
scenario = Scenario("my gains", ["fosmc_stc", "disturbance"], stop=1.0,
                    overrides={"controller.alpha": "0.05", "controller.beta": "10", "controller.gamma": "2000"})
trace = run(scenario)
late = trace["time"] >= 0.5
rms = np.sqrt(np.mean(trace["e_x"][late] ** 2 + trace["e_y"][late] ** 2))
print(f"{trace['time'].size} points to t = {trace['time'][-1]:g}; RMS tracking error over [0.5, 1]: {rms:.4g}; "
      f"max |u_x| = {np.max(np.abs(trace['u_x'])):.4g}")
