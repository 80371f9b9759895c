//! The built `FosmcStcController` binary driven through its C ABI: the framework's rules, and what is
//! particular to a sampled-data law with direct feedthrough.

mod common;
use common::subject;

use fmi2_conformance::Reached;
use fmi2_types::fmi2Status::{Error as ERROR, OK};
use fmu_controller::Var;

use fmi2_types::fmi2Status::Warning;

fmi2_conformance::conformance_tests!(subject, steps = 300);
fmi2_conformance::conformance_tests_fmi3!(subject, steps = 300);

/// The controller owns its grid: off-grid points hold u, a coarse step takes every sample it passes, a
/// step shorter than the tolerance changes nothing.
#[test]
fn steps_of_any_size_follow_the_law_grid() {
    let s = subject().slave_in(Reached::StepComplete);
    let u = [Var::Ux.into(), Var::Uy.into()];
    let mut at_start = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut at_start), OK);
    assert_eq!(s.do_step(0.0, 1e-4 * (1.0 + 1e-12)), OK, "rounding of the step is tolerated");
    let mut tiny_before = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut tiny_before), OK);
    assert_eq!(s.do_step(1e-4, 9.4e-14), OK, "a master's clamped last step");
    let mut tiny_after = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut tiny_after), OK);
    assert_eq!(tiny_before.map(f64::to_bits), tiny_after.map(f64::to_bits), "a tiny step changes nothing");
    assert_eq!(s.do_step(1e-4 + 9.4e-14, 0.4e-4), OK);
    let mut held = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut held), OK);
    assert_eq!(s.set_real(&[Var::Qx.into()], &[0.9]), OK);
    let mut still = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut still), OK);
    assert_eq!(held.map(f64::to_bits), still.map(f64::to_bits), "between grid instants u holds");
    assert_eq!(s.do_step(1.4e-4 + 9.4e-14, 2e-3), Warning, "a coarse step of 20 periods, the first: said so");
    let endless = subject().slave();
    endless.initialize(0.0, None, &[]).unwrap();
    assert_eq!(endless.do_step(0.0, 1e3), fmi2_types::fmi2Status::Discard, "more than 1e6 samples in one call");
    assert!(endless.last_message().contains("more than 1000000"), "{}", endless.last_message());
}

/// One fmi2DoStep takes at most MAX_SAMPLES_PER_STEP samples: a step that passes exactly that many grid
/// instants is taken, one more is discarded. With a sample period of 1 the counts are exact; the top
/// order from past samples keeps u finite over 1e6 samples of held inputs (the implicit solve's
/// prediction correction, with nothing responding to u, grows without bound).
#[test]
fn a_step_takes_at_most_its_sample_limit() {
    let limit = fmu_controller::MAX_SAMPLES_PER_STEP as f64;
    let s = subject().slave();
    assert_eq!(s.setup_experiment(0.0, None), OK);
    assert_eq!(s.enter_initialization_mode(), OK);
    assert_eq!(s.set_real(&[Var::SamplePeriod.into()], &[1.0]), OK);
    assert_eq!(s.set_boolean(&[Var::Implicit.into()], &[0]), OK);
    assert_eq!(s.exit_initialization_mode(), OK, "{}", s.last_message());
    assert_eq!(s.do_step(0.0, limit), Warning, "{}", s.last_message());
    assert_eq!(s.do_step(limit, limit + 1.0), fmi2_types::fmi2Status::Discard);
    assert!(s.last_message().contains("passes 1000001 sample instants"), "{}", s.last_message());
}

#[test]
fn mode_must_be_an_item_of_the_enumeration() {
    let s = subject().slave_in(Reached::InitializationMode);
    assert_eq!(s.set_integer(&[Var::ControlMode.into()], &[3]), ERROR);
    assert!(s.last_message().contains("FOSMC"), "{}", s.last_message());
    let s = subject().slave_in(Reached::InitializationMode);
    assert_eq!(s.set_integer(&[Var::ControlMode.into()], &[1]), OK);
    assert_eq!(s.exit_initialization_mode(), OK);
}

/// u at a communication point follows the inputs set there, without a step: direct feedthrough.
#[test]
fn u_follows_the_inputs_at_the_same_communication_point() {
    let s = subject().slave_in(Reached::StepComplete);
    let u = [Var::Ux.into(), Var::Uy.into()];
    let mut before = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut before), OK);
    assert_eq!(s.set_real(&[Var::Qx.into()], &[0.7]), OK);
    let mut after = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut after), OK);
    assert_ne!(before[0], after[0], "u_x must respond to x at once");
    assert_eq!(s.set_real(&[Var::Qx.into()], &[0.5]), OK);
    let mut again = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut again), OK);
    assert_eq!(again.map(f64::to_bits), before.map(f64::to_bits), "reading does not commit a sample");
}

