//! The FOSMC (eq. 15) and FOSMC+STC (eqs. 22-23) laws as a sampled-data controller.
//!
//! What the continuous-time law means when it runs on samples t_k = t_0 + k h:
//! - e^(r/m) is the sign-preserving sig(e)^(r/m) = sign(e) |e|^(r/m); the even reading |e|^(r/m) would
//!   make the integral term of s non-restoring.
//! - Orders: with q = mu - 2 in (0, 1) and f = e - e(0) - w(0) (t - t0), D^(mu-2) e is the order-q GL sum
//!   of f, D^(mu-1) e the order-q sum of f' = w - w(0) (the measured velocity error), and D^mu e the
//!   order-q sum of f'' (the acceleration error). Subtracting the known Taylor start (e(0), w(0)) is the
//!   Caputo-type start: raw GL of a signal with e(0) != 0 carries a t^(-mu) singularity, and u would be
//!   of order 1e8 at the first sample. Subtracting the same start for every order keeps each term of
//!   u_eq the time derivative of its term in s, which eq. (13) needs; subtracting only e(0) in D^(mu-2) e
//!   leaves beta w(0) t^-q / Gamma(1 - q) in ds/dt and s drifts far from the reaching law.
//! - The law is improper: D^mu e holds the order-q sum of the current acceleration, which depends on u
//!   itself. Taken from past samples only, the loop diverges for every h: u_k ~ -alpha h^-q u_(k-1).
//!   So the current interval's acceleration is predicted with the nominal model over the sample period
//!   (exact zero-order hold), corrected by the one-step prediction error last observed, and the 2x2
//!   linear system that results is solved for u.
//! - The integrals of sig(e)^(r/m) and sign(e) use the trapezoid rule over the samples.

use crate::powers::{Exponents, powers};
use fmi2_framework::types::number;
use fmi2_framework::{StateReader, StateWriter};
use fractional::{GlMemory, Memory, MemoryChoice, MemoryFactory};
use gyroscope_dynamics::{Coefficients, Discretization};
use nalgebra::{Matrix2, Matrix2x4, Vector2, Vector4};
use std::cell::Cell;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Fosmc = 1,
    FosmcStc = 2,
}

/// The desired trajectory q_d = [A_x sin(w_x t), A_y sin(w_y t)].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    pub x_amplitude: f64,
    pub x_frequency: f64,
    pub y_amplitude: f64,
    pub y_frequency: f64,
}

impl Reference {
    pub const PAPER: Reference = Reference { x_amplitude: 1.0, x_frequency: 4.17, y_amplitude: 1.2, y_frequency: 5.11 };

    /// Position, velocity and acceleration at t.
    pub fn at(&self, t: f64) -> [Vector2<f64>; 3] {
        self.at_phases(self.phases(t))
    }

    /// The sines and cosines of both axes at t, which are all of `at` that costs.
    fn phases(&self, t: f64) -> [f64; 4] {
        let (sx, cx) = libm::sincos(self.x_frequency * t);
        let (sy, cy) = libm::sincos(self.y_frequency * t);
        [sx, cx, sy, cy]
    }

    fn at_phases(&self, [sx, cx, sy, cy]: [f64; 4]) -> [Vector2<f64>; 3] {
        let (ax, wx, ay, wy) = (self.x_amplitude, self.x_frequency, self.y_amplitude, self.y_frequency);
        [
            Vector2::new(ax * sx, ay * sy),
            Vector2::new(ax * wx * cx, ay * wy * cy),
            Vector2::new(-ax * wx * wx * sx, -ay * wy * wy * sy),
        ]
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    pub alpha: f64,
    pub beta: f64,
    pub gamma: f64,
    pub k_s: f64,
    pub mu: f64,
    /// The exponent of sig(e)^(r/m) is exponent_r / exponent_m.
    pub exponent_r: f64,
    pub exponent_m: f64,
    pub k_1: f64,
    pub k_2: f64,
}

impl Gains {
    /// Section V of the paper.
    pub const PAPER: Gains = Gains {
        alpha: 40.0,
        beta: 50.0,
        gamma: 60.0,
        k_s: 10.0,
        mu: 2.5,
        exponent_r: 1.5,
        exponent_m: 1.25,
        k_1: 20.0,
        k_2: 20.0,
    };

