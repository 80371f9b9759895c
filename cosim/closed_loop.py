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
import io
import math
import pathlib
import signal
import sys
import xml.etree.ElementTree as ElementTree
import zipfile

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Slave
from fmpy.ssp.ssd import read_ssd, read_ssv

from . import archive as untrusted

ROOT = pathlib.Path(__file__).resolve().parent.parent
SSP = ROOT / "dist" / "GyroscopeLoop.ssp"
MASTER_ANNOTATION = "org.gyroscope-fmus.master"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
# A run stops once a recorded value leaves the finite numbers or exceeds this magnitude.
DIVERGED = 1e12
# The bounds of a run, as cosim-master's (cosim-master/src/system.rs): steps, and the trace's memory.
MAX_STEPS = 1e9
MAX_TRACE_BYTES = 4 << 30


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
    resource = f"resources/{name}.ssv"
    with zipfile.ZipFile(ssp_path) as archive:
        if resource in archive.namelist() and archive.getinfo(resource).file_size > untrusted.LIMITS.max_xml_bytes:
            raise untrusted.ArchiveError(f"{ssp_path}: {resource} is larger than the limit of "
                                         f"{untrusted.LIMITS.max_xml_bytes} bytes")
    try:
        values = read_ssv(str(ssp_path), resource=resource)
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


class Log:
    """The FMUs' log messages (formatted by fmpy's logger proxy): warnings go to standard error as they
    come, and the last error of each instance is kept for the message of the call that failed."""

    def __init__(self):
        from fmpy.fmi2 import calloc, free
        from fmpy.logging import addLoggerProxy
        self.errors = {}
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self.callbacks))

    def _log(self, component, instance, status, category, message):
        self._record(instance.decode("utf-8", errors="replace"), status, message.decode("utf-8", errors="replace"))

    def fmi3_logger(self, name):
        """FMI 3's log callback for one instance (its messages carry no instance name)."""
        return lambda environment, status, category, message: self._record(
            name, status, message.decode("utf-8", errors="replace"))

    def _record(self, name, status, text):
        if status == 1:
            print(f"warning: {name}: {text}", file=sys.stderr)
        elif status >= 3:
            self.errors[name] = text

    def explain(self, failure):
        """The failed call, with what the FMUs said of it (by instance)."""
        said = "; ".join(f"{name}: {text}" for name, text in self.errors.items())
        return f"{failure}: {said}" if said else str(failure)


def _check_source(component):
    source = component.source or ""
    identifier = source[len("resources/"):-len(".fmu")] if source.startswith("resources/") and source.endswith(".fmu") else ""
    if not untrusted.is_plain_name(identifier):
        raise untrusted.ArchiveError(f"component '{component.name}': source '{source}' is not a resources/<model>.fmu "
                                     "file of this archive")


