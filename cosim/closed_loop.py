"""The system of an SSP archive (by default dist/GyroscopeLoop.ssp) co-simulated on fmpy's FMU2Slave.

Everything comes from the archive and from each FMU's model description: the elements and connections
(read and schema-validated by fmpy's read_ssd), the parameter sets (.ssv), the experiment and the step
(the master annotation of DefaultExperiment, with the parameter that must equal the step), the order of a
Gauss-Seidel exchange (an element whose outputs depend directly on an input comes after the element that
feeds it, as ModelStructure declares) and the output columns. At each communication point t_k = t0 + k h
a Gauss-Seidel master sets each element's inputs from the elements visited before it and reads its
outputs; it then sets the remaining inputs (the feedback) and steps every element. A Jacobi master reads
every output before it sets any input, so the controller's u_k is computed from the measurement of
t_(k-1). The native master `cosim-master` runs the same algorithm.
"""

import argparse
import ctypes
import dataclasses
import math
import pathlib
import shutil
import sys
import xml.etree.ElementTree as ElementTree
import zipfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.ssd import read_ssd, read_ssv

ROOT = pathlib.Path(__file__).resolve().parent.parent
SSP = ROOT / "dist" / "GyroscopeLoop.ssp"
MASTER_ANNOTATION = "org.gyroscope-fmus.master"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
# A run stops once a recorded value leaves the finite numbers or exceeds this magnitude.
DIVERGED = 1e12


@dataclasses.dataclass
class Scenario:
    """A run of the SSP: its parameter sets on top of those the SSD binds, then single overrides."""
    name: str
    parameter_sets: list = dataclasses.field(default_factory=list)
    step: float = None
    stop: float = None
    jacobi: bool = False
    overrides: dict = dataclasses.field(default_factory=dict)
    # "grid": t_k = t_start + k h; "summed": t += h with the last step clamped to the stop time, as
    # OMSimulator's fixed-step master steps.
    clock: str = "grid"
    announce_stop: bool = True
    # Extrapolate each connected input linearly over the step from its last two values, through
    # fmi2SetRealInputDerivatives, into the FMUs that declare canInterpolateInputs.
    extrapolate: bool = False


def communication_points(start, stop, step, clock):
    """The master's communication points from start to stop."""
    if clock == "grid":
        return [start + k * step for k in range(int(round((stop - start) / step)) + 1)]
    if clock != "summed":
        raise ValueError(f"clock {clock!r} is neither 'grid' nor 'summed'")
    points = [start]
    while points[-1] < stop:
        t = points[-1]
        points.append(stop if t + step > stop else t + step)
    return points


@dataclasses.dataclass
class Experiment:
    start: float
    stop: float
    step: float
    step_parameter: str


def read_experiment(ssp_path):
    """DefaultExperiment and the master annotation, which fmpy's reader does not keep."""
    with zipfile.ZipFile(ssp_path) as archive:
        root = ElementTree.fromstring(archive.read("SystemStructure.ssd"))
    experiment = root.find("ssd:DefaultExperiment", NS)
    master = None
    for annotation in experiment.findall("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") == MASTER_ANNOTATION:
            master = annotation[0]
    if master is None:
        raise ValueError(f"{ssp_path}: no {MASTER_ANNOTATION} annotation with the step")
    if master.get("algorithm") != "GaussSeidel":
        raise ValueError(f"master algorithm {master.get('algorithm')} is not GaussSeidel")
    return Experiment(float(experiment.get("startTime", 0.0)), float(experiment.get("stopTime")),
                      float(master.get("stepSize")), master.get("stepParameter"))


def parameter_set(ssp_path, name):
    """The parameters of resources/<name>.ssv as {element.variable: (type, text)}."""
    try:
        values = read_ssv(str(ssp_path), resource=f"resources/{name}.ssv")
    except KeyError:
        raise ValueError(f"no parameter set '{name}' in {ssp_path} (it has: {', '.join(parameter_set_names(ssp_path))})")
    return {p.name: (p.type, p.value) for p in values.parameters}


def controller_parameters(ssp_path, *sets):
    """The controller's Real parameters (alpha, beta, gamma, K_s, mu, r, m, k_1, k_2, ...) after the
    SSD's bound set (`paper`) and the given sets, by name."""
    values = {}
    for name in ("paper",) + sets:
        values.update({k.split(".", 1)[1]: float(v) for k, (_, v) in parameter_set(ssp_path, name).items()
                       if k.startswith("controller.")})
    return values


def parameter_set_names(ssp_path):
    with zipfile.ZipFile(ssp_path) as archive:
        return sorted(n[len("resources/"):-len(".ssv")] for n in archive.namelist()
                      if n.startswith("resources/") and n.endswith(".ssv"))


def start_values(ssp_path, element):
    """The Real start values of an element's FMU, read from the modelDescription.xml inside the SSP."""
    import io
    ssd = read_ssd(str(ssp_path))
    component = next(c for c in ssd.system.elements if c.name == element)
    with zipfile.ZipFile(ssp_path) as archive:
        fmu = zipfile.ZipFile(io.BytesIO(archive.read(component.source)))
    root = ElementTree.fromstring(fmu.read("modelDescription.xml"))
    values = {}
    for v in root.iter("ScalarVariable"):
        real = v.find("Real")
        if real is not None and real.get("start") is not None:
            values[v.get("name")] = float(real.get("start"))
    return values


