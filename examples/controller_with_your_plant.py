"""Connect the controller to a plant of your own, by the variable names the SSP uses. Here a second copy
of the gyroscope plant with 5 % stiffer springs stands in for yours: replace YOUR_PLANT and the names in
CONNECTIONS' plant side by your FMU's. The loop is Gauss-Seidel: the controller's u depends directly on
its inputs, so read the plant, set the controller, read u, set the plant, then step both.

    .venv/bin/python examples/controller_with_your_plant.py
"""
import pathlib
import shutil

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.ssd import read_ssd

DIST = pathlib.Path(__file__).parent.parent / "dist"
YOUR_PLANT = DIST / "GyroscopePlant.fmu"
CONTROLLER = DIST / "FosmcStcController.fmu"

# The plant <-> controller connections of the SSP, by name.
ssd = read_ssd(str(DIST / "GyroscopeLoop.ssp"))
CONNECTIONS = [(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections
               if {c.startElement, c.endElement} == {"plant", "controller"}]


def load(path, name, parameters=()):
    md = read_model_description(str(path))
    folder = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=STOP)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    for variable, value in parameters:
        fmu.setReal([refs[variable]], [value])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, refs, folder


STEP, STOP = 1e-4, 0.5  # the controller's sample period: one sample per communication step
plant, plant_refs, plant_dir = load(YOUR_PLANT, "plant", [("k_xx", 63.955 * 1.05), ("k_yy", 95.92 * 1.05)])
# The SSP's alternative gains (its parameter set alternative_gains), with which the loop tracks.
controller, controller_refs, controller_dir = load(CONTROLLER, "controller",
                                                   [("alpha", 0.05), ("beta", 10.0), ("gamma", 2000.0)])
units = {"plant": (plant, plant_refs), "controller": (controller, controller_refs)}


def exchange(source, target):
    for start, output, end, input_ in CONNECTIONS:
        if (start, end) == (source, target):
            (fmu_out, refs_out), (fmu_in, refs_in) = units[start], units[end]
            fmu_in.setReal([refs_in[input_]], fmu_out.getReal([refs_out[output]]))


t = 0.0
for k in range(round(STOP / STEP)):
    t = k * STEP
    exchange("plant", "controller")
    exchange("controller", "plant")
    plant.doStep(t, STEP)
    controller.doStep(t, STEP)
exchange("plant", "controller")  # the last communication point: the controller samples at t = STOP
e_x, e_y = controller.getReal([controller_refs["e_x"], controller_refs["e_y"]])
print(f"{len(CONNECTIONS)} connections from the SSP; at t = {t + STEP:g}: e_x = {e_x:.6g}, e_y = {e_y:.6g}")
for fmu, folder in ((plant, plant_dir), (controller, controller_dir)):
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(folder, ignore_errors=True)
