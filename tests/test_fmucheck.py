"""The FMI Compliance Checker (../shared/tools/fmucheck, built from its sources) on every FMU of the
catalog: co-simulation at its default step, at 1e-4 and at 1e-3, and the plant's Model Exchange
interface. The checker itself must report 0 warnings and 0 errors and finish the simulation; the
controller's own warning (a step coarser than sample_period) is expected in its log exactly where the
step is coarser. The plant's trace is checked against its exact solution."""

import csv
import subprocess

import numpy as np
import pytest
from scipy.linalg import expm

from conftest import DIST, ROOT, catalog, plant_matrices

CHECKER = ROOT.parent / "shared" / "tools" / "fmucheck" / "fmuCheck.linux64"
CLEAN = "Checker reported:\n\t0 Warning(s)\n\t0 Error(s)"
COARSE_WARNING = "[FMU][logStatusWarning][FMU status:Warning] fmi2DoStep: the step from 0 by"


def check(kind, model, tmp_path, *options):
    if not CHECKER.exists():
        pytest.fail(f"the FMI Compliance Checker is not at {CHECKER}: the tests need ../shared/tools/fmucheck (linux64)")
    out = tmp_path / "out.csv"
    done = subprocess.run([str(CHECKER), "-k", kind, *options, "-o", str(out), str(DIST / f"{model}.fmu")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    log = done.stdout + done.stderr
    assert done.returncode == 0, log[-3000:]
    assert CLEAN in log, log[-3000:]
    assert "Simulation finished successfully" in log, log[-3000:]
    rows = list(csv.reader(open(out)))
    return log, rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


@pytest.mark.parametrize("step", [None, 1e-4, 1e-3], ids=["default step", "1e-4", "1e-3"])
@pytest.mark.parametrize("model", catalog())
def test_fmucheck_co_simulation(model, step, tmp_path):
    options = [] if step is None else ["-h", repr(step)]
    log, header, data = check("cs", model, tmp_path, *options)
    assert np.isfinite(data).all()
    # The controller samples every 1e-4: the checker's default step and 1e-3 are coarser, and it says so.
    coarse = model == "FosmcStcController" and step != 1e-4
    assert (COARSE_WARNING in log) == coarse, log[-2000:]
    assert log.count("[FMU status:Warning]") == (1 if coarse else 0), "warned once"
    if model == "GyroscopePlant":
        # Free response from x0 = y0 = 0.5 with Omega_z = 0.1 and no input, exact for any step.
        A, _ = plant_matrices(0.1)
        columns = [header.index(name) for name in ("x", "y", "v_x", "v_y")]
        for row in data[:: max(1, len(data) // 20)]:
            z = expm(row[0] * A) @ np.array([0.5, 0.5, 0.0, 0.0])
            # 1e5 exact steps at 1e-4 carry their rounding: 1.4e-9 in v_y (|v_y| about 4) at t = 10.
            assert np.max(np.abs(row[columns] - z)) < 5e-9, row[0]


def test_fmucheck_plant_model_exchange(tmp_path):
    log, header, data = check("me", "GyroscopePlant", tmp_path)
    assert "[FMU status:Warning]" not in log
    # The checker integrates with explicit Euler at its output step (0.02 by default), which is unstable
    # for the plant's modes (|lambda| h about 0.5): its trace grows, and is Euler's. Its first steps are
    # z + h A z with the paper's A, through our fmi2GetDerivatives.
    A, _ = plant_matrices(0.1)
    columns = [header.index(name) for name in ("x", "y", "v_x", "v_y")]
    z = np.array([0.5, 0.5, 0.0, 0.0])
    for k in (1, 2):
        z = z + (data[k, 0] - data[k - 1, 0]) * (A @ z)
        assert data[k, 0] == pytest.approx(0.02 * k)
        assert np.max(np.abs(data[k, columns] - z)) < 1e-12 * np.max(np.abs(z)), k
    assert np.isfinite(data).all()
