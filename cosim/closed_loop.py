"""The closed loop of GyroscopePlant.fmu and FosmcStcController.fmu on fmpy's FMU2Slave.

Each communication point t_k = k h: read the plant's outputs, set them as the controller's inputs, read u
(which depends on those inputs directly), set u and the disturbance E(t_k) as the plant's inputs, then
step both units. A Jacobi master instead reads every output before setting any input, so u_k is computed
from the measurement of t_(k-1).
"""

import argparse
import ctypes
import dataclasses
import math
import pathlib
import sys

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parent.parent
PLANT_FMU = ROOT / "dist" / "GyroscopePlant.fmu"
CONTROLLER_FMU = ROOT / "dist" / "FosmcStcController.fmu"

# Section V of the paper: the plant's physical stiffness and damping.
PLANT_STIFFNESS = {"k_xx": 63.955, "k_yy": 95.92, "k_xy": 12.779}
PLANT_DAMPING = {"d_xx": 1.8e-6, "d_yy": 1.8e-6, "d_xy": 3.6e-7}

COLUMNS = ["time", "x", "y", "v_x", "v_y", "u_x", "u_y", "x_d", "y_d", "e_x", "e_y", "s_x", "s_y"]
FOSMC, FOSMC_STC = 1, 2


@dataclasses.dataclass
class Scenario:
    name: str
    mode: int = FOSMC_STC
    step: float = 1e-4
    stop: float = 10.0
    disturbance_amplitude: float = 0.0
    stiffness_scale: float = 1.0
    damping_scale: float = 1.0
    jacobi: bool = False
    controller_reals: dict = dataclasses.field(default_factory=dict)


class Unit:
    """An FMU2Slave with its value references by name and preallocated ctypes arrays."""

    def __init__(self, path, instance_name):
        self.md = read_model_description(str(path))
        self.directory = extract(str(path))
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.directory,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.slave.instantiate()
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}

    def refs(self, names):
        return (ctypes.c_uint * len(names))(*[self.vr[n] for n in names])

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()


def _check(status, what):
    if status != 0:
        raise RuntimeError(f"{what} returned status {status}")


def run(scenario, plant_path=PLANT_FMU, controller_path=CONTROLLER_FMU, progress=None):
    """Runs one scenario; returns a dict of numpy arrays, one per column."""
    s = scenario
    plant = Unit(plant_path, "plant")
    controller = Unit(controller_path, "controller")
    try:
        for unit in (plant, controller):
            unit.slave.setupExperiment(startTime=0.0, stopTime=s.stop)
            unit.slave.enterInitializationMode()
        plant_parameters = {k: v * s.stiffness_scale for k, v in PLANT_STIFFNESS.items()}
        plant_parameters.update({k: v * s.damping_scale for k, v in PLANT_DAMPING.items()})
        plant.slave.setReal([plant.vr[k] for k in plant_parameters], list(plant_parameters.values()))
        controller.slave.setInteger([controller.vr["mode"]], [s.mode])
        reals = {"sample_period": s.step, **s.controller_reals}
        controller.slave.setReal([controller.vr[k] for k in reals], list(reals.values()))
        for unit in (plant, controller):
            unit.slave.exitInitializationMode()

        p, c = plant.slave, controller.slave
        plant_out = plant.refs(["x", "y", "v_x", "v_y"])
        controller_in = controller.refs(["x", "y", "v_x", "v_y"])
        controller_out = controller.refs(["u_x", "u_y", "x_d", "y_d", "e_x", "e_y", "s_x", "s_y"])
        plant_in = plant.refs(["u_x", "u_y", "E_x", "E_y"])
        q = (ctypes.c_double * 4)()
        cv = (ctypes.c_double * 8)()
        forcing = (ctypes.c_double * 4)()

        n = int(round(s.stop / s.step))
        rows = np.empty((n + 1, len(COLUMNS)))
        a = s.disturbance_amplitude
        report_every = max(1, n // 20)
        for k in range(n + 1):
            t = k * s.step
            _check(p.fmi2GetReal(p.component, plant_out, 4, q), "plant fmi2GetReal")
            if s.jacobi:
                _check(c.fmi2GetReal(c.component, controller_out, 8, cv), "controller fmi2GetReal")
                _check(c.fmi2SetReal(c.component, controller_in, 4, q), "controller fmi2SetReal")
            else:
                _check(c.fmi2SetReal(c.component, controller_in, 4, q), "controller fmi2SetReal")
                _check(c.fmi2GetReal(c.component, controller_out, 8, cv), "controller fmi2GetReal")
            rows[k, 0] = t
            rows[k, 1:5] = q
            rows[k, 5:13] = cv
            if k == n:
                break
            forcing[0], forcing[1] = cv[0], cv[1]
            forcing[2], forcing[3] = a * math.sin(t), a * math.cos(t)
            _check(p.fmi2SetReal(p.component, plant_in, 4, forcing), "plant fmi2SetReal")
            _check(p.fmi2DoStep(p.component, t, s.step, 1), "plant fmi2DoStep")
            _check(c.fmi2DoStep(c.component, t, s.step, 1), "controller fmi2DoStep")
            if not np.all(np.isfinite(rows[k])) or np.max(np.abs(rows[k, 5:7])) > 1e12:
                rows = rows[: k + 1]
                break
            if progress is not None and k % report_every == 0:
                progress(k / n)
        if progress is not None:
            progress(1.0)
        return {name: rows[:, i] for i, name in enumerate(COLUMNS)}
    finally:
        plant.close()
        controller.close()


def write_csv(result, path):
    data = np.column_stack([result[c] for c in COLUMNS])
    np.savetxt(path, data, delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.17g")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", type=int, default=FOSMC_STC, help="1 = FOSMC, 2 = FOSMC+STC")
    parser.add_argument("--step", type=float, default=1e-4)
    parser.add_argument("--stop", type=float, default=10.0)
    parser.add_argument("--disturbance", type=float, default=0.0, help="amplitude a of E = a [sin t, cos t]")
    parser.add_argument("--stiffness-scale", type=float, default=1.0)
    parser.add_argument("--damping-scale", type=float, default=1.0)
    parser.add_argument("--jacobi", action="store_true")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="controller parameter")
    parser.add_argument("--out", type=pathlib.Path, required=True, help="CSV file to write")
    args = parser.parse_args(argv)
    reals = {}
    for pair in args.set:
        name, value = pair.split("=", 1)
        reals[name] = float(value)
    scenario = Scenario("command line", mode=args.mode, step=args.step, stop=args.stop,
                        disturbance_amplitude=args.disturbance, stiffness_scale=args.stiffness_scale,
                        damping_scale=args.damping_scale, jacobi=args.jacobi, controller_reals=reals)

    def progress(fraction):
        print(f"\r{100 * fraction:5.1f} %", end="", file=sys.stderr, flush=True)

    result = run(scenario, progress=progress)
    print(file=sys.stderr)
    write_csv(result, args.out)


if __name__ == "__main__":
    main()
