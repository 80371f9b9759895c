"""A small parameter study: the sliding gain K_s at four values, FOSMC+STC on the nominal plant, and what
each does to the tracking error and the effort. For thousands of runs use `python -m cosim.sweep`.

    .venv/bin/python examples/parameter_study.py
"""
import numpy as np

from cosim.closed_loop import Scenario, run

print("K_s      RMS e over [0.5, 1]   max |u|")
for k_s in (1.0, 5.0, 20.0, 50.0):
    trace = run(Scenario(f"K_s={k_s}", ["fosmc_stc", "alternative_gains"], stop=1.0,
                         overrides={"controller.K_s": repr(k_s)}))
    late = trace["time"] >= 0.5
    rms = np.sqrt(np.mean(trace["e_x"][late] ** 2 + trace["e_y"][late] ** 2))
    u = max(np.max(np.abs(trace["u_x"])), np.max(np.abs(trace["u_y"])))
    print(f"{k_s:<8g} {rms:<21.4g} {u:.4g}")
