"""Run the loop's SSP in OMSimulator through its Python SSP API. OMSimulator reads only its own master
annotation, and its SSP API not even that: set the step after instantiate(), or it steps at its default
of 1e-3 (ten controller samples per exchange, which the controller refuses to hide: its warning stops the
run). OMSimulator must be importable (its Python package; the tests use ../shared/tools/omsimulator).

    PYTHONPATH=../shared/tools/omsimulator .venv/bin/python examples/omsimulator_ssp.py
"""
import pathlib
import tempfile

from OMSimulator import SSP, Capi

ssp = pathlib.Path(__file__).resolve().parent.parent / "dist" / "GyroscopeLoop.ssp"
with tempfile.TemporaryDirectory() as folder:
    model = SSP(str(ssp), temp_dir=folder).instantiate()
    model.setFixedStepSize(1e-4)  # the controller's sample_period: the one call the SSP API needs
    model.setStopTime(1.0)
    model.setResultFile("")
    model.initialize()
    model.simulate()
    x, y = Capi.getReal("model.root.plant.x")[0], Capi.getReal("model.root.plant.y")[0]
    model.terminate()
    model.delete()
print(f"OMSimulator, t = 1: x = {x:.9f}, y = {y:.9f}")
