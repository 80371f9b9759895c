use super::law::*;
use gyroscope_dynamics::{Discretization, PhysicalParameters};
use nalgebra::{Vector2, Vector4};

fn settings(mode: Mode, h: f64) -> Settings {
    Settings {
        mode,
        gains: Gains::PAPER,
        reference: Reference::PAPER,
        nominal: PhysicalParameters::PAPER.nondimensional(),
        nominal_omega_z: 0.1,
        sample_period: h,
        implicit: true,
        memory: fractional::MemoryChoice::Full,
    }
}

fn law(settings: Settings, capacity: usize) -> Result<Law, String> {
    Law::new(settings, Law::factory(&settings)?, capacity)
}

struct Run {
    t: Vec<f64>,
    e: Vec<Vector2<f64>>,
    s: Vec<Vector2<f64>>,
    u: Vec<Vector2<f64>>,
}

/// The law against the exact zero-order-hold plant, stopped early if u leaves 1e12.
fn simulate(settings: Settings, stop: f64) -> Run {
    simulate_disturbed(settings, stop, Vector2::zeros(), Vector2::zeros())
}

/// The same with a constant disturbance E on the plant and the estimate E_hat given to the law.
fn simulate_disturbed(settings: Settings, stop: f64, disturbance: Vector2<f64>, estimate: Vector2<f64>) -> Run {
    let h = settings.sample_period;
    let plant = Discretization::new(PhysicalParameters::PAPER.nondimensional(), 0.1, h).unwrap();
    let mut law = law(settings, (stop / h) as usize + 1).unwrap();
    let mut z = Vector4::new(0.5, 0.5, 0.0, 0.0);
    let mut run = Run { t: vec![], e: vec![], s: vec![], u: vec![] };
    let n = (stop / h).round() as usize;
    for k in 0..=n {
        let t = k as f64 * h;
        let m = Measurement { q: Vector2::new(z[0], z[1]), v: Vector2::new(z[2], z[3]), disturbance: estimate };
        let sample = law.evaluate(t, &m);
        run.t.push(t);
        run.e.push(sample.e);
        run.s.push(sample.s);
        run.u.push(sample.u);
        if sample.u.amax() > 1e12 || k == n {
            break;
        }
        law.commit(&sample);
        z = plant.advance(&z, &(sample.u + disturbance));
    }
    run
}

#[test]
fn the_first_samples_s_is_the_velocity_error() {
    let s = Reference::PAPER.at(0.0);
    assert_eq!(s[0], Vector2::zeros());
    let law = law(settings(Mode::Fosmc, 1e-3), 0).unwrap();
    // e = q - q_d at t = 0 with q = (-0.5, 0.5): the integral term starts at zero and the first sample's
    // s is the velocity error alone.
    let m = Measurement { q: Vector2::new(-0.5, 0.5), v: Vector2::zeros(), disturbance: Vector2::zeros() };
    let first = law.evaluate(0.0, &m);
    assert_eq!(first.s, -Reference::PAPER.at(0.0)[1]);
}

/// With the nominal model equal to the plant, u_eq cancels the dynamics and ds/dt = -K_s s: the
/// sliding variable decays as s(0) exp(-K_s t), up to the O(h) error of the sampled evaluation.
#[test]
fn fosmc_obeys_the_reaching_law() {
    for h in [1e-3, 1e-4] {
        let run = simulate(settings(Mode::Fosmc, h), 0.5);
        let s0 = run.s[0];
        let mut worst: f64 = 0.0;
        for (t, s) in run.t.iter().zip(&run.s) {
            let expected = s0 * (-Gains::PAPER.k_s * t).exp();
            worst = worst.max((s - expected).amax());
        }
        eprintln!("reaching law, h = {h}: max |s - s0 exp(-K_s t)| = {worst:e}");
        assert!(worst < 60.0 * h * s0.amax(), "h = {h}: |s - s0 exp(-K_s t)| reaches {worst}");
    }
}