#[test]
fn invalid_law_settings_are_refused_at_initialization() {
    // mu = 2 leaves no fractional order: outside the declared range, refused when set.
    let s = subject().slave_in(Reached::InitializationMode);
    assert_eq!(s.set_real(&[Var::Mu.into()], &[2.0]), ERROR);
    assert!(s.last_message().contains("of 'mu'"), "{}", s.last_message());
    // Values each in range but together beyond the law: the implicit solve's inverse overflows.
    let s = subject().slave_in(Reached::InitializationMode);
    assert_eq!(s.set_real(&[Var::SamplePeriod.into(), Var::NominalDxx.into()], &[10.0, -1e3]), OK);
    assert_eq!(s.exit_initialization_mode(), ERROR);
    assert!(s.last_message().contains("nominal"), "{}", s.last_message());
}

/// The FMU's grid, feedthrough and commit logic against the law driven directly (`Law::evaluate` at
/// t_k with the measurement of t_k, then `Law::commit`): over 60 samples with a measurement that moves,
/// at communication points on the grid (after the first too, where direct feedthrough must still hold)
/// and with two half-period steps per sample (u holds between the instants), u is the direct law's, bit for
/// bit; and a fitting experiment logs no note about the memory's horizon.
#[test]
fn the_fmu_follows_the_law_driven_directly() {
    use fmu_controller::law::{Law, Measurement};
    use nalgebra::Vector2;
    let h = 1e-4;
    let measurement = |k: usize| Measurement {
        q: Vector2::new(0.5 + 0.01 * k as f64, 0.5 - 0.004 * k as f64),
        v: Vector2::new(0.3 * (k as f64 * 0.1).sin(), -0.2),
        disturbance: Vector2::zeros(),
    };
    let inputs: Vec<u32> = [Var::Qx, Var::Qy, Var::Vx, Var::Vy].iter().map(|&v| v.into()).collect();
    let outputs: Vec<u32> = [Var::Ux, Var::Uy].iter().map(|&v| v.into()).collect();
    // memory = 2 (SoeGl, the default) and 1 (FullGl), each stepped whole and in halves.
    for (memory, substeps) in [(2, 1usize), (2, 2), (1, 1), (1, 2)] {
        let mut values = fmi2_framework::Values::from_start(fmu_controller::description());
        values.set_integer(Var::MemoryMode, memory);
        let settings = fmu_controller::settings(&values, 0.0, Some(1.0)).unwrap();
        let mut law = Law::new(settings, Law::factory(&settings).unwrap(), 100).unwrap();
        let mut direct = Vec::new();
        for k in 0..60 {
            let sample = law.evaluate(k as f64 * h, &measurement(k));
            law.commit(&sample);
            direct.push(sample.u);
        }
        let s = subject().slave();
        // The horizon note would come at initialization: the messages are kept from the start.
        assert_eq!(s.setup_experiment(0.0, Some(1.0)), OK);
        assert_eq!(s.enter_initialization_mode(), OK);
        assert_eq!(s.set_integer(&[Var::MemoryMode.into()], &[memory]), OK);
        assert_eq!(s.exit_initialization_mode(), OK, "{}", s.last_message());
        assert!(s.messages().iter().any(|m| m.text.contains("memory")), "initialization logs the memory design");
        let mut t = 0.0;
        for (k, expected) in direct.iter().enumerate() {
            let m = measurement(k);
            assert_eq!(s.set_real(&inputs, &[m.q[0], m.q[1], m.v[0], m.v[1]]), OK);
            let mut u = [0.0; 2];
            assert_eq!(s.get_real(&outputs, &mut u), OK);
            assert_eq!(
                u.map(f64::to_bits),
                [expected[0].to_bits(), expected[1].to_bits()],
                "memory {memory}, sample {k}, {substeps} steps per sample"
            );
            for j in 0..substeps {
                let step = h / substeps as f64;
                assert_eq!(s.do_step(t, step), OK, "{}", s.last_message());
                t += step;
                if j + 1 < substeps {
                    let mut held = [0.0; 2];
                    assert_eq!(s.get_real(&outputs, &mut held), OK);
                    assert_eq!(held.map(f64::to_bits), u.map(f64::to_bits), "u holds between grid instants");
                }
            }
        }
        let messages: Vec<String> = s.messages().into_iter().map(|m| m.text).collect();
        assert!(!messages.iter().any(|m| m.contains("error bound holds")), "no horizon note for a fitting experiment");
        // Half steps stop on every instant: no sample is taken off the grid, so no warning.
        assert!(!messages.iter().any(|m| m.contains("measurement held")), "no coarse-step warning");
    }
}