    pub fn check(&self) -> Result<(), String> {
        if !(self.mu > 2.0 && self.mu < 3.0) {
            return Err(format!(
                "mu = {} must lie in (2, 3): the surface uses D^(mu-1) and D^(mu-2) with 0 < mu - 2 < 1",
                number(self.mu)
            ));
        }
        if !(self.exponent_r > 0.0 && self.exponent_m > 0.0) {
            return Err(format!(
                "exponent_r = {} and exponent_m = {} must be positive",
                number(self.exponent_r),
                number(self.exponent_m)
            ));
        }
        for (name, g) in [
            ("alpha", self.alpha),
            ("beta", self.beta),
            ("gamma", self.gamma),
            ("K_s", self.k_s),
            ("k_1", self.k_1),
            ("k_2", self.k_2),
        ] {
            if g < 0.0 {
                return Err(format!("{name} = {} must not be negative", number(g)));
            }
        }
        Ok(())
    }
}

/// Everything that defines the law; fixed once the controller is initialized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub mode: Mode,
    pub gains: Gains,
    pub reference: Reference,
    /// The plant model the equivalent control and the prediction use.
    pub nominal: Coefficients,
    pub nominal_omega_z: f64,
    pub sample_period: f64,
    /// Solve the top-order term implicitly (true) or take it from past samples only (false, diverges).
    pub implicit: bool,
    pub memory: MemoryChoice,
}

/// What the controller measures at a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    pub q: Vector2<f64>,
    pub v: Vector2<f64>,
    /// The disturbance estimate for the -E term of u_eq.
    pub disturbance: Vector2<f64>,
}

/// The law evaluated at one sample, before it is committed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub u: Vector2<f64>,
    pub s: Vector2<f64>,
    pub e: Vector2<f64>,
    pub q_d: Vector2<f64>,
    sig_e: Vector2<f64>,
    sign_e: Vector2<f64>,
    t: f64,
    f: Vector2<f64>,
    w: Vector2<f64>,
    /// The acceleration error observed over the previous interval.
    observed: Option<Vector2<f64>>,
    /// The nominal model's acceleration error for the coming interval with this u, uncorrected.
    prediction: Vector2<f64>,
    integral_sig: Vector2<f64>,
    integral_sign: Vector2<f64>,
}

/// What the last committed sample leaves for the next one.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Previous {
    e: Vector2<f64>,
    /// sig(e)^(r/m) and sign(e) at that sample, for the trapezoid rule.
    sig_e: Vector2<f64>,
    sign_e: Vector2<f64>,
    w: Vector2<f64>,
    prediction: Vector2<f64>,
    integral_sig: Vector2<f64>,
    integral_sign: Vector2<f64>,
}

/// The exponents of `sigs`: r/m and r/2m for each axis.
fn sig_exponents(gains: &Gains) -> Exponents {
    let p = gains.exponent_r / gains.exponent_m;
    Exponents::new([p, p, p / 2.0, p / 2.0])
}

/// sig(x)^p and sig(x)^(p/2), where sig(x)^p = sign(x) |x|^p component by component: the four powers
/// in one pass (`powers`), each with the bits of `libm::pow`.
fn sigs(x: Vector2<f64>, exponents: &Exponents) -> [Vector2<f64>; 2] {
    let [a, b] = [x[0].abs(), x[1].abs()];
    let [a_p, b_p, a_half, b_half] = powers([a, b, a, b], exponents);
    let signed = |a, b| Vector2::new(x[0].signum() * a, x[1].signum() * b);
    [signed(a_p, b_p), signed(a_half, b_half)]
}

fn sign(x: Vector2<f64>) -> Vector2<f64> {
    x.map(|c| {
        if c > 0.0 {
            1.0
        } else if c < 0.0 {
            -1.0
        } else {
            0.0
        }
    })
}

