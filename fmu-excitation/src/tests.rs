use super::*;
use fmi2_framework::Instance;
use fmi2_framework::logger::Logger;
use fmi2_framework::model_description::BaseType;

fn excitation(integers: &[(Var, i32)], reals: &[(Var, f64)]) -> Instance<GyroscopeExcitation> {
    let logger = Logger::new(None, std::ptr::null_mut(), "test", false, &description().info.log_categories);
    let mut e = Instance::new(logger, None, fmi2_framework::Interface::CoSimulation);
    e.setup_experiment(None, 0.0, None).unwrap();
    e.enter_initialization().unwrap();
    let (vrs, ks): (Vec<u32>, Vec<i32>) = integers.iter().map(|&(v, k)| (u32::from(v), k)).unzip();
    e.set_integers(&vrs, &ks).unwrap();
    let (vrs, xs): (Vec<u32>, Vec<f64>) = reals.iter().map(|&(v, x)| (u32::from(v), x)).unzip();
    e.set_reals(&vrs, &xs).unwrap();
    e.exit_initialization().unwrap();
    e
}

/// The outputs at each communication point of a run with the given steps.
fn trace(e: &mut Instance<GyroscopeExcitation>, steps: &[f64]) -> Vec<[f64; 3]> {
    let vrs = [Var::OmegaZ.into(), Var::Ex.into(), Var::Ey.into()];
    let mut t = 0.0;
    let mut rows = Vec::new();
    for &h in steps {
        let mut out = [0.0; 3];
        e.get(BaseType::Real, &vrs, &mut out, |v, i| v.reals[i]).unwrap();
        rows.push(out);
        e.do_step(t, h).unwrap();
        t += h;
    }
    rows
}

#[test]
fn the_defaults_are_the_papers_constant_rate_and_no_disturbance() {
    let mut e = excitation(&[], &[]);
    for row in trace(&mut e, &[0.5; 4]) {
        assert_eq!(row, [0.1, 0.0, 0.0]);
    }
}

#[test]
fn a_step_switches_at_its_start_time() {
    let mut e = excitation(
        &[(Var::ExShape, Shape::Step as i32)],
        &[(Var::ExOffset, -1.0), (Var::ExAmplitude, 3.0), (Var::ExStartTime, 0.25)],
    );
    let rows = trace(&mut e, &[0.125; 4]);
    let e_x: Vec<f64> = rows.iter().map(|r| r[1]).collect();
    assert_eq!(e_x, [-1.0, -1.0, 2.0, 2.0], "t = 0, 0.125, 0.25, 0.375");
}

#[test]
fn a_sine_is_offset_plus_amplitude_sin_of_frequency_t_plus_phase() {
    let mut e = excitation(
        &[(Var::EyShape, Shape::Sine as i32)],
        &[(Var::EyOffset, 0.5), (Var::EyAmplitude, 2.0), (Var::EyFrequency, 3.0), (Var::EyPhase, 0.25)],
    );
    for (k, row) in trace(&mut e, &[0.1; 20]).iter().enumerate() {
        let t = k as f64 * 0.1;
        let expected = 0.5 + 2.0 * (3.0 * t + 0.25).sin();
        assert!((row[2] - expected).abs() <= 1e-14, "t = {t}: {} vs {expected}", row[2]);
    }
}

#[test]
fn noise_depends_on_the_seed_only_and_has_its_rms() {
    let noise = |seed: i32, steps: &[f64]| {
        let mut e = excitation(
            &[(Var::OmegaZShape, Shape::Noise as i32), (Var::OmegaZSeed, seed)],
            &[(Var::OmegaZOffset, 0.0), (Var::OmegaZAmplitude, 0.3), (Var::OmegaZFrequency, 50.0)],
        );
        trace(&mut e, steps).iter().map(|r| r[0]).collect::<Vec<f64>>()
    };
    // Steps that are binary fractions keep the summed times exact, so both patterns meet at the same t.
    let fine = noise(7, &vec![1.0 / 64.0; 20_001]);
    assert_eq!(fine, noise(7, &vec![1.0 / 64.0; 20_001]), "the same seed, the same signal");
    assert_ne!(fine, noise(8, &vec![1.0 / 64.0; 20_001]), "another seed, another signal");
    let coarse = noise(7, &vec![0.25; 1251]);
    for (k, x) in coarse.iter().enumerate() {
        assert_eq!(
            x.to_bits(),
            fine[16 * k].to_bits(),
            "t = {}: the value depends on t only, not on the steps",
            0.25 * k as f64
        );
    }
    let rms = (fine.iter().map(|x| x * x).sum::<f64>() / fine.len() as f64).sqrt();
    assert!((rms - 0.3).abs() < 0.03, "RMS over 312 time units {rms} vs the amplitude 0.3");
}

