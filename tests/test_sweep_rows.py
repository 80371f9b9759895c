"""A sweep's rows re-run to their numbers: each row's recorded inputs, turned into the SSP's parameters
here (written out again, not taken from cosim.sweep), run alone through the other master (fmpy's runner
for a native sweep, the native master for an fmpy sweep) give the row's metrics bit for bit; and every
drawn input column changes the run when it alone is changed."""

import io
import math

import pytest

from conftest import DIST, ROOT
from cosim import closed_loop, metrics, sweep

SSP = DIST / "GyroscopeLoop.ssp"
STOP = 0.3
NOMINAL = closed_loop.start_values(SSP, "plant")


def parameters(study, row):
    """The SSP parameters that the row's inputs stand for."""
    if study == "gains":
        return {f"controller.{g}": repr(row[g]) for g in ("alpha", "beta", "gamma", "K_s", "k_1", "k_2")}
    values = {f"plant.{k}": repr(NOMINAL[k] * (1 + row[f"d_{k}"]))
              for k in ("k_xx", "k_yy", "k_xy", "d_xx", "d_yy", "d_xy")}
    values["excitation.Omega_z_offset"] = repr(row["Omega_z"])
    for axis in "xy":
        values.update({f"excitation.E_{axis}_shape": "3", f"excitation.E_{axis}_frequency": "1.0",
                       f"excitation.E_{axis}_amplitude": repr(row[f"E_{axis}_amplitude"]),
                       f"excitation.E_{axis}_phase": repr(row[f"E_{axis}_phase"])})
    return values


def rerun(row, values, backend):
    case = sweep.Case(row["run"], row["mode"], "rerun", {}, values)
    if backend == "fmpy":
        result = sweep.run_fmpy(SSP, case, STOP)
    else:
        result = sweep.run_native(ROOT / "target" / "release" / "cosim-master", SSP, case, STOP)
    return sweep.summarize(metrics.compute(result, metrics.plant_mode_frequency(SSP)))


INPUTS = {"robustness": ["d_k_xx", "d_k_yy", "d_k_xy", "d_d_xx", "d_d_yy", "d_d_xy", "Omega_z", "E_x_amplitude",
                         "E_x_phase", "E_y_amplitude", "E_y_phase"],
          "gains": ["alpha", "beta", "gamma", "K_s", "k_1", "k_2"]}


@pytest.mark.parametrize("backend", ["native", "fmpy"])
@pytest.mark.parametrize("study", ["robustness", "gains"])
def test_sweep_rows_rerun_to_their_numbers_in_the_other_master(study, backend):
    table = sweep.sweep(study, 2, 5, backend=backend, stop=STOP, serial=True, stream=io.StringIO())
    rows = table.to_pylist()
    assert set(INPUTS[study]) <= set(table.column_names)
    other = "fmpy" if backend == "native" else "native"
    checked = 0
    for row in rows:
        if row["status"] != "ok" or row["stage"] != 0 or (study == "gains" and row["label"] != "drawn"):
            continue
        again = rerun(row, parameters(study, row), other)
        for name, value in again.items():
            recorded = row[name]
            assert (recorded is None and math.isnan(value)) or recorded == value, (row["run"], name, recorded, value)
        checked += 1
    assert checked >= 2, [r["status"] for r in rows]


@pytest.mark.parametrize("study", ["robustness", "gains"])
def test_every_drawn_input_changes_the_run_alone(study):
    table = sweep.sweep(study, 1, 5, stop=STOP, serial=True, stream=io.StringIO())
    row = next(r for r in table.to_pylist() if r["status"] == "ok" and r["stage"] == 0)
    base = rerun(row, parameters(study, row), "native")
    for name in INPUTS[study]:
        changed = dict(row, **{name: row[name] * 1.1 + 0.01})
        assert rerun(changed, parameters(study, changed), "native") != base, f"{name} reaches the run"
