"""FosmcStcController.fmu alone and in closed loop: validation, direct feedthrough, agreement with the
pure-Rust loop, long runs, and the surface dynamics against an independent reference."""

import subprocess

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import ROOT
from cosim import closed_loop, gains, surface_reference
from cosim.closed_loop import Scenario
from test_plant import open_slave, vrs

NATIVE_MASTER = ROOT / "target" / "release" / "cosim-master"
FOSMC, FOSMC_STC = "fosmc", "fosmc_stc"


def test_fmpy_validation_reports_no_problem(controller_fmu):
    assert validate_fmu(controller_fmu) == []


def test_direct_feedthrough_is_declared(controller_fmu):
    md = read_model_description(controller_fmu)
    outputs = {u.variable.name: u for u in md.outputs}
    for name in ["u_x", "u_y"]:
        deps = {v.name for v in outputs[name].dependencies}
        assert {"x", "y", "v_x", "v_y"} <= deps, deps
    assert [v.name for v in outputs["x_d"].dependencies] == []
    variables = {v.name: v for v in md.modelVariables}
    assert variables["mode"].type == "Enumeration" and variables["mode"].start == "2"
    assert md.coSimulation.canHandleVariableCommunicationStepSize, "the controller owns its sample grid"


def test_u_follows_inputs_set_at_the_same_point(controller_fmu):
    md, slave = open_slave(controller_fmu, "controller")
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    u = vrs(md, ["u_x", "u_y"])
    x = vrs(md, ["x"])
    before = slave.getReal(u)
    slave.setReal(x, [0.8])
    after = slave.getReal(u)
    assert after[0] != before[0]
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-4)
    # Between grid instants u holds; a step of 10 periods then takes 10 samples.
    slave.doStep(currentCommunicationPoint=1e-4, communicationStepSize=0.5e-4)
    held = slave.getReal(u)
    slave.setReal(x, [0.7])
    assert slave.getReal(u) == held, "off the grid, u holds whatever the inputs"
    slave.doStep(currentCommunicationPoint=1.5e-4, communicationStepSize=1e-3)
    assert slave.getReal(u) != held
    slave.freeInstance()


def read_csv(path):
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {n: data[n] for n in data.dtype.names}


@pytest.mark.slow
@pytest.mark.parametrize("sets,jacobi", [([FOSMC], False), ([FOSMC_STC], False), ([FOSMC_STC, "disturbance"], False),
                                         ([FOSMC_STC, "plant_plus10", "alternative_gains"], False), ([FOSMC_STC], True)])
@pytest.mark.parametrize("backend", ["fmi", "direct"])
def test_fmpy_runner_and_native_master_agree_bit_for_bit(tmp_path, sets, jacobi, backend):
    """Two masters written apart, in Python over fmpy and in Rust over the C ABI or the models called
    directly, run the same SSP to the same bits."""
    assert NATIVE_MASTER.exists(), "cargo build --release -p packaging first (tests/run_all.sh does)"
    native_csv = tmp_path / "native.csv"
    command = [str(NATIVE_MASTER), "--ssp", str(closed_loop.SSP), "--backend", backend, "--stop", "1", "--out", str(native_csv)]
    command += [a for name in sets for a in ("--parameter-set", name)] + (["--jacobi"] if jacobi else [])
    subprocess.run(command, check=True, capture_output=True)
    native = read_csv(native_csv)
    fmpy_run = closed_loop.run(Scenario("check", sets, stop=1.0, jacobi=jacobi))
    assert fmpy_run["time"].size == native["time"].size == 10001
    assert closed_loop.columns_of(fmpy_run) == list(native)
    for column in native:
        assert np.array_equal(fmpy_run[column], native[column]), column


@pytest.mark.slow
@pytest.mark.parametrize("mode", [FOSMC, FOSMC_STC])
@pytest.mark.parametrize("step", [1e-4, 1e-3])
def test_both_laws_run_ten_time_units_without_blowing_up(mode, step):
    result = closed_loop.run(Scenario("long", [mode], step, 10.0))
    assert abs(result["time"][-1] - 10.0) < 1e-9
    assert result["diverged_at"] is None
    for column in closed_loop.columns_of(result):
        assert np.all(np.isfinite(result[column]))
    # Bounded: the control stays within a few times its initial transient, the error within the
    # surface mode's amplitude (see docs/REPRODUCTION.md).
    assert np.max(np.abs(result["u_x"])) < 1e4 and np.max(np.abs(result["e_y"])) < 20.0