#[test]
fn noise_holds_no_frequency_above_its_band() {
    // A discrete Fourier sum at a frequency above the band averages out; one inside it does not.
    let mut e = excitation(&[(Var::ExShape, Shape::Noise as i32)], &[(Var::ExAmplitude, 1.0), (Var::ExFrequency, 5.0)]);
    let h = 0.01;
    let x: Vec<f64> = trace(&mut e, &vec![h; 100_000]).iter().map(|r| r[1]).collect();
    let power = |w: f64| {
        let (c, s) = x.iter().enumerate().fold((0.0, 0.0), |(c, s), (k, v)| {
            let (sin, cos) = (w * k as f64 * h).sin_cos();
            (c + v * cos, s + v * sin)
        });
        (c * c + s * s) / (x.len() as f64).powi(2)
    };
    let inside: f64 = (1..50).map(|i| power(0.1 * i as f64)).fold(0.0, f64::max);
    let outside: f64 = (0..20).map(|i| power(8.0 + 0.37 * i as f64)).fold(0.0, f64::max);
    assert!(outside < 1e-3 * inside, "power above the band {outside:e}, inside {inside:e}");
}

#[test]
fn a_tuned_amplitude_takes_effect_at_the_next_point() {
    let mut e = excitation(&[(Var::ExShape, Shape::Step as i32)], &[(Var::ExAmplitude, 1.0)]);
    assert_eq!(trace(&mut e, &[0.1])[0][1], 1.0);
    e.set_reals(&[Var::ExAmplitude.into()], &[4.0]).unwrap();
    let mut out = [0.0];
    e.get(BaseType::Real, &[Var::Ex.into()], &mut out, |v, i| v.reals[i]).unwrap();
    assert_eq!(out[0], 4.0);
}

/// The Kolmogorov-Smirnov statistic of samples against the uniform distribution on [0, 1).
fn ks_uniform(mut samples: Vec<f64>) -> f64 {
    samples.sort_by(f64::total_cmp);
    let n = samples.len() as f64;
    samples.iter().enumerate().fold(0.0, |d: f64, (i, &x)| d.max((i as f64 + 1.0) / n - x).max(x - i as f64 / n))
}

/// The drawn quantities follow their stated distribution: in w_i = frequency (i + r_i) / N the r_i, and
/// the phases phi_i / (2 pi), are uniform on [0, 1) (Kolmogorov-Smirnov over 50 seeds, 3,200 draws each,
/// at the 1 % level: D below 1.63 / sqrt(n)); a constant or a skewed draw fails it.
#[test]
fn the_noise_draws_are_uniform() {
    let (mut offsets, mut phases) = (Vec::new(), Vec::new());
    for seed in 0..50 {
        let mut v = Values::from_start(description());
        v.set_integer(Var::ExShape, Shape::Noise as i32);
        v.set_integer(Var::ExSeed, seed);
        v.set_real(Var::ExFrequency, 8.0);
        let parameters = [
            Var::ExShape,
            Var::ExOffset,
            Var::ExAmplitude,
            Var::ExFrequency,
            Var::ExPhase,
            Var::ExStartTime,
            Var::ExSeed,
        ];
        let Signal::Noise { components, .. } = Signal::from_values(&v, &parameters).unwrap() else {
            panic!("a noise signal")
        };
        assert_eq!(components.len(), NOISE_COMPONENTS);
        for (i, (w, phi)) in components.iter().enumerate() {
            offsets.push(w * NOISE_COMPONENTS as f64 / 8.0 - i as f64);
            phases.push(phi / std::f64::consts::TAU);
        }
    }
    let critical = 1.63 / (offsets.len() as f64).sqrt();
    for (what, draws) in [("frequency offsets r_i", &offsets), ("phases", &phases)] {
        assert!(draws.iter().all(|x| (0.0..1.0).contains(x)), "{what} in [0, 1)");
        let d = ks_uniform(draws.clone());
        assert!(d < critical, "{what}: D = {d} against {critical}");
    }
    // The test itself tells a skewed draw (r^2) and a constant one from uniform ones.
    assert!(ks_uniform(offsets.iter().map(|r| r * r).collect()) > critical);
    assert!(ks_uniform(vec![0.5; offsets.len()]) > critical);
}

/// Two seeds give two different signals on every axis; one seed on one axis leaves the others alone.
#[test]
fn two_seeds_give_different_signals_on_every_axis() {
    let axes = [
        (0, Var::OmegaZShape, Var::OmegaZSeed, Var::OmegaZAmplitude),
        (1, Var::ExShape, Var::ExSeed, Var::ExAmplitude),
        (2, Var::EyShape, Var::EySeed, Var::EyAmplitude),
    ];
    for (column, shape, seed, amplitude) in axes {
        let run = |s: i32| {
            let mut e = excitation(&[(shape, Shape::Noise as i32), (seed, s)], &[(amplitude, 0.2)]);
            trace(&mut e, &vec![0.05; 400])
        };
        let (one, two) = (run(1), run(2));
        let differing = one.iter().zip(&two).filter(|(a, b)| a[column] != b[column]).count();
        assert!(differing > 390, "axis {column}: {differing} of 400 points differ");
        for other in (0..3).filter(|&c| c != column) {
            assert!(one.iter().zip(&two).all(|(a, b)| a[other] == b[other]), "axis {column}'s seed moves axis {other}");
        }
    }
}