#[derive(Clone, Debug)]
pub struct Law {
    pub settings: Settings,
    velocity_map: (Matrix2x4<f64>, Matrix2<f64>),
    /// (I + alpha h^-q Gamma_v / h)^-1, the implicit solve.
    solve: Matrix2<f64>,
    scale: f64,
    /// The exponents of sig(e)^(r/m) and sig(e)^(r/2m), as `sigs` takes them.
    sig_exponents: Exponents,
    /// Per axis: GL memories of e - e(0), of w - w(0) and of the acceleration error.
    factory: MemoryFactory,
    position: [GlMemory; 2],
    velocity: [GlMemory; 2],
    acceleration: [GlMemory; 2],
    /// A time and the reference's phases there (`Reference::phases`), the last evaluation's t + h: a pure
    /// function's memo, right whatever the law's state.
    reference_memo: Cell<(f64, [f64; 4])>,
    /// e(t0), w(t0) and t0 of the first committed sample.
    start: Option<(Vector2<f64>, Vector2<f64>, f64)>,
    previous: Option<Previous>,
    samples: u64,
}

impl Law {
    /// The memory factory for the settings: a sum-of-exponentials design costs some milliseconds, so
    /// callers keep it while the settings stay the same.
    pub fn factory(settings: &Settings) -> Result<MemoryFactory, String> {
        settings.gains.check()?;
        MemoryFactory::new(settings.gains.mu - 2.0, settings.memory)
    }

    pub fn new(settings: Settings, factory: MemoryFactory, capacity: usize) -> Result<Law, String> {
        settings.gains.check()?;
        let h = settings.sample_period;
        if !(h > 0.0 && h.is_finite()) {
            return Err(format!("sample_period = {} must be positive", number(h)));
        }
        let q = settings.gains.mu - 2.0;
        let d = Discretization::new(settings.nominal, settings.nominal_omega_z, h)
            .map_err(|why| format!("nominal model (nominal_* parameters, nominal_Omega_z, sample_period): {why}"))?;
        let velocity_map = d.velocity_rows();
        let scale = libm::pow(h, -q);
        if !scale.is_finite() {
            return Err(format!("sample_period = {} is too short: h^-(mu-2) overflows", number(h)));
        }
        let system = Matrix2::identity() + velocity_map.1 * (settings.gains.alpha * scale / h);
        let solve = system.try_inverse().filter(|inverse| inverse.iter().all(|x| x.is_finite())).ok_or_else(|| {
            "the implicit solve I + alpha h^-q Gamma_v/h is singular or not finite for these gains".to_string()
        })?;
        if factory.order != q || factory.choice != settings.memory {
            return Err("the memory factory was made for other settings".into());
        }
        let memory = || Ok::<_, String>([factory.empty(capacity)?, factory.empty(capacity)?]);
        Ok(Law {
            settings,
            velocity_map,
            solve,
            scale,
            sig_exponents: sig_exponents(&settings.gains),
            factory: factory.clone(),
            position: memory()?,
            velocity: memory()?,
            acceleration: memory()?,
            reference_memo: Cell::new((f64::NAN, [0.0; 4])),
            start: None,
            previous: None,
            samples: 0,
        })
    }