def test_surface_error_matches_the_independent_volterra_reference():
    """FOSMC with the exact nominal model: the closed loop's error is the solution of eq. (11) with
    s = s(0) exp(-K_s t). The large error of the paper's gains is the law's, not the implementation's."""
    result = closed_loop.run(Scenario("surface", [FOSMC], 1e-4, 5.0))
    for axis, amplitude, frequency in (("x", 1.0, 4.17), ("y", 1.2, 5.11)):
        w0 = -amplitude * frequency
        t, e = surface_reference.solve(0.5, w0, 40.0, 50.0, 60.0, 10.0, 2.5, 1.2, 5.0, 1e-3)
        closed = np.interp(t, result["time"], result[f"e_{axis}"])
        assert np.max(np.abs(e)) > 4.0, "the paper's gains let the error grow to several units"
        # Measured 9.3e-5 and 1.2e-4 of the peak: the loop samples at 1e-4 with the zero-order hold, the
        # reference steps eq. (11) at 1e-3 by product trapezoids.
        assert np.max(np.abs(closed - e)) < 3e-4 * np.max(np.abs(e)), axis


def test_matignon_verdicts_agree_with_time_domain_solutions():
    """The gain analysis against the reference solver with r/m = 1 (the linearised surface)."""
    stable = (40.0, 50.0, 60.0)
    unstable = (40.0, 1.0, 60.0)
    assert gains.analyse(*stable, 2.5).stable
    assert not gains.analyse(*unstable, 2.5).stable
    for gain_set, verdict in ((stable, True), (unstable, False)):
        t, e = surface_reference.solve(0.5, -4.17, *gain_set, 10.0, 2.5, 1.0, 30.0, 5e-3)
        early = np.max(np.abs(e[(t > 5) & (t < 10)]))
        late = np.max(np.abs(e[t > 25]))
        assert (late < early) == verdict, (gain_set, early, late)


def test_gain_analysis_of_the_papers_gains():
    a = gains.analyse(40.0, 50.0, 60.0, 2.5)
    assert a.q == 0.5
    assert a.coefficients == [40.0, 1.0, 50.0, 0.0, 0.0, 60.0]
    for r in a.roots:
        assert abs(np.polyval(a.coefficients, r)) < 1e-9 * max(1.0, abs(r) ** 5)
    # The slow, lightly damped mode that the closed-loop errors show.
    slow = max(a.modes, key=lambda m: m.real)
    assert -0.07 < slow.real < -0.05 and 0.9 < abs(slow.imag) < 1.05
    assert 0 < a.margin_degrees() < 3


@pytest.mark.slow
@pytest.mark.parametrize("stop", [0.5, 1.0, 5.0])
def test_a_summing_master_without_stop_time_matches_the_grid(stop):
    """OMSimulator's fixed-step pattern, played through fmpy: t += h, the last step clamped (9.4e-14 at
    stop 1), no stop time announced. It completes and equals the exact-grid run to 1e-9 in e."""
    sets = ["fosmc_stc", "disturbance"]
    summed = closed_loop.run(Scenario("summed", sets, stop=stop, clock="summed", announce_stop=False))
    grid = closed_loop.run(Scenario("grid", sets, stop=stop, announce_stop=False))
    assert summed["diverged_at"] is None and summed["time"][-1] == stop
    assert len(summed["time"]) >= len(grid["time"])
    nearest = np.abs(summed["time"][:, None] - grid["time"][None, :]).argmin(axis=0) if stop <= 1.0 else None
    if nearest is None:
        # Row k of both runs is the same grid instant up to the summing drift, except the clamped extra.
        nearest = np.arange(len(grid["time"]))
    assert np.max(np.abs(summed["e_x"][nearest] - grid["e_x"])) <= 1e-9


def test_fmpy_simulates_the_controller_alone_with_its_default_output_interval(controller_fmu):
    """fmpy's simulate_fmu picks its own output interval (0.0128 here, 128 sample periods): every step
    takes its samples with the inputs held, and the run completes."""
    from fmpy import simulate_fmu
    result = simulate_fmu(controller_fmu, fmi_type="CoSimulation")
    assert result["time"][-1] == pytest.approx(10.0)
    assert np.min(np.diff(result["time"])) > 10 * 1e-4, "fmpy steps coarsely"
    for name in ["u_x", "u_y", "e_x", "s_x"]:
        assert np.all(np.isfinite(result[name])), name


