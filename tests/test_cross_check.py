"""The FMI cross-check files written by `target/release/cross-check` (tests/run_all.sh runs it after
packaging): fmpy's validation of a vendor's test FMUs, and each FMU re-simulated by fmpy under its
`_in.csv` against its `_ref.csv`, which the project's own Rust host computed."""
import pathlib

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.cross_check import validate_result
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.util import read_csv, read_ref_opt_file

from conftest import DIST, ROOT, catalog, plant_matrices
from fmpy import read_model_description
from scipy.integrate import solve_ivp

LAYOUT = ROOT / "dist" / "cross-check" / "fmus" / "2.0"
LAYOUT3 = ROOT / "dist" / "cross-check" / "fmus" / "3.0"
MODEL_DIRS = sorted(p.parent for p in LAYOUT.glob("*/*/*/*/*/*_ref.csv"))
# FMI 3's, beside (the same references: the FMI 3 face gives the FMI 2 face's bits).
MODEL_DIRS3 = sorted(p.parent for p in LAYOUT3.glob("*/*/*/*/*/*_ref.csv"))


def test_the_layout_has_every_model_interface_and_platform():
    assert MODEL_DIRS, f"{LAYOUT} is empty: cargo run --release -p packaging --bin cross-check (tests/run_all.sh does)"
    found = {(p.parts[-5], p.parts[-4], p.name) for p in MODEL_DIRS}
    interfaces = []
    for model in catalog():
        description = read_model_description(str(DIST / f"{model}.fmu"))
        interfaces += [("cs", model)] + ([("me", model)] if description.modelExchange else [])
    expected = {(interface, platform, model) for platform in ("linux64", "win64") for interface, model in interfaces}
    assert found == expected, sorted(found ^ expected)


def test_the_fmi3_layout_has_every_model_interface_and_platform():
    assert MODEL_DIRS3, f"{LAYOUT3} is empty: cargo run --release -p packaging --bin cross-check (tests/run_all.sh does)"
    found = {(p.parts[-5], p.parts[-4], p.name) for p in MODEL_DIRS3}
    interfaces = []
    for model in catalog():
        description = read_model_description(str(DIST / "fmi3" / f"{model}.fmu"))
        interfaces += [("cs", model)] + ([("me", model)] if description.modelExchange else [])
    platforms = ("x86_64-linux", "x86_64-windows", "aarch64-linux")
    expected = {(interface, platform, model) for platform in platforms for interface, model in interfaces}
    assert found == expected, sorted(found ^ expected)
    for model_dir in MODEL_DIRS3:
        assert read_model_description(str(model_dir / f"{model_dir.name}.fmu")).fmiVersion == "3.0"
        twin = LAYOUT / model_dir.parts[-5] / "linux64" / model_dir.parts[-3] / model_dir.parts[-2] / model_dir.name
        if twin.exists():
            assert (twin / f"{twin.name}_ref.csv").read_bytes() == (model_dir / f"{model_dir.name}_ref.csv").read_bytes()


@pytest.mark.parametrize("model_dir", MODEL_DIRS + MODEL_DIRS3, ids=lambda p: "/".join(p.parts[-6:]) if isinstance(p, pathlib.Path) else str(p))
def test_fmpy_finds_no_problem(model_dir):
    assert validate_test_fmu(str(model_dir)) == []
    names = {p.name for p in model_dir.iterdir()}
    model = model_dir.name
    assert {f"{model}.fmu", f"{model}_ref.csv", f"{model}_ref.opt", "ReadMe.md"} <= names, names
    assert (f"{model}_in.csv" in names) == (model != "GyroscopeExcitation"), "an _in.csv exactly where there are inputs"


