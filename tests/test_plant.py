"""GyroscopePlant.fmu through fmpy: validation, accuracy against scipy, step-size independence, FMU state."""


import numpy as np
import pytest
from fmpy import read_model_description, extract, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from conftest import PAPER, plant_matrices

OUTPUTS = ["x", "y", "v_x", "v_y"]
Z0 = np.array([0.5, 0.5, 0.0, 0.0])


def test_fmpy_validation_reports_no_problem(plant_fmu):
    assert validate_fmu(plant_fmu) == []


def test_model_description_is_complete(plant_fmu):
    md = read_model_description(plant_fmu)
    assert md.fmiVersion == "2.0"
    assert md.coSimulation.modelIdentifier == "GyroscopePlant"
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    variables = {v.name: v for v in md.modelVariables}
    for name in ["u_x", "u_y", "E_x", "E_y", "Omega_z"]:
        assert variables[name].causality == "input"
    assert float(variables["Omega_z"].start) == 0.1
    for name in OUTPUTS:
        assert variables[name].causality == "output"
    for name in ["m", "k_xx", "k_yy", "k_xy", "d_xx", "d_yy", "d_xy", "omega_0", "q_0"]:
        assert variables[name].causality == "parameter" and variables[name].unit
    assert all(v.description for v in md.modelVariables)
    assert [u.variable.name for u in md.outputs] == OUTPUTS


def test_calculated_parameters_are_the_papers(plant_fmu):
    names = ["omega_x2", "omega_y2", "omega_xy", "dn_xx", "dn_yy", "dn_xy"]
    result = simulate_fmu(plant_fmu, stop_time=1e-3, output_interval=1e-3, output=names)
    for name, paper in zip(names, [355.3, 532.9, 70.99, 0.01, 0.01, 0.002]):
        assert result[name][0] == pytest.approx(paper, rel=5e-4), name


def held_reference(times, z0, omega_z, force_at):
    """scipy's DOP853 at rtol 1e-12, interval by interval, with the force held at its value at each
    interval's start, as fmpy holds inputs over a communication step."""
    A, B = plant_matrices(omega_z)
    states = [z0]
    z = z0
    for t0, t1 in zip(times[:-1], times[1:]):
        w = force_at(t0)
        sol = solve_ivp(lambda t, z: A @ z + B @ w, (t0, t1), z, method="DOP853", rtol=1e-12, atol=1e-14)
        z = sol.y[:, -1]
        states.append(z)
    return np.array(states)


# The exact steps against DOP853 at rtol 1e-12: measured 4.5e-11 over 200 intervals (the reference's own
# error, accumulated); a wrong term of eq. (10) misses by more than 1e-3.
SCIPY_TOLERANCE = 2e-10


def states(result):
    return np.column_stack([result[name] for name in OUTPUTS])


def test_free_response_matches_scipy(plant_fmu):
    result = simulate_fmu(plant_fmu, stop_time=2.0, output_interval=1e-2, output=OUTPUTS)
    reference = held_reference(result["time"], Z0, 0.1, lambda t: np.zeros(2))
    assert np.max(np.abs(states(result) - reference)) < SCIPY_TOLERANCE


def test_constant_force_matches_scipy(plant_fmu):
    start = {"u_x": 1.5, "u_y": -0.75, "Omega_z": 0.3}
    result = simulate_fmu(plant_fmu, stop_time=2.0, output_interval=1e-2, output=OUTPUTS, start_values=start)
    reference = held_reference(result["time"], Z0, 0.3, lambda t: np.array([1.5, -0.75]))
    assert np.max(np.abs(states(result) - reference)) < SCIPY_TOLERANCE


def test_sinusoidal_disturbance_input_matches_scipy(plant_fmu):
    h = 1e-2
    t = np.arange(201) * h
    signal = np.zeros(t.size, dtype=[("time", np.float64), ("E_x", np.float64), ("E_y", np.float64)])
    signal["time"] = t
    signal["E_x"] = 0.5 * np.sin(3.0 * t)
    signal["E_y"] = 0.5 * np.cos(7.0 * t)
    result = simulate_fmu(plant_fmu, stop_time=2.0, output_interval=h, output=OUTPUTS, input=signal)

    def held(t0):
        return np.array([np.interp(t0, signal["time"], signal["E_x"]), np.interp(t0, signal["time"], signal["E_y"])])

    reference = held_reference(result["time"], Z0, 0.1, held)
    assert np.max(np.abs(states(result) - reference)) < SCIPY_TOLERANCE
    # The disturbance really acts: the response differs from the free one by far more than the tolerance.
    free = held_reference(result["time"], Z0, 0.1, lambda t: np.zeros(2))
    assert np.max(np.abs(reference - free)) > 1e-3