/// A disturbance the law is told (E_hat = E) is compensated exactly, in u_eq and in the one-step
/// prediction: the reaching law holds as without it. Untold (E_hat = 0), it shows in s, bounded by the
/// correction of the prediction.
#[test]
fn a_known_disturbance_is_compensated() {
    let h = 1e-4;
    let e = Vector2::new(30.0, -20.0);
    let worst = |run: &Run| {
        let s0 = run.s[0];
        run.t.iter().zip(&run.s).map(|(t, s)| (s - s0 * (-Gains::PAPER.k_s * t).exp()).amax()).fold(0.0, f64::max)
    };
    let undisturbed = worst(&simulate(settings(Mode::Fosmc, h), 0.2));
    let told = worst(&simulate_disturbed(settings(Mode::Fosmc, h), 0.2, e, e));
    let untold = worst(&simulate_disturbed(settings(Mode::Fosmc, h), 0.2, e, Vector2::zeros()));
    eprintln!("reaching law under E: {undisturbed:e} undisturbed, {told:e} with E_hat = E, {untold:e} with E_hat = 0");
    // Measured 3.6e-3 in both, equal to 4e-13.
    assert!((told - undisturbed).abs() <= 1e-9, "told {told:e} against {undisturbed:e}");
    assert!(untold > 10.0 * told, "untold {untold:e} against told {told:e}");
    // The last observed prediction error corrects the implicit solve, so an untold constant E is learnt
    // after one sample: measured 12 with the correction, 1.0e4 with it removed.
    assert!(untold < 100.0, "untold {untold:e}: the prediction-error correction must learn a constant E");
}

/// Taken from past samples only, D^mu e feeds u back into itself with gain -alpha h^-q per step.
#[test]
fn explicit_top_order_diverges_as_predicted() {
    for h in [1e-3, 1e-4] {
        let mut s = settings(Mode::FosmcStc, h);
        s.implicit = false;
        let run = simulate(s, 0.05);
        assert!(run.u.last().unwrap().amax() > 1e12, "h = {h}: the explicit law must blow up");
        let predicted = Gains::PAPER.alpha * h.powf(-(Gains::PAPER.mu - 2.0));
        let n = run.u.len();
        let ratio = run.u[n - 1][0] / run.u[n - 2][0];
        eprintln!("explicit, h = {h}: u grows by {ratio} per step; predicted -{predicted}");
        assert!(ratio < 0.0, "the growth alternates in sign");
        // Measured 1.2 % above the prediction at h = 1e-3: the lower orders and the lagged sums also
        // feed u back, which the latest term's gain alone leaves out.
        assert!(
            (ratio.abs() / predicted - 1.0).abs() < 0.03,
            "h = {h}: growth {ratio} per step, predicted -{predicted}"
        );
    }
}

/// The implicit law converges at first order in h toward a fine-step reference.
#[test]
fn implicit_law_converges_at_first_order() {
    let stop = 1.0;
    let at_end = |settings: Settings| {
        let run = simulate(settings, stop);
        assert!((run.t.last().unwrap() - stop).abs() < 1e-9);
        *run.e.last().unwrap()
    };
    // The fine reference with the exponential-sum memory (O(n), not FullGl's O(n^2)): its 1e-12 weight
    // error is far below the differences measured here.
    let soe = fractional::MemoryChoice::SumOfExponentials {
        tolerance: 1e-12,
        horizon: 40_002,
        method: fractional::SoeMethod::Trapezoidal,
    };
    let reference = at_end(Settings { memory: soe, ..settings(Mode::FosmcStc, 2.5e-5) });
    let at_end = |h: f64| at_end(settings(Mode::FosmcStc, h));
    let errors: Vec<f64> = [4e-4, 2e-4, 1e-4].iter().map(|&h| (at_end(h) - reference).amax()).collect();
    eprintln!("implicit: |e(1) - e_ref(1)| at h = 4e-4, 2e-4, 1e-4: {errors:?}");
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!((1.6..2.6).contains(&ratio), "errors {errors:?}: halving h must halve the error");
    }
}

#[test]
fn the_paper_gains_are_checked() {
    let mut g = Gains::PAPER;
    assert!(g.check().is_ok());
    g.mu = 3.2;
    assert!(g.check().is_err());
    let mut s = settings(Mode::Fosmc, 1e-4);
    s.sample_period = 0.0;
    assert!(law(s, 0).is_err());
}