class Element:
    """One component of the SSP: an FMU2Slave with its model description."""

    def __init__(self, component, ssp_directory):
        self.name = component.name
        path = str(pathlib.Path(ssp_directory) / component.source)
        self.md = read_model_description(path)
        self.directory = extract(path)
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.directory,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        self.slave.instantiate()
        self.variables = {v.name: v for v in self.md.modelVariables}
        # The trace and the exchange are of Real signals: an FMU's other outputs are not read.
        self.output_names = [u.variable.name for u in self.md.outputs if u.variable.type == "Real"]
        self.output_refs = refs([self.variables[n].valueReference for n in self.output_names])
        self.outputs = (ctypes.c_double * len(self.output_names))()
        self.initialized = False

    def feeds_through(self, input_name):
        return any(input_name in [d.name for d in u.dependencies] for u in self.md.outputs)

    def assign(self, variable, text):
        v = self.variables.get(variable)
        if v is None:
            raise ValueError(f"{self.name} has no variable '{variable}'")
        if v.type == "Real":
            self.slave.setReal([v.valueReference], [float(text)])
        elif v.type in ("Integer", "Enumeration"):
            self.slave.setInteger([v.valueReference], [int(text)])
        elif v.type == "Boolean":
            self.slave.setBoolean([v.valueReference], [str(text).lower() in ("true", "1")])
        else:
            raise ValueError(f"{self.name}.{variable} is of type {v.type}, which this runner does not set")

    def close(self):
        # fmi2Terminate is refused before initialization; a run that failed there must still free the FMU.
        if self.initialized:
            self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self.directory, ignore_errors=True)


def refs(values):
    return (ctypes.c_uint * len(values))(*values)


def exchange_order(names, connections, elements):
    """Gauss-Seidel order: after every element feeding an input with direct feedthrough; else SSP order."""
    before = {n: {c.startElement for c in connections if c.endElement == n and elements[n].feeds_through(c.endConnector)}
              for n in names}
    order = []
    while len(order) < len(names):
        ready = [n for n in names if n not in order and before[n] <= set(order)]
        if not ready:
            raise ValueError("the connections close a loop through direct feedthrough (an algebraic loop)")
        order.append(ready[0])
    return order


def _check(status, what):
    if status != 0:
        raise RuntimeError(f"{what} returned status {status}")


class _Inputs:
    """The inputs of one element fed by a subset of the other elements, gathered into ctypes arrays."""

    def __init__(self, element, links, extrapolate):
        self.element = element
        self.sources = [(source, index) for _, source, index in links]  # (source element, output index)
        self.refs = refs([vr for vr, _, _ in links])
        self.values = (ctypes.c_double * len(links))()
        self.extrapolate = extrapolate and bool(element.md.coSimulation.canInterpolateInputs)
        self.orders = (ctypes.c_int * len(links))(*([1] * len(links)))
        self.slopes = (ctypes.c_double * len(links))()
        self.previous = None

    def set(self, t):
        if not self.sources:
            return
        for i, (source, index) in enumerate(self.sources):
            self.values[i] = source.outputs[index]
        s = self.element.slave
        _check(s.fmi2SetReal(s.component, self.refs, len(self.sources), self.values), f"{self.element.name} fmi2SetReal")
        if self.extrapolate:
            # The slope through the last two communication points (zero at the first).
            if self.previous is not None and t > self.previous[0]:
                for i in range(len(self.sources)):
                    self.slopes[i] = (self.values[i] - self.previous[1][i]) / (t - self.previous[0])
            self.previous = (t, list(self.values))
            _check(s.fmi2SetRealInputDerivatives(s.component, self.refs, len(self.sources), self.orders, self.slopes),
                   f"{self.element.name} fmi2SetRealInputDerivatives")