    /// The law with its reference memo forgotten, and whether the memo holds the reference at t: for the
    /// test that the memo changes no bit.
    #[cfg(test)]
    pub(crate) fn without_reference_memo(&self, t: f64) -> (Law, bool) {
        let fresh = Law { reference_memo: Cell::new((f64::NAN, [0.0; 4])), ..self.clone() };
        (fresh, self.reference_memo.get().0.to_bits() == t.to_bits())
    }

    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The law at time t for the given measurement; nothing is committed.
    pub fn evaluate(&self, t: f64, m: &Measurement) -> Sample {
        let st = &self.settings;
        let g = &st.gains;
        let h = st.sample_period;
        // The reference at t is the one the last evaluation made for its t + h where that is t to the bit
        // (three samples in four at h = 1e-4): the same numbers, without their sines and cosines again.
        let (memo_t, memo) = self.reference_memo.get();
        let [q_d, v_d, a_d] =
            st.reference.at_phases(if memo_t.to_bits() == t.to_bits() { memo } else { st.reference.phases(t) });
        let next = st.reference.phases(t + h);
        self.reference_memo.set((t + h, next));
        let v_d_next = st.reference.at_phases(next)[1];
        let e = m.q - q_d;
        let w = m.v - v_d;
        let (e0, w0, t0) = self.start.unwrap_or((e, w, t));
        // The Taylor start e(0) + w(0) (t - t0) is subtracted from e for every order, so that each term of
        // u_eq is the time derivative of its term in s, as eq. (13) assumes.
        let f = e - e0 - w0 * (t - t0);
        let axes = |f: &dyn Fn(usize) -> f64| Vector2::new(f(0), f(1));

        let d_low = axes(&|i| self.position[i].scaled_sum(f[i], self.scale));
        let w_rel = w - w0;
        let d_mid = axes(&|i| self.velocity[i].scaled_sum(w_rel[i], self.scale));

        let [sig_e, sig_e_half] = sigs(e, &self.sig_exponents);
        let sign_e = sign(e);
        let (integral_sig, integral_sign) = match &self.previous {
            None => (Vector2::zeros(), Vector2::zeros()),
            Some(p) => {
                (p.integral_sig + (p.sig_e + sig_e) * (h / 2.0), p.integral_sign + (p.sign_e + sign_e) * (h / 2.0))
            }
        };
        let s = w + d_mid * g.alpha + d_low * g.beta + integral_sig * g.gamma;

        let n = st.nominal.stiffness();
        let mm = st.nominal.damping_and_coriolis(st.nominal_omega_z);
        let mut rest = mm * m.v + n * m.q - m.disturbance + a_d - d_mid * g.beta - sig_e * g.gamma - s * g.k_s;
        if st.mode == Mode::FosmcStc {
            rest -= sig_e_half * g.k_1 + integral_sign * g.k_2;
        }

        let z = Vector4::new(m.q[0], m.q[1], m.v[0], m.v[1]);
        let (phi_v, gamma_v) = &self.velocity_map;
        let free = (phi_v * z + gamma_v * m.disturbance - m.v) / h - (v_d_next - v_d) / h;
        let gain = gamma_v / h;
        let observed = self.previous.map(|p| (w - p.w) / h);
        let u = if st.implicit {
            let correction = match (observed, &self.previous) {
                (Some(a), Some(p)) => a - p.prediction,
                _ => Vector2::zeros(),
            };
            let lagged = match observed {
                Some(a) => axes(&|i| self.acceleration[i].lagged_sum_after(a[i])),
                None => Vector2::zeros(),
            };
            self.solve * (rest - (free + correction + lagged) * (g.alpha * self.scale))
        } else {
            let latest = observed.unwrap_or_else(Vector2::zeros);
            let d_top = axes(&|i| self.acceleration[i].scaled_sum(latest[i], self.scale));
            rest - d_top * g.alpha
        };
        Sample {
            u,
            s,
            e,
            q_d,
            sig_e,
            sign_e,
            t,
            f,
            w,
            observed,
            prediction: free + gain * u,
            integral_sig,
            integral_sign,
        }
    }

    /// Makes the sample part of the law's memory: the next evaluation is at t + h.
    pub fn commit(&mut self, sample: &Sample) {
        let (_, w0, _) = *self.start.get_or_insert((sample.e, sample.w, sample.t));
        let ([p_x, p_y], [v_x, v_y], [a_x, a_y]) = (&mut self.position, &mut self.velocity, &mut self.acceleration);
        let (f, w) = (sample.f, sample.w - w0);
        // One pass over the modes for the memories that take a sample.
        match sample.observed {
            Some(a) => GlMemory::push_together([a_x, a_y, p_x, p_y, v_x, v_y], [a[0], a[1], f[0], f[1], w[0], w[1]]),
            None => GlMemory::push_together([p_x, p_y, v_x, v_y], [f[0], f[1], w[0], w[1]]),
        }
        self.previous = Some(Previous {
            e: sample.e,
            sig_e: sample.sig_e,
            sign_e: sample.sign_e,
            w: sample.w,
            prediction: sample.prediction,
            integral_sig: sample.integral_sig,
            integral_sign: sample.integral_sign,
        });
        self.samples += 1;
    }