/// The super-twisting terms of eq. (23) against hand-computed values. With the explicit top order,
/// u = rest - alpha D^mu e, and rest holds -k_1 sig(e)^(r/(2m)) - k_2 int sign(e) dt: for the same
/// measurements, switching k_1 or k_2 on changes u by exactly those terms. e_y < 0 exercises sig on a
/// negative error; the trapezoid integral of a constant sign from the first sample is n h sign(e).
#[test]
fn stc_terms_match_hand_computed_values() {
    let h = 1e-3;
    let run = |k_1: f64, k_2: f64| {
        let mut s = settings(Mode::FosmcStc, h);
        s.implicit = false;
        s.gains.k_1 = k_1;
        s.gains.k_2 = k_2;
        let mut law = law(s, 16).unwrap();
        let m = Measurement { q: Vector2::new(3.0, -3.0), v: Vector2::new(0.5, -0.25), disturbance: Vector2::zeros() };
        (0..6)
            .map(|k| {
                let sample = law.evaluate(k as f64 * h, &m);
                law.commit(&sample);
                sample
            })
            .collect::<Vec<_>>()
    };
    let (base, with_k1, with_k2) = (run(0.0, 0.0), run(20.0, 0.0), run(0.0, 20.0));
    let half_exponent = 1.5 / 1.25 / 2.0;
    for n in 0..6 {
        let e = base[n].e;
        assert!(e[0] > 0.0 && e[1] < 0.0, "{e:?}");
        let k1_term = Vector2::new(-20.0 * e[0].powf(half_exponent), 20.0 * (-e[1]).powf(half_exponent));
        let k2_term = Vector2::new(-20.0 * n as f64 * h, 20.0 * n as f64 * h);
        for (got, expected, what) in
            [(with_k1[n].u - base[n].u, k1_term, "k_1"), (with_k2[n].u - base[n].u, k2_term, "k_2")]
        {
            for i in 0..2 {
                let tolerance = 1e-12 * (1.0 + base[n].u[i].abs());
                assert!(
                    (got[i] - expected[i]).abs() <= tolerance,
                    "sample {n}, {what}, axis {i}: {} vs {}",
                    got[i],
                    expected[i]
                );
            }
        }
    }
}

/// sign(0) = 0 in the k_2 integral (trapezoid rule over the samples so far): an error that is exactly
/// zero at a sample adds nothing. With q = q_d(0) = 0 the first sample's error is zero, so the k_2 term
/// after two samples is -k_2 h/2 (0 + sign e_1), after three -k_2 h/2 (0 + 2 sign e_1 + sign e_2).
#[test]
fn the_integral_of_sign_adds_nothing_for_a_zero_error() {
    let h = 1e-3;
    let run = |k_2: f64| {
        let mut s = settings(Mode::FosmcStc, h);
        s.implicit = false;
        s.gains.k_1 = 0.0;
        s.gains.k_2 = k_2;
        let mut law = law(s, 16).unwrap();
        let m = Measurement { q: Vector2::zeros(), v: Vector2::zeros(), disturbance: Vector2::zeros() };
        (0..3)
            .map(|k| {
                let sample = law.evaluate(k as f64 * h, &m);
                law.commit(&sample);
                sample
            })
            .collect::<Vec<_>>()
    };
    let (base, with_k2) = (run(0.0), run(20.0));
    assert_eq!(base[0].e, Vector2::zeros(), "the reference starts at zero");
    let sign = |n: usize| base[n].e.map(|c| c.signum());
    assert!(sign(1).iter().chain(sign(2).iter()).all(|s| s.abs() == 1.0), "later errors are not zero");
    for (n, integral) in [(1, sign(1) * (h / 2.0)), (2, (sign(1) * 2.0 + sign(2)) * (h / 2.0))] {
        let got = with_k2[n].u - base[n].u;
        let expected = -20.0 * integral;
        assert!(
            (got - expected).abs().max() <= 1e-12 * (1.0 + base[n].u.abs().max()),
            "sample {n}: {got} vs {expected}"
        );
    }
}

/// The gains' domain: 2 < mu < 3 open at both ends, exponents strictly positive, gains not negative.
#[test]
fn gain_checks_hold_at_their_bounds() {
    let with = |f: &dyn Fn(&mut Gains)| {
        let mut g = Gains::PAPER;
        f(&mut g);
        g.check()
    };
    assert!(with(&|g| g.mu = 3.0).is_err() && with(&|g| g.mu = 2.0).is_err());
    assert!(with(&|g| g.mu = 2.999).is_ok() && with(&|g| g.mu = 2.001).is_ok());
    assert!(with(&|g| g.exponent_m = 0.0).is_err() && with(&|g| g.exponent_r = 0.0).is_err());
    assert!(with(&|g| g.exponent_m = 1e-9).is_ok());
    assert!(with(&|g| g.k_2 = 0.0).is_ok() && with(&|g| g.k_2 = -1e-300).is_err());
}