def run(scenario, ssp_path=SSP, progress=None):
    """Runs one scenario; returns a dict of numpy arrays, one per column, and 'diverged_at' (or None)."""
    ssd = read_ssd(str(ssp_path))
    experiment = read_experiment(ssp_path)
    step = scenario.step if scenario.step is not None else experiment.step
    stop = scenario.stop if scenario.stop is not None else experiment.stop
    components = [e for e in ssd.system.elements]
    names = [c.name for c in components]
    directory = extract(str(ssp_path))
    elements = {}
    try:
        for c in components:
            elements[c.name] = Element(c, directory)
        connections = ssd.system.connections
        order = exchange_order(names, connections, elements)
        position = {n: i for i, n in enumerate(order)}

        assignments = []
        for binding in ssd.system.parameterBindings:
            for values in binding.parameterValues:
                assignments += [(p.name, p.value) for p in values.parameters]
        for name in scenario.parameter_sets:
            assignments += [(n, text) for n, (_, text) in parameter_set(ssp_path, name).items()]
        assignments += list(scenario.overrides.items())
        if experiment.step_parameter:
            assignments.append((experiment.step_parameter, repr(step)))

        for n in names:
            elements[n].slave.setupExperiment(startTime=experiment.start, stopTime=stop if scenario.announce_stop else None)
            elements[n].slave.enterInitializationMode()
        for name, text in assignments:
            element, variable = name.split(".", 1)
            elements[element].assign(variable, text)
        for n in names:
            elements[n].slave.exitInitializationMode()
            elements[n].initialized = True

        earlier, later, every = {}, {}, {}
        for n in names:
            el = elements[n]
            links = []
            for c in connections:
                if c.endElement == n:
                    source = elements[c.startElement]
                    links.append((el.variables[c.endConnector].valueReference, source, source.output_names.index(c.startConnector)))
            earlier[n] = _Inputs(el, [link for link in links if position[link[1].name] < position[n]], scenario.extrapolate)
            later[n] = _Inputs(el, [link for link in links if position[link[1].name] >= position[n]], scenario.extrapolate)
            every[n] = _Inputs(el, links, scenario.extrapolate)

        columns = ["time"]
        all_outputs = [(n, o) for n in names for o in elements[n].output_names]
        for n, o in all_outputs:
            shared = sum(1 for _, other in all_outputs if other == o) > 1
            columns.append(f"{n}.{o}" if shared else o)

        points = communication_points(experiment.start, stop, step, scenario.clock)
        steps = len(points) - 1
        rows = np.empty((steps + 1, len(columns)))
        report_every = max(1, steps // 20)
        diverged_at = None
        ordered = [elements[n] for n in order]
        for k in range(steps + 1):
            t = points[k]
            for el in ordered:
                if not scenario.jacobi:
                    earlier[el.name].set(t)
                s = el.slave
                _check(s.fmi2GetReal(s.component, el.output_refs, len(el.output_names), el.outputs), f"{el.name} fmi2GetReal")
            rows[k, 0] = t
            column = 1
            for n in names:
                width = len(elements[n].output_names)
                rows[k, column:column + width] = elements[n].outputs
                column += width
            if k < steps:
                for el in ordered:
                    (every if scenario.jacobi else later)[el.name].set(t)
                # The summing master's clamped last step is what is left to the stop time.
                h = stop - t if scenario.clock == "summed" and t + step > stop else step
                for el in ordered:
                    _check(el.slave.fmi2DoStep(el.slave.component, t, h, 1), f"{el.name} fmi2DoStep")
            if not np.all(np.isfinite(rows[k])) or np.max(np.abs(rows[k])) > DIVERGED:
                rows = rows[: k + 1]
                diverged_at = t
                break
            if progress is not None and k % report_every == 0:
                progress(k / max(steps, 1))
        if progress is not None:
            progress(1.0)
        result = {name: rows[:, i] for i, name in enumerate(columns)}
        result["diverged_at"] = diverged_at
        return result
    finally:
        for el in elements.values():
            el.close()
        shutil.rmtree(directory, ignore_errors=True)


def columns_of(result):
    return [c for c in result if c != "diverged_at"]


def write_csv(result, path):
    columns = columns_of(result)
    data = np.column_stack([result[c] for c in columns])
    np.savetxt(path, data, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")


def main(argv=None):
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=pathlib.Path, default=SSP)
    parser.add_argument("--parameter-set", action="append", default=[],
                        metavar="NAME",
                        help="parameter set of the SSP (resources/NAME.ssv); repeatable")
    parser.add_argument("--set", action="append", default=[],
                        metavar="ELEMENT.VARIABLE=VALUE")
    parser.add_argument("--step", type=float,
                        help="communication step (default: the SSP's)")
    parser.add_argument("--stop", type=float,
                        help="stop time (default: the SSP's)")
    parser.add_argument("--jacobi", action="store_true")
    parser.add_argument("--extrapolate", action="store_true",
                        help="extrapolate the inputs linearly over each step (fmi2SetRealInputDerivatives)")
    parser.add_argument("--list", action="store_true",
                        help="list the SSP's parameter sets")
    parser.add_argument("--out", type=pathlib.Path,
                        help="CSV file to write")
    args = parser.parse_args(argv)
    if args.list:
        print("\n".join(parameter_set_names(args.ssp)))
        return
    if args.out is None:
        parser.error("--out is required")
    overrides = dict(pair.split("=", 1) for pair in args.set)
    scenario = Scenario("command line", args.parameter_set, args.step, args.stop, args.jacobi, overrides,
                        extrapolate=args.extrapolate)

    def progress(fraction):
        print(f"\r{100 * fraction:5.1f} %", end="", file=sys.stderr, flush=True)

    result = run(scenario, args.ssp, progress=progress)
    print(file=sys.stderr)
    if result["diverged_at"] is not None:
        print(f"stopped at t = {result['diverged_at']}: a value left the finite numbers or exceeded {DIVERGED:g}",
              file=sys.stderr)
    write_csv(result, args.out)


if __name__ == "__main__":
    main()
