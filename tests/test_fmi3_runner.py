"""The fmpy runner (cosim.closed_loop) on the FMI 3 loop, dist/fmi3/GyroscopeLoop.ssp: fmpy's FMU3Slave
where the FMI 2 loop has FMU2Slave, the same numbers."""

import subprocess

import numpy as np

from conftest import DIST, ROOT

FMI3 = DIST / "fmi3"
MASTER = ROOT / "target" / "release" / "cosim-master"


def test_the_fmpy_runner_runs_the_fmi3_loop_as_the_fmi2_loop():
    """cosim.closed_loop runs either SSP: the FMI 3 loop (FMU3Slave) gives the FMI 2 loop's numbers (FMU2Slave)
    bit for bit on the controller's grid, and cosim-master's."""
    from cosim import closed_loop
    scenario = closed_loop.Scenario("fmi3", parameter_sets=["fosmc_stc"], stop=0.2)
    fmi3 = closed_loop.run(scenario, ssp_path=FMI3 / "GyroscopeLoop.ssp")
    fmi2 = closed_loop.run(scenario, ssp_path=DIST / "GyroscopeLoop.ssp")
    assert fmi3["diverged_at"] is None and len(fmi3["time"]) == 2001
    for name in ("x", "y", "u_x", "u_y", "s_x", "s_y"):
        assert np.array_equal(fmi3[name], fmi2[name]), name
    native = subprocess.run([str(MASTER), "--ssp", str(FMI3 / "GyroscopeLoop.ssp"), "--stop", "0.2",
                             "--parameter-set", "fosmc_stc"], check=True, capture_output=True, text=True).stdout
    lines = native.splitlines()
    header, last = lines[0].split(","), [float(v) for v in lines[-1].split(",")]
    for name in ("x", "y", "u_x"):
        assert fmi3[name][-1] == last[header.index(name)], name