/// GRID_TOLERANCE's reason: a master that sums a step of 1e-4 for 1e7 steps (OMSimulator's way) drifts
/// from the grid instants k h by 1.8e-3 periods (measured), five times less than the tolerance, so each
/// of its points is still recognized as its sample.
#[test]
fn a_summing_master_stays_within_the_grid_tolerance() {
    let h = 1e-4;
    let mut summed = 0.0f64;
    let mut worst: f64 = 0.0;
    for k in 1..=10_000_000u64 {
        summed += h;
        let instant = super::grid_instant(0.0, k, h);
        worst = worst.max((summed - instant).abs() / h);
        assert!(super::on_grid(summed, instant, h), "step {k}: {summed} is off the grid instant {instant}");
    }
    assert!(worst > 1e-3 && worst < super::GRID_TOLERANCE / 5.0, "drift {worst:e} periods");
}

fn memory_values(mode: i32, sample_period: f64) -> fmi2_framework::Values {
    let mut v = fmi2_framework::Values::from_start(super::description());
    v.set_integer(super::Var::MemoryMode, mode);
    v.set_real(super::Var::SamplePeriod, sample_period);
    v
}

/// From start to stop at sample period h the law takes the samples k = 0 ..= N, N = (stop - start) / h:
/// the SoeGl design must cover lags up to N, with at most two samples of margin for the rounding of N.
#[test]
fn the_memory_horizon_covers_the_experiment() {
    let h = 1e-4;
    for (start, lags) in [(0.0, 1000.0), (5.0, 1000.0), (-3.0, 250.0)] {
        let stop = start + lags * h;
        match super::memory_choice(&memory_values(2, h), start, Some(stop)).unwrap() {
            fractional::MemoryChoice::SumOfExponentials { horizon, .. } => {
                let needed = lags as usize + 1;
                assert!(
                    (needed..=needed + 2).contains(&horizon),
                    "start {start}: horizon {horizon} for {needed} samples"
                );
            }
            other => panic!("{other:?}"),
        }
    }
}

/// memory = 2 and 4 are the same exponential-sum memory for the same tolerance and horizon, designed by
/// the trapezoidal rule or reduced by balanced truncation; any other number is refused, naming the four.
#[test]
fn the_memory_numbers_choose_the_design() {
    let h = 1e-4;
    let choice = |mode| super::memory_choice(&memory_values(mode, h), 0.0, Some(1.0));
    let design = |mode| match choice(mode).unwrap() {
        fractional::MemoryChoice::SumOfExponentials { tolerance, horizon, method } => (tolerance, horizon, method),
        other => panic!("{other:?}"),
    };
    let (trapezoidal, balanced) = (design(2), design(4));
    assert_eq!((trapezoidal.0, trapezoidal.1), (balanced.0, balanced.1));
    assert_eq!((trapezoidal.2, balanced.2), (fractional::SoeMethod::Trapezoidal, fractional::SoeMethod::Balanced));
    for refused in [0, 5] {
        let why = choice(refused).unwrap_err();
        assert!(why.contains("4 (SoeGlBalanced)"), "{why}");
    }
}

/// FullGl holds at most MAX_FULL_SAMPLES samples: an experiment of exactly that many is accepted, one more
/// is refused. With h = 1 the count is exact: N + 1 samples and one of margin.
#[test]
fn full_memory_takes_exactly_its_limit() {
    let limit = super::MAX_FULL_SAMPLES as f64;
    let choice = |stop: f64| super::memory_choice(&memory_values(1, 1.0), 0.0, Some(stop));
    assert_eq!(choice(limit - 2.0), Ok(fractional::MemoryChoice::Full));
    let refused = choice(limit - 1.0).unwrap_err();
    assert!(refused.contains("at most 1000000") && refused.contains("has 1000001"), "{refused}");
}