class Element:
    """One component of the SSP: its FMU unpacked into its own private folder, its model description, and
    (once loaded) an FMU2Slave."""

    def __init__(self, component, ssp, folder, limits):
        self.name = component.name
        _check_source(component)
        data = untrusted.read(ssp, component.source, limits.max_entry_bytes, "the SSP")
        fmu = untrusted.open_archive(io.BytesIO(data), limits, component.source)
        untrusted.read(fmu, "modelDescription.xml", limits.max_xml_bytes, component.source)
        untrusted.unpack(fmu, folder, limits, component.source)
        self.directory = folder
        self.md = read_model_description(str(folder))
        # FMI 3 archives (dist/fmi3) run through fmpy's FMU3Slave, FMI 2 ones through FMU2Slave.
        self.fmi3 = self.md.fmiVersion.startswith("3")
        identifier = self.md.coSimulation.modelIdentifier
        if not untrusted.is_plain_name(identifier):
            raise untrusted.ArchiveError(f"{component.source}: modelIdentifier '{identifier}' is not a plain name")
        self.slave = None
        self.variables = {v.name: v for v in self.md.modelVariables}
        # The trace and the exchange are of Real signals: an FMU's other outputs are not read.
        self.output_names = [u.variable.name for u in self.md.outputs if u.variable.type in ("Real", "Float64")]
        self.output_refs = refs([self.variables[n].valueReference for n in self.output_names])
        self.outputs = (ctypes.c_double * len(self.output_names))()
        self.initialized = False

    def load(self, log):
        if self.fmi3:
            self.slave = FMU3Slave(guid=self.md.instantiationToken, unzipDirectory=str(self.directory),
                                   modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
            self.slave.instantiate(logMessage=log.fmi3_logger(self.name))
        else:
            self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=str(self.directory),
                                   modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
            self.slave.instantiate(callbacks=log.callbacks)

    def start(self, start, stop):
        """Sets the experiment up and enters initialization (FMI 3 does both in one call)."""
        if self.fmi3:
            self.slave.enterInitializationMode(startTime=start, stopTime=stop)
        else:
            self.slave.setupExperiment(startTime=start, stopTime=stop)
            self.slave.enterInitializationMode()

    def get_outputs(self):
        s, n = self.slave, len(self.output_names)
        if self.fmi3:
            _check(s.fmi3GetFloat64(s.component, self.output_refs, n, self.outputs, n), f"{self.name} fmi3GetFloat64")
        else:
            _check(s.fmi2GetReal(s.component, self.output_refs, n, self.outputs), f"{self.name} fmi2GetReal")

    def set_reals(self, refs, values, n):
        s = self.slave
        if self.fmi3:
            _check(s.fmi3SetFloat64(s.component, refs, n, values, n), f"{self.name} fmi3SetFloat64")
        else:
            _check(s.fmi2SetReal(s.component, refs, n, values), f"{self.name} fmi2SetReal")

    def do_step(self, t, h):
        s = self.slave
        if self.fmi3:
            flags = [ctypes.c_bool() for _ in range(3)]
            last = ctypes.c_double()
            _check(s.fmi3DoStep(s.component, t, h, True, *map(ctypes.byref, flags), ctypes.byref(last)),
                   f"{self.name} fmi3DoStep")
        else:
            _check(s.fmi2DoStep(s.component, t, h, 1), f"{self.name} fmi2DoStep")

    def feeds_through(self, input_name):
        return any(input_name in [d.name for d in u.dependencies] for u in self.md.outputs)

    def assign(self, variable, text):
        v = self.variables.get(variable)
        if v is None:
            raise ValueError(f"{self.name} has no variable '{variable}'")
        if v.type in ("Real", "Float64"):
            setter = self.slave.setFloat64 if self.fmi3 else self.slave.setReal
            setter([v.valueReference], [float(text)])
        elif self.fmi3 and v.type in ("Int32", "Enumeration"):
            # FMI 3 sets enumerations through Int64.
            (self.slave.setInt64 if v.type == "Enumeration" else self.slave.setInt32)([v.valueReference], [int(text)])
        elif v.type in ("Integer", "Enumeration"):
            self.slave.setInteger([v.valueReference], [int(text)])
        elif v.type == "Boolean":
            self.slave.setBoolean([v.valueReference], [str(text).lower() in ("true", "1")])
        else:
            raise ValueError(f"{self.name}.{variable} is of type {v.type}, which this runner does not set")

    def close(self):
        """Frees the instance; fmi2Terminate is refused before initialization, so a run that failed there
        only frees it. The folder is removed by the run that made it."""
        if self.slave is None:
            return
        try:
            if self.initialized:
                self.slave.terminate()
        finally:
            self.slave.freeInstance()
            self.slave = None


def check_wiring(names, connections, elements):
    """The rules of cosim-master's check_wiring: each connection joins a Real output of an element of the
    system to a Real input of another, and no input is driven twice."""
    driven = {}
    for c in connections:
        what = f"connection {c.startElement}.{c.startConnector} -> {c.endElement}.{c.endConnector}"
        for element, connector, causality in ((c.startElement, c.startConnector, "output"),
                                              (c.endElement, c.endConnector, "input")):
            if element not in elements:
                raise ValueError(f"{what}: no element '{element}'")
            v = elements[element].variables.get(connector)
            if v is None:
                raise ValueError(f"{what}: {element} has no variable '{connector}'")
            if v.causality != causality:
                raise ValueError(f"{what}: {element}.{connector} is {v.causality}, not an {causality}")
            if v.type not in ("Real", "Float64"):
                raise ValueError(f"{what}: {element}.{connector} is {v.type}, and this runner passes Real signals")
        end = (c.endElement, c.endConnector)
        if end in driven:
            raise ValueError(f"{end[0]}.{end[1]} is driven by two connections, from {driven[end]} and from "
                             f"{c.startElement}.{c.startConnector}")
        driven[end] = f"{c.startElement}.{c.startConnector}"


def check_experiment(start, stop, step, clock, columns):
    """The rules of cosim-master's grid_steps and trace bound, before anything is loaded."""
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"the step {step} must be positive and finite")
    if not (math.isfinite(stop) and math.isfinite(start) and stop >= start):
        raise ValueError(f"the stop time {stop} must be finite and not before the start time {start}")
    n = (stop - start) / step
    if n > MAX_STEPS:
        raise ValueError(f"{n:.3g} steps of {step} from {start} to {stop}: more than this runner's limit "
                         f"of {MAX_STEPS:.0e}")
    if clock == "grid" and abs(n - round(n)) > 1e-9 * max(n, 1.0):
        raise ValueError(f"the step {step} does not divide the run from {start} to {stop} ({n:.4f} steps): the grid "
                         f"would end at {start + math.floor(n) * step:g} instead; choose a step that divides it")
    if (n + 1) * columns * 8 > MAX_TRACE_BYTES:
        raise ValueError(f"the run's trace would take {(n + 1) * columns * 8 / 1e6:.0f} MB, more than the "
                         f"limit of {MAX_TRACE_BYTES // 1_000_000} MB")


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
    # fmi2Warning (1): the call did its work; the FMU's message went to standard error through the log.
    if status not in (0, 1):
        raise RuntimeError(f"{what} returned status {status}")