def test_commensurate_order_and_its_refusals():
    """q = 1 / denominator of mu - 2 (up to 100); anything else is refused, naming mu - 2."""
    from fractions import Fraction
    assert gains.commensurate_order(2.5) == Fraction(1, 2)
    assert gains.commensurate_order(2.25) == Fraction(1, 4)
    assert gains.commensurate_order(2.0 + 1.0 / 3.0) == Fraction(1, 3)
    assert gains.commensurate_order(2.0 + 1.0 / 100.0) == Fraction(1, 100)
    for mu in (2.0 + 1.0 / 101.0, 2.123456789):
        with pytest.raises(ValueError, match=f"mu - 2 = {mu - 2.0} is not a fraction"):
            gains.commensurate_order(mu)


def test_matignon_margin_and_boundary_against_numpy():
    """The margin is min |arg sigma| - q 90 degrees of the roots (computed here with numpy from the
    polynomial written out); mu = 2 makes lambda^mu and lambda^2 share a power; roots on the stability
    boundary are not stable."""
    a = gains.analyse(40.0, 50.0, 60.0, 2.5)
    roots = np.roots([40.0, 1.0, 50.0, 0.0, 0.0, 60.0])
    assert a.margin_degrees() == pytest.approx(np.min(np.abs(np.degrees(np.angle(roots)))) - 45.0, abs=1e-12)
    # mu = 2, q = 1: lambda^2 + alpha lambda^2 + beta lambda + gamma.
    b = gains.analyse(3.0, 2.0, 5.0, 2.0)
    assert b.q == 1.0 and b.coefficients == [4.0, 2.0, 5.0]
    assert b.stable and b.margin_degrees() > 0
    assert not gains.analyse(0.0, 0.0, 1.0, 2.0).stable, "sigma = +-i lies on the boundary |arg| = 90 deg"


def test_product_trapezoid_quadrature_is_exact_for_linear_functions():
    """Product trapezoid integrates piecewise-linear f exactly: I^a 1 = t^a / Gamma(a + 1) and
    I^a t = t^(a + 1) / Gamma(a + 2) at every grid point, for the orders the reference uses."""
    import math
    h = 0.05
    t = np.arange(41) * h
    for a in (0.5, 1.5, 0.25):
        ones = surface_reference.fractional_integral(a, np.ones_like(t), h)
        ramp = surface_reference.fractional_integral(a, t.copy(), h)
        np.testing.assert_allclose(ones, t ** a / math.gamma(a + 1), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(ramp, t ** (a + 1) / math.gamma(a + 2), rtol=1e-12, atol=1e-15)


def talbot_inverse(transform, t, nodes=32):
    """The inverse Laplace transform at t by the fixed Talbot contour (Abate and Valko, 2004)."""
    r = 2 * nodes / (5 * t)
    theta = np.arange(1, nodes) * np.pi / nodes
    cot = 1 / np.tan(theta)
    s = r * theta * (cot + 1j)
    sigma = theta + (theta * cot - 1) * cot
    total = 0.5 * np.exp(r * t) * transform(r) + np.sum(np.exp(t * s) * transform(s) * (1 + 1j * sigma))
    return float((r / nodes) * total.real)


def test_surface_reference_against_the_laplace_solution():
    """With sig(e)^(r/m) = e the surface equation is linear, and its Laplace transform is explicit:
    Y (1 + alpha s^q + beta s^(q-1) + gamma / s^2) = F - gamma (e0 / s^2 + w0 / s^3), F the transform of
    w0 (exp(-K_s t) - 1), E = e0 / s + w0 / s^2 + Y / s. Inverted by Talbot's contour, a method unrelated to
    the product-trapezoid time stepping: the reference solver agrees to 6e-7 at h = 2e-3 and converges at
    second order (measured errors 2.3e-6, 5.9e-7, 1.5e-7 at t = 2 for h = 4e-3, 2e-3, 1e-3)."""
    e0, w0, alpha, beta, gamma, k_s, mu = 0.5, -4.17, 40.0, 50.0, 60.0, 10.0, 2.5
    q = mu - 2.0

    def transform(s):
        forcing = w0 * (1 / (s + k_s) - 1 / s)
        y = (forcing - gamma * (e0 / s**2 + w0 / s**3)) / (1 + alpha * s**q + beta * s ** (q - 1) + gamma / s**2)
        return e0 / s + w0 / s**2 + y / s

    times = (0.5, 1.0, 1.5, 2.0)
    exact = np.array([talbot_inverse(transform, t) for t in times])
    worst = {}
    for h in (4e-3, 2e-3):
        t, e = surface_reference.solve(e0, w0, alpha, beta, gamma, k_s, mu, 1.0, 2.0, h)
        worst[h] = np.max(np.abs(e[[int(round(x / h)) for x in times]] - exact))
    assert worst[2e-3] < 1e-6, worst
    assert 3.0 < worst[4e-3] / worst[2e-3] < 5.0, worst