/// With no reference to follow the law has no clock of its own: started at t0 = 5 it gives what it gives
/// started at 0 for the same measurements (eq. 11's operators run from the first sample, and the Taylor
/// start e(t0) + w(t0) (t - t0) subtracted from e moves with t0), up to the rounding of t - t0.
#[test]
fn without_a_reference_the_law_is_invariant_under_a_shift_of_time() {
    let h = 1e-3;
    let mut s = settings(Mode::FosmcStc, h);
    s.reference = Reference { x_amplitude: 0.0, x_frequency: 4.17, y_amplitude: 0.0, y_frequency: 5.11 };
    let run = |t0: f64| {
        let mut law = law(s, 64).unwrap();
        (0..40)
            .map(|k| {
                let m = Measurement {
                    q: Vector2::new(0.5 + 0.02 * k as f64, -0.3 + 0.001 * (k * k) as f64),
                    v: Vector2::new(0.4 - 0.01 * k as f64, 0.2),
                    disturbance: Vector2::zeros(),
                };
                let sample = law.evaluate(t0 + k as f64 * h, &m);
                law.commit(&sample);
                (sample.u, sample.s)
            })
            .collect::<Vec<_>>()
    };
    let (at_zero, shifted) = (run(0.0), run(5.0));
    for (k, ((u0, s0), (u5, s5))) in at_zero.iter().zip(&shifted).enumerate() {
        // t - t0 rounds to 5e-16 relative at t = 5: u, of order 1e5 here through h^-q, keeps 1e-9 of it.
        assert!((u0 - u5).amax() <= 1e-9 * (1.0 + u0.amax()), "sample {k}: u {u0:?} vs {u5:?}");
        assert!((s0 - s5).amax() <= 1e-9 * (1.0 + s0.amax()), "sample {k}: s {s0:?} vs {s5:?}");
    }
}

/// A restored state's sample count must be a whole, non-negative number: 2.5 samples, -1 or 1e15 are a
/// damaged state, refused with the count named, not rounded to a count that happens to fit.
#[test]
fn a_restored_sample_count_must_be_a_count() {
    let s = settings(Mode::FosmcStc, 1e-3);
    let mut law = law(s, 16).unwrap();
    let m = Measurement { q: Vector2::new(0.5, 0.5), v: Vector2::zeros(), disturbance: Vector2::zeros() };
    for k in 0..2 {
        let sample = law.evaluate(k as f64 * 1e-3, &m);
        law.commit(&sample);
    }
    let mut out = fmi2_framework::StateWriter::new();
    law.write_state(&mut out);
    let bytes = out.into_bytes();
    let with_count = |count: f64| {
        let mut input = fmi2_framework::StateReader::new(&bytes);
        let mut scalars = input.f64s().unwrap();
        scalars[0] = count;
        let mut out = fmi2_framework::StateWriter::new();
        out.f64s(&scalars);
        for _ in 0..6 {
            out.f64s(&input.f64s().unwrap());
        }
        let bytes = out.into_bytes();
        let mut restored = law_of(s);
        restored.read_state(&mut fmi2_framework::StateReader::new(&bytes)).map(|_| restored.samples())
    };
    assert_eq!(with_count(2.0), Ok(2), "the state as written");
    for damaged in [2.5, -1.0, 1e15, f64::NAN] {
        let err = with_count(damaged).unwrap_err();
        assert!(err.contains("is not a count"), "{damaged}: {err}");
    }
}

fn law_of(s: Settings) -> Law {
    law(s, 0).unwrap()
}

/// A sample whose reference comes from the memo of the evaluation before is, bit for bit, the sample of
/// the same law with the reference computed anew; at h = 1e-4 from t = 0 the memo serves most samples.
#[test]
fn the_reference_memo_changes_no_bit() {
    let h = 1e-4;
    let settings = Settings { memory: fractional::MemoryChoice::Short { length: 64 }, ..settings(Mode::FosmcStc, h) };
    let mut law = law(settings, 0).unwrap();
    let plant = Discretization::new(PhysicalParameters::PAPER.nondimensional(), 0.1, h).unwrap();
    let mut z = Vector4::new(0.5, 0.5, 0.0, 0.0);
    let mut served = 0;
    for k in 0..2_000 {
        let t = k as f64 * h;
        let m = Measurement { q: Vector2::new(z[0], z[1]), v: Vector2::new(z[2], z[3]), disturbance: Vector2::zeros() };
        let (fresh, memo_serves) = law.without_reference_memo(t);
        let sample = law.evaluate(t, &m);
        assert_eq!(format!("{sample:?}"), format!("{:?}", fresh.evaluate(t, &m)), "sample {k}");
        served += memo_serves as usize;
        law.commit(&sample);
        z = plant.advance(&z, &sample.u);
    }
    assert!(served > 1_000, "the memo served {served} of 2,000 samples");
}