class _Inputs:
    """The inputs of one element fed by a subset of the other elements, gathered into ctypes arrays."""

    def __init__(self, element, links, extrapolate):
        self.element = element
        self.sources = [(source, index) for _, source, index in links]  # (source element, output index)
        self.refs = refs([vr for vr, _, _ in links])
        self.values = (ctypes.c_double * len(links))()
        # FMI 3 has no input derivatives (fmi2SetRealInputDerivatives is gone).
        self.extrapolate = extrapolate and not element.fmi3 and bool(element.md.coSimulation.canInterpolateInputs)
        self.orders = (ctypes.c_int * len(links))(*([1] * len(links)))
        self.slopes = (ctypes.c_double * len(links))()
        self.previous = None

    def set(self, t):
        if not self.sources:
            return
        for i, (source, index) in enumerate(self.sources):
            self.values[i] = source.outputs[index]
        self.element.set_reals(self.refs, self.values, len(self.sources))
        s = self.element.slave
        if self.extrapolate:
            # The slope through the last two communication points (zero at the first).
            if self.previous is not None and t > self.previous[0]:
                for i in range(len(self.sources)):
                    self.slopes[i] = (self.values[i] - self.previous[1][i]) / (t - self.previous[0])
            self.previous = (t, list(self.values))
            _check(s.fmi2SetRealInputDerivatives(s.component, self.refs, len(self.sources), self.orders, self.slopes),
                   f"{self.element.name} fmi2SetRealInputDerivatives")


def run(scenario, ssp_path=SSP, progress=None, limits=untrusted.LIMITS):
    """Runs one scenario; returns a dict of numpy arrays, one per column, and 'diverged_at' (or None).
    The SSP is untrusted input (cosim/archive.py); a run that breaks a rule is refused before any FMU is
    loaded, and every folder it made is removed whatever happens."""
    with untrusted.open_archive(ssp_path, limits, str(ssp_path)) as ssp:
        # fmpy's reader parses the SSD itself: only after its size is known to be within the limit.
        untrusted.read(ssp, "SystemStructure.ssd", limits.max_xml_bytes, str(ssp_path))
        try:
            ssd = read_ssd(str(ssp_path))
            experiment = read_experiment(ssp_path)
        except (SyntaxError, ElementTree.ParseError, AttributeError, TypeError) as e:
            # lxml's and ElementTree's refusals of a document that is not well-formed, or lacks an element.
            raise untrusted.ArchiveError(f"{ssp_path}: SystemStructure.ssd: {e}") from None
        step = scenario.step if scenario.step is not None else experiment.step
        stop = scenario.stop if scenario.stop is not None else experiment.stop
        components = [e for e in ssd.system.elements]
        names = [c.name for c in components]
        for n in names:
            if names.count(n) > 1:
                raise ValueError(f"two components are named '{n}'")
            if not untrusted.is_plain_name(n):
                raise ValueError(f"component name '{n}' is not a plain name (letters, digits, _ - .)")
        folders, elements, log = [], {}, Log()
        failed = True
        try:
            for c in components:
                folders.append(untrusted.private_folder("fmu"))
                elements[c.name] = Element(c, ssp, folders[-1], limits)
            result = _simulate(scenario, ssp_path, ssd, experiment, step, stop, names, elements, log, progress)
            failed = False
            return result
        except FMICallException as e:
            # fmpy says which call failed; the FMU's log says why.
            raise RuntimeError(log.explain(e)) from None
        finally:
            closing = []
            for el in elements.values():
                try:
                    el.close()
                except Exception as e:  # noqa: BLE001 -- every element is freed, whatever the first did
                    closing.append(f"{el.name}: {e}")
            for folder in folders:
                untrusted.remove(folder)
            if closing and not failed:
                raise RuntimeError("freeing the FMUs failed: " + "; ".join(closing))