def test_step_size_does_not_change_the_exact_solution(plant_fmu):
    start = {"u_x": 2.0, "E_y": 0.5}
    fine = simulate_fmu(plant_fmu, stop_time=1.0, output_interval=1e-4, output=OUTPUTS, start_values=start)
    coarse = simulate_fmu(plant_fmu, stop_time=1.0, output_interval=1e-2, output=OUTPUTS, start_values=start)
    common = np.round(coarse["time"] / 1e-4).astype(int)
    assert np.allclose(fine["time"][common], coarse["time"], atol=1e-12, rtol=0)
    assert np.max(np.abs(states(fine)[common] - states(coarse))) < 1e-12


def open_slave(path, name="plant"):
    md = read_model_description(path)
    directory = extract(path)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
    slave.instantiate()
    return md, slave


def vrs(md, names):
    by_name = {v.name: v.valueReference for v in md.modelVariables}
    return [by_name[n] for n in names]


def run_steps(slave, out, t, h, n, inputs=None):
    trace = []
    for _ in range(n):
        if inputs is not None:
            inputs(slave, t)
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        trace.append(slave.getReal(out))
    return t, np.array(trace)


def start(slave):
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()


def test_saving_and_restoring_state_reproduces_a_run_bit_for_bit(plant_fmu):
    md, slave = open_slave(plant_fmu)
    out = vrs(md, OUTPUTS)
    u = vrs(md, ["u_x", "E_y"])
    start(slave)

    def drive(s, t):
        s.setReal(u, [np.sin(t), np.cos(2 * t)])

    h = 1e-3
    t, _ = run_steps(slave, out, 0.0, h, 300, drive)
    state = slave.getFMUstate()
    serialized = slave.serializeFMUstate(state)
    t_saved = t
    _, first = run_steps(slave, out, t, h, 300, drive)
    slave.setFMUstate(state)
    _, second = run_steps(slave, out, t_saved, h, 300, drive)
    assert np.array_equal(first.view(np.uint64), second.view(np.uint64))
    restored = slave.deSerializeFMUstate(serialized)
    slave.setFMUstate(restored)
    _, third = run_steps(slave, out, t_saved, h, 300, drive)
    assert np.array_equal(first.view(np.uint64), third.view(np.uint64))
    slave.freeFMUstate(state)
    slave.freeFMUstate(restored)
    slave.terminate()
    slave.freeInstance()


def test_reset_reproduces_a_fresh_instance(plant_fmu):
    md, slave = open_slave(plant_fmu)
    out = vrs(md, OUTPUTS)
    u = vrs(md, ["u_x"])
    start(slave)
    slave.setReal(u, [3.0])
    _, fresh = run_steps(slave, out, 0.0, 1e-3, 200)
    slave.reset()
    start(slave)
    assert slave.getReal(u) == [0.0], "reset restores the input's start value"
    slave.setReal(u, [3.0])
    _, again = run_steps(slave, out, 0.0, 1e-3, 200)
    assert np.array_equal(fresh.view(np.uint64), again.view(np.uint64))
    slave.terminate()
    slave.freeInstance()


def test_variable_communication_steps(plant_fmu):
    md, slave = open_slave(plant_fmu)
    out = vrs(md, OUTPUTS)
    start(slave)
    steps = np.array([1e-3, 0.1, 3e-3, 0.05, 1e-4, 0.2, 0.0123])
    t = 0.0
    for h in steps:
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    got = np.array(slave.getReal(out))
    A, _ = plant_matrices(0.1)
    sol = solve_ivp(lambda _, z: A @ z, (0.0, t), Z0, method="DOP853", rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(got - sol.y[:, -1])) < SCIPY_TOLERANCE
    slave.terminate()
    slave.freeInstance()