def resimulate(model_dir):
    model, interface = model_dir.name, model_dir.parts[-5]
    options = read_ref_opt_file(str(model_dir / f"{model}_ref.opt"))
    reference = read_csv(str(model_dir / f"{model}_ref.csv"))
    inputs = model_dir / f"{model}_in.csv"
    result = simulate_fmu(str(model_dir / f"{model}.fmu"),
                          fmi_type="CoSimulation" if interface == "cs" else "ModelExchange",
                          start_time=options["StartTime"], stop_time=options["StopTime"],
                          output_interval=options["StepSize"], relative_tolerance=options["RelTol"],
                          input=read_csv(str(inputs)) if inputs.exists() else None,
                          output=list(reference.dtype.names[1:]))
    return options, reference, result


@pytest.mark.parametrize("model_dir", [p for p in MODEL_DIRS + MODEL_DIRS3 if p.parts[-4] in ("linux64", "x86_64-linux")], ids=lambda p: "/".join(p.parts[-6:]) if isinstance(p, pathlib.Path) else str(p))
def test_fmpy_reproduces_the_reference(model_dir):
    options, reference, result = resimulate(model_dir)
    np.testing.assert_allclose(result["time"], reference["time"], rtol=0, atol=1e-12)
    worst = max(np.max(np.abs(result[n] - reference[n]) / (1.0 + np.abs(reference[n]))) for n in reference.dtype.names[1:])
    if model_dir.parts[-5] == "cs":
        # fmpy steps the same binary at the same points with the same inputs: the same numbers (measured 0).
        print(f"co-simulation: {worst:e}")
        assert worst <= 1e-12, worst
    else:
        # The reference is the solution for inputs interpolated linearly between the rows, as the rules
        # read _in.csv (checked against scipy below); fmpy's Model Exchange loop sets the inputs once per
        # output interval instead, a hold between rows: measured 3.8e-5 from the reference at RelTol
        # 1e-10 and 3.7e-5 at 1e-12 (the hold, not the solver: held and interpolated inputs differ by 3.3e-5).
        print(f"Model Exchange: {worst:e}")
        assert worst <= 1e-4, worst
    assert validate_result(result, reference, options["StartTime"], options["StopTime"]) is None


def test_the_model_exchange_reference_is_the_solution_for_interpolated_inputs():
    """scipy's DOP853 (rtol 1e-12) integrating eq. (10) with u + E interpolated linearly between the rows
    of _in.csv, against the Model Exchange reference: the same solution (Omega_z is constant here)."""
    model_dir = LAYOUT / "me" / "linux64"
    model_dir = next(model_dir.glob("*/*/GyroscopePlant"))
    reference = read_csv(str(model_dir / "GyroscopePlant_ref.csv"))
    inputs = read_csv(str(model_dir / "GyroscopePlant_in.csv"))
    assert np.all(inputs["Omega_z"] == inputs["Omega_z"][0])
    A, B = plant_matrices(inputs["Omega_z"][0])
    t = inputs["time"]

    def force(s):
        return np.array([np.interp(s, t, inputs["u_x"] + inputs["E_x"]), np.interp(s, t, inputs["u_y"] + inputs["E_y"])])

    z0 = [reference[n][0] for n in ("x", "y", "v_x", "v_y")]
    sol = solve_ivp(lambda s, z: A @ z + B @ force(s), (t[0], t[-1]), z0, method="DOP853", rtol=1e-12, atol=1e-14,
                    t_eval=reference["time"], max_step=t[1] - t[0])
    worst = max(np.max(np.abs(sol.y[i] - reference[n])) for i, n in enumerate(("x", "y", "v_x", "v_y")))
    # Measured 6.4e-10 (DOP853 across the kinks of the interpolated force at every row); a held input
    # would miss by 3.3e-5.
    print(f"ME reference against scipy: {worst:e}")
    assert worst < 2e-9, worst


def test_the_layout_validates_as_a_vendor_repository():
    """fmpy's check of a whole vendor repository (`python -m fmpy.cross_check.validate_vendor_repo`)."""
    from fmpy.cross_check.validate_vendor_repo import validate_repo
    fmu_count, _, problems = validate_repo(str(ROOT / "dist" / "cross-check"))
    # FMI 2: 4 cases x 2 platforms; FMI 3: 5 (the excitation's Model Exchange too) x 3 platforms.
    assert (fmu_count, problems) == (8 + 15, [])