def _simulate(scenario, ssp_path, ssd, experiment, step, stop, names, elements, log, progress):
    connections = ssd.system.connections
    check_wiring(names, connections, elements)
    columns_count = 1 + sum(len(elements[n].output_names) for n in names)
    check_experiment(experiment.start, stop, step, scenario.clock, columns_count)
    if experiment.step_parameter and experiment.step_parameter in scenario.overrides:
        raise ValueError(f"{experiment.step_parameter} is the SSP's step parameter, which the communication step "
                         "sets: choose the step instead")
    order = exchange_order(names, connections, elements)
    position = {n: i for i, n in enumerate(order)}
    for n in names:
        elements[n].load(log)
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
        elements[n].start(experiment.start, stop if scenario.announce_stop else None)
    for name, text in assignments:
        element, variable = name.split(".", 1)
        if element not in elements:
            raise ValueError(f"parameter '{name}': no element '{element}'")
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
            el.get_outputs()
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
                el.do_step(t, h)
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


def columns_of(result):
    return [c for c in result if c != "diverged_at"]


def write_csv(result, path):
    columns = columns_of(result)
    data = np.column_stack([result[c] for c in columns])
    np.savetxt(path, data, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")


def positive(text):
    """An argparse type: a finite number above zero."""
    x = finite_number(text)
    if not x > 0:
        raise argparse.ArgumentTypeError(f"{text} is not positive")
    return x


def not_negative(text):
    x = finite_number(text)
    if not x >= 0:
        raise argparse.ArgumentTypeError(f"{text} is negative")
    return x


def finite_number(text):
    """An argparse type: a finite number."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{text} is not finite")
    return x


def _pair(text):
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise argparse.ArgumentTypeError(f"'{text}' is not ELEMENT.VARIABLE=VALUE")
    return tuple(text.split("=", 1))


def _terminate_as_exit(signum, frame):
    # SIGTERM unwinds like an exception, so that the run's cleanup removes its folders.
    raise SystemExit(128 + signum)


def main(argv=None):
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=pathlib.Path, default=SSP)
    parser.add_argument("--parameter-set", action="append", default=[],
                        metavar="NAME",
                        help="parameter set of the SSP (resources/NAME.ssv); repeatable")
    parser.add_argument("--set", action="append", default=[], type=_pair,
                        metavar="ELEMENT.VARIABLE=VALUE")
    parser.add_argument("--step", type=positive,
                        help="communication step, positive (default: the SSP's); it must divide the run")
    parser.add_argument("--stop", type=not_negative,
                        help="stop time (default: the SSP's)")
    parser.add_argument("--max-unpacked-mib", type=positive, metavar="MIB",
                        help="raise the limit of the bytes an archive may unpack to (default 256 MiB an entry, 1 GiB an "
                             "archive)")
    parser.add_argument("--jacobi", action="store_true")
    parser.add_argument("--extrapolate", action="store_true",
                        help="extrapolate the inputs linearly over each step (fmi2SetRealInputDerivatives)")
    parser.add_argument("--list", action="store_true",
                        help="list the SSP's parameter sets")
    parser.add_argument("--out", type=pathlib.Path,
                        help="CSV file to write")
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate_as_exit)
    try:
        if args.list:
            print("\n".join(parameter_set_names(args.ssp)))
            return 0
        if args.out is None:
            parser.error("--out is required")
        # The output is checked (made) before the run, not found out after it.
        try:
            args.out.write_text("")
        except OSError as e:
            raise OSError(f"cannot write {args.out}: {e.strerror}") from None
        overrides = dict(args.set)
        scenario = Scenario("command line", args.parameter_set, args.step, args.stop, args.jacobi, overrides,
                            extrapolate=args.extrapolate)

        def progress(fraction):
            print(f"\r{100 * fraction:5.1f} %", end="", file=sys.stderr, flush=True)

        try:
            limits = untrusted.LIMITS
            if args.max_unpacked_mib:
                size = int(args.max_unpacked_mib * (1 << 20))
                limits = dataclasses.replace(limits, max_entry_bytes=size, max_total_bytes=size)
            result = run(scenario, args.ssp, progress=progress, limits=limits)
        except BaseException:
            args.out.unlink(missing_ok=True)
            raise
        print(file=sys.stderr)
        if result["diverged_at"] is not None:
            print(f"stopped at t = {result['diverged_at']}: a value left the finite numbers or exceeded {DIVERGED:g}",
                  file=sys.stderr)
        write_csv(result, args.out)
        return 0
    except (OSError, ValueError, RuntimeError, KeyError, zipfile.BadZipFile) as e:
        # A refusal or an FMU's error, said on standard error, without a traceback.
        print(f"error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