/// A step that passes grid instants takes them with the inputs held: the first such step is done and
/// returns fmi2Warning with the reason under logStatusWarning, once per instance; the steps go on.
#[test]
fn the_first_coarse_step_warns_once() {
    let s = subject().slave();
    s.initialize(0.0, Some(1.0), &[]).unwrap();
    let warnings = |s: &fmi2_host::Slave| {
        s.messages().into_iter().filter(|m| m.category == "logStatusWarning").map(|m| m.text).collect::<Vec<_>>()
    };
    assert_eq!(s.do_step(0.0, 1e-4), OK);
    assert_eq!(s.do_step(1e-4, 3e-4), Warning, "a step of three periods");
    let said = warnings(&s);
    assert_eq!(said.len(), 1, "{said:?}");
    for part in [
        "fmi2DoStep: the step from 0.0001 by 0.0003",
        "takes 3 samples of sample_period = 0.0001",
        "2 of them with the measurement held",
        "set sample_period to the communication step",
    ] {
        assert!(said[0].contains(part), "'{part}' in {}", said[0]);
    }
    assert_eq!(s.do_step(4e-4, 3e-4), OK, "the warned step was done, and it is said once");
    assert_eq!(warnings(&s).len(), 1);
    // Once per instance: a fresh one warns again.
    let other = subject().slave();
    other.initialize(0.0, Some(1.0), &[]).unwrap();
    assert_eq!(other.do_step(0.0, 2e-4), Warning);
}

/// SoeGl has no sample limit: a run past FullGl's 1e6 samples steps on (two coarse steps of 5.05e5
/// samples each, which the law takes with the inputs held).
#[test]
fn soe_memory_runs_past_the_full_memory_limit() {
    let s = subject().slave();
    s.initialize(0.0, Some(101.0), &[]).unwrap(); // memory = 2 (SoeGl) is the default
    assert_eq!(s.do_step(0.0, 50.5), Warning, "{}", s.last_message());
    assert_eq!(s.do_step(50.5, 50.5), OK, "{}", s.last_message());
}

/// A coarse communication step takes every sample it passes with the measurement held since it began: at
/// every sample instant inside it, the law's output equals, to 1e-12 relative, that of an instance which
/// steps exactly on the grid with the same measurement held, for steps of 2, 3, 7 and 10.5 periods. Each
/// instant t_j inside a step is seen by a coarse step from the same start that ends there.
#[test]
fn coarse_steps_sample_as_the_grid_does_with_the_measurement_held() {
    let h = 1e-4;
    let inputs = [Var::Qx.into(), Var::Qy.into(), Var::Vx.into(), Var::Vy.into()];
    let u = [Var::Ux.into(), Var::Uy.into()];
    // 30 samples with a moving measurement fill the fractional memories, then the measurement is held.
    let warmed = || {
        let s = subject().slave();
        s.initialize(0.0, Some(1.0), &[]).unwrap();
        for k in 0..30 {
            let x = 0.02 * k as f64;
            assert_eq!(s.set_real(&inputs, &[0.5 - x, 0.5 + x, -x, 2.0 * x]), OK);
            assert_eq!(s.do_step(k as f64 * h, h), OK);
        }
        assert_eq!(s.set_real(&inputs, &[0.31, -0.22, 1.5, -0.7]), OK);
        s
    };
    let start = 30.0 * h;
    // The grid: one step a period, the same measurement at every point.
    let grid = warmed();
    let mut on_grid = Vec::new();
    for j in 0..=11 {
        let mut out = [0.0; 2];
        assert_eq!(grid.get_real(&u, &mut out), OK);
        on_grid.push(out);
        assert_eq!(grid.do_step(start + j as f64 * h, h), OK);
    }
    for periods in [2.0, 3.0, 7.0, 10.5_f64] {
        let instants = periods.floor() as usize;
        for j in 1..=instants {
            let s = warmed();
            let status = s.do_step(start, j as f64 * h);
            assert!(status == OK || status == Warning, "{}", s.last_message());
            let mut out = [0.0; 2];
            assert_eq!(s.get_real(&u, &mut out), OK);
            for axis in 0..2 {
                let (coarse, reference) = (out[axis], on_grid[j][axis]);
                assert!(
                    (coarse - reference).abs() <= 1e-12 * reference.abs().max(1.0),
                    "a step of {periods} periods, instant {j}, axis {axis}: {coarse} against the grid's {reference}"
                );
            }
        }
        // The step itself, to its end: its outputs hold the sample of its last instant.
        let s = warmed();
        let status = s.do_step(start, periods * h);
        assert!(status == OK || status == Warning, "{}", s.last_message());
        let mut out = [0.0; 2];
        assert_eq!(s.get_real(&u, &mut out), OK);
        // Its outputs hold the sample of the last instant it reached: t_10 for 10.5 periods, the end itself
        // (sampled with the measurement held there) for a whole number of them.
        assert_eq!(
            out.map(f64::to_bits),
            on_grid[instants].map(f64::to_bits),
            "a step of {periods} periods at its end"
        );
    }
}