    pub fn memory(&self) -> &MemoryFactory {
        &self.factory
    }

    /// The law's part of the FMU state: its scalars, then the six GL histories.
    pub fn write_state(&self, out: &mut StateWriter) {
        let (scalars, histories) = self.to_numbers();
        out.f64s(&scalars);
        for h in &histories {
            out.f64s(h);
        }
    }

    /// Reads what `write_state` wrote into a law made for the same settings.
    pub fn read_state(&mut self, input: &mut StateReader) -> Result<(), String> {
        let scalars = input.f64s()?;
        let histories = [input.f64s()?, input.f64s()?, input.f64s()?, input.f64s()?, input.f64s()?, input.f64s()?];
        self.restore(&scalars, histories)
    }

    fn to_numbers(&self) -> (Vec<f64>, [Vec<f64>; 6]) {
        let mut scalars = vec![self.samples as f64];
        if let Some((e0, w0, t0)) = self.start {
            scalars.extend([e0[0], e0[1], w0[0], w0[1], t0]);
        }
        if let Some(p) = &self.previous {
            for v in [p.e, p.w, p.prediction, p.integral_sig, p.integral_sign] {
                scalars.extend([v[0], v[1]]);
            }
        }
        let histories = [
            self.position[0].to_numbers(),
            self.position[1].to_numbers(),
            self.velocity[0].to_numbers(),
            self.velocity[1].to_numbers(),
            self.acceleration[0].to_numbers(),
            self.acceleration[1].to_numbers(),
        ];
        (scalars, histories)
    }

    /// Restores what `to_numbers` gave, checking that the lengths fit together.
    fn restore(&mut self, scalars: &[f64], histories: [Vec<f64>; 6]) -> Result<(), String> {
        let samples = *scalars.first().ok_or("no sample count")?;
        if !(samples >= 0.0 && samples.fract() == 0.0 && samples < 1e15) {
            return Err(format!("sample count {} is not a count", number(samples)));
        }
        let k = samples as usize;
        let expected_scalars = if k == 0 { 1 } else { 1 + 5 + 10 };
        if scalars.len() != expected_scalars {
            return Err(format!("{} scalars for {k} samples; expected {expected_scalars}", scalars.len()));
        }
        if scalars.iter().any(|x| !x.is_finite()) {
            return Err("the controller memory holds a non-finite number".into());
        }
        let mut memories = Vec::with_capacity(6);
        for h in &histories {
            memories.push(self.factory.restore(h)?);
        }
        let lengths = [k, k, k, k, k.saturating_sub(1), k.saturating_sub(1)];
        for (m, &n) in memories.iter().zip(&lengths) {
            if m.len() != n {
                return Err(format!("a memory holds {} samples; {k} committed samples need {n}", m.len()));
            }
        }
        let v = |i: usize| Vector2::new(scalars[i], scalars[i + 1]);
        self.samples = k as u64;
        self.start = (k > 0).then(|| (v(1), v(3), scalars[5]));
        self.previous = (k > 0).then(|| Previous {
            e: v(6),
            sig_e: sigs(v(6), &self.sig_exponents)[0],
            sign_e: sign(v(6)),
            w: v(8),
            prediction: v(10),
            integral_sig: v(12),
            integral_sign: v(14),
        });
        let mut it = memories.into_iter();
        let mut next = || it.next().expect("six memories");
        self.position = [next(), next()];
        self.velocity = [next(), next()];
        self.acceleration = [next(), next()];
        Ok(())
    }
}