/// FMI 3 with early return allowed: a step of ten sample periods ends at the next sample instant, exactly,
/// and the outputs there are the ones an FMI 2 instance stepping at the sample period gives, bit for bit.
#[test]
fn fmi3_returns_early_at_each_sample_instant() {
    use fmi2_host::fmi3::CoSimulationOptions;
    let subject = subject();
    let h = gyroscope_dynamics::paper::SAMPLE_PERIOD;
    let early = subject.instance3(CoSimulationOptions { early_return_allowed: true, ..Default::default() });
    // The stop time of slave_in's, for the same memory design.
    early.enter_initialization_mode(0.0, Some(10.0)).unwrap();
    early.exit_initialization_mode().unwrap();
    let fmi2 = subject.slave_in(Reached::StepComplete);
    let u = [Var::Ux.into(), Var::Uy.into()];
    let (mut t, mut k) = (0.0, 0u32);
    while k < 30 {
        let step = early.do_step(t, 1e-3).unwrap();
        k += 1;
        assert!(step.early_return, "t = {t}: the step of 1e-3 returns at the next instant");
        assert_eq!(step.last_successful_time, k as f64 * h, "exactly at t_k = t_0 + k h");
        assert!(!step.event_handling_needed, "no Event Mode unless the master uses it");
        assert_eq!(fmi2.do_step((k - 1) as f64 * h, h), OK, "{}", fmi2.last_message());
        let mut expected = [0.0; 2];
        assert_eq!(fmi2.get_real(&u, &mut expected), OK);
        let got = early.get_float64(&u).unwrap();
        assert_eq!(got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), expected.map(f64::to_bits), "t_{k}");
        t = step.last_successful_time;
    }
    assert!(early.messages().iter().all(|m| m.status != fmi3_types::fmi3Status::Warning), "no coarse-step warning");
    // A step that ends on an instant (within the grid tolerance) does not return early.
    let step = early.do_step(t, h * (1.0 + 1e-12)).unwrap();
    assert!(!step.early_return);
}

/// FMI 3 with Event Mode: after initialization and at every sample instant the master updates the
/// discrete states in Event Mode, which give the next instant; stepping in Event Mode is refused.
#[test]
fn fmi3_takes_its_samples_in_event_mode() {
    use fmi2_host::fmi3::CoSimulationOptions;
    let subject = subject();
    let h = gyroscope_dynamics::paper::SAMPLE_PERIOD;
    for early_return_allowed in [true, false] {
        let s =
            subject.instance3(CoSimulationOptions { early_return_allowed, event_mode_used: true, logging_on: true });
        s.enter_initialization_mode(0.0, Some(1.0)).unwrap();
        s.exit_initialization_mode().unwrap();
        assert_eq!(s.update_discrete_states().unwrap(), Some(h), "the next instant after t_0");
        s.enter_step_mode().unwrap();
        let step = s.do_step(0.0, 1e-3).unwrap();
        assert!(step.event_handling_needed, "the step ends at an instant: {step:?}");
        assert_eq!(step.early_return, early_return_allowed, "{step:?}");
        let reached = if early_return_allowed { h } else { 1e-3 };
        assert_eq!(step.last_successful_time, reached);
        // Without early return the coarse step passes nine instants with held inputs: said, as in FMI 2.
        assert_eq!(step.status == fmi3_types::fmi3Status::Warning, !early_return_allowed, "{step:?}");
        s.enter_event_mode().unwrap();
        s.set_float64(&[Var::Qx.into()], &[0.25]).unwrap();
        let next = s.update_discrete_states().unwrap().expect("a next instant");
        assert!((next - (reached + h)).abs() < 1e-15, "{next} after {reached}");
        s.enter_step_mode().unwrap();
        let on = s.do_step(reached, h).unwrap();
        assert!(on.event_handling_needed && !on.early_return, "a step of one period ends on the next instant: {on:?}");
        let off = s.do_step(reached + h, h / 2.0).unwrap();
        assert!(!off.event_handling_needed && !off.early_return, "half a period ends between instants: {off:?}");
        let next = s.do_step(reached + 1.5 * h, h / 2.0).unwrap();
        assert!(next.event_handling_needed, "and the other half on the next: {next:?}");
    }
    let s = subject.instance3(CoSimulationOptions { event_mode_used: true, ..Default::default() });
    s.enter_initialization_mode(0.0, None).unwrap();
    s.exit_initialization_mode().unwrap();
    let refused = s.do_step(0.0, h).unwrap_err();
    assert!(refused.contains("not allowed in state EventMode"), "{refused}");
}
