//! Eqs. (8)-(10) of the paper in nondimensional form: q'' = -(D + 2 Omega) q' - K_b q + u + E, with
//! time scaled by omega_0 and position by q_0. The plant integrates them; the controller's nominal model
//! and its prediction use the same code.

use nalgebra::{Matrix2, Matrix2x4, Matrix4, Matrix4x2, SMatrix, Vector2, Vector4};

/// The experiment of the paper's section V as this project runs it: T = 10 units of model time, sampled
/// every 1e-4 (the paper gives neither; its figures span 10 time units).
pub mod paper {
    pub const STOP_TIME: f64 = 10.0;
    pub const SAMPLE_PERIOD: f64 = 1e-4;
    /// Omega_z = 100 rad/s divided by omega_0 = 1000 rad/s (eq. 5).
    pub const OMEGA_Z: f64 = 0.1;
}

/// The physical parameters of section V.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicalParameters {
    /// Proof mass [kg].
    pub mass: f64,
    pub k_xx: f64,
    pub k_yy: f64,
    pub k_xy: f64,
    pub d_xx: f64,
    pub d_yy: f64,
    pub d_xy: f64,
    /// Reference frequency [rad/s].
    pub omega_0: f64,
    /// Reference length [m].
    pub q_0: f64,
}

impl PhysicalParameters {
    pub const PAPER: PhysicalParameters = PhysicalParameters {
        mass: 1.8e-7,
        k_xx: 63.955,
        k_yy: 95.92,
        k_xy: 12.779,
        d_xx: 1.8e-6,
        d_yy: 1.8e-6,
        d_xy: 3.6e-7,
        omega_0: 1000.0,
        q_0: 1e-6,
    };

    pub fn check(&self) -> Result<(), String> {
        for (name, x) in [("m", self.mass), ("omega_0", self.omega_0), ("q_0", self.q_0)] {
            if !(x > 0.0) {
                return Err(format!("{name} = {} must be positive", fmi2_types::number(x)));
            }
        }
        Ok(())
    }

    /// Eqs. (5)-(7): the nondimensional coefficients.
    pub fn nondimensional(&self) -> Coefficients {
        let stiffness_scale = self.mass * self.omega_0 * self.omega_0;
        let damping_scale = self.mass * self.omega_0;
        Coefficients {
            omega_x2: self.k_xx / stiffness_scale,
            omega_y2: self.k_yy / stiffness_scale,
            omega_xy: self.k_xy / stiffness_scale,
            d_xx: self.d_xx / damping_scale,
            d_yy: self.d_yy / damping_scale,
            d_xy: self.d_xy / damping_scale,
        }
    }

    /// The force [N] that one nondimensional unit of u stands for: m omega_0^2 q_0 (eq. 6).
    pub fn force_scale(&self) -> f64 {
        self.mass * self.omega_0 * self.omega_0 * self.q_0
    }
}

/// The nondimensional K_b and D of eq. (8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    pub omega_x2: f64,
    pub omega_y2: f64,
    pub omega_xy: f64,
    pub d_xx: f64,
    pub d_yy: f64,
    pub d_xy: f64,
}

impl Coefficients {
    /// N = K_b.
    pub fn stiffness(&self) -> Matrix2<f64> {
        Matrix2::new(self.omega_x2, self.omega_xy, self.omega_xy, self.omega_y2)
    }

    /// M = D + 2 Omega, with Omega = [[0, -Omega_z], [Omega_z, 0]].
    pub fn damping_and_coriolis(&self, omega_z: f64) -> Matrix2<f64> {
        Matrix2::new(self.d_xx, self.d_xy - 2.0 * omega_z, self.d_xy + 2.0 * omega_z, self.d_yy)
    }

    /// The largest magnitude among the coefficients, for messages.
    pub fn largest(&self) -> f64 {
        [self.omega_x2, self.omega_y2, self.omega_xy, self.d_xx, self.d_yy, self.d_xy]
            .iter()
            .fold(0.0, |m, x| m.max(x.abs()))
    }

    /// Every coefficient finite, or the name of the first that is not.
    pub fn check_finite(&self) -> Result<(), String> {
        for (name, x) in [
            ("omega_x2", self.omega_x2),
            ("omega_y2", self.omega_y2),
            ("omega_xy", self.omega_xy),
            ("dn_xx", self.d_xx),
            ("dn_yy", self.d_yy),
            ("dn_xy", self.d_xy),
        ] {
            if !x.is_finite() {
                return Err(format!(
                    "{name} = {x} is not finite: a parameter is too large for the scales m omega_0^2 and m omega_0"
                ));
            }
        }
        Ok(())
    }

    /// Scales stiffness and damping by the given factors, for mismatch studies.
    pub fn scaled(&self, stiffness: f64, damping: f64) -> Coefficients {
        Coefficients {
            omega_x2: self.omega_x2 * stiffness,
            omega_y2: self.omega_y2 * stiffness,
            omega_xy: self.omega_xy * stiffness,
            d_xx: self.d_xx * damping,
            d_yy: self.d_yy * damping,
            d_xy: self.d_xy * damping,
        }
    }

    /// The state matrix of z = [x, y, v_x, v_y]: z' = A z + B (u + E).
    pub fn state_matrix(&self, omega_z: f64) -> Matrix4<f64> {
        let n = self.stiffness();
        let m = self.damping_and_coriolis(omega_z);
        let mut a = Matrix4::zeros();
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        a.fixed_view_mut::<2, 2>(2, 0).copy_from(&(-n));
        a.fixed_view_mut::<2, 2>(2, 2).copy_from(&(-m));
        a
    }

    /// The acceleration of eq. (10) for a given state and force.
    pub fn acceleration(&self, omega_z: f64, q: Vector2<f64>, v: Vector2<f64>, force: Vector2<f64>) -> Vector2<f64> {
        -self.damping_and_coriolis(omega_z) * v - self.stiffness() * q + force
    }
}

/// The exact zero-order-hold map over one step h: z(t + h) = z(t) + (Phi - I) z(t) + Gamma w for w held
/// constant. Phi - I is kept rather than Phi: its entries are O(h), so they carry full relative precision,
/// where the diagonal of Phi rounds the small increments away and errors add up over many short steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Discretization {
    pub step: f64,
    pub omega_z: f64,
    pub coefficients: Coefficients,
    pub phi_minus_identity: Matrix4<f64>,
    pub gamma: Matrix4x2<f64>,
}

/// A and A h, refused when A h is not finite or its 1-norm exceeds [`MAX_STEP_NORM`].
fn scaled_state_matrix(
    coefficients: &Coefficients,
    omega_z: f64,
    step: f64,
) -> Result<(Matrix4<f64>, Matrix4<f64>), String> {
    let a = coefficients.state_matrix(omega_z);
    let scaled = a * step;
    let norm = (0..4).map(|j| scaled.column(j).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max);
    if !(norm.is_finite() && norm <= MAX_STEP_NORM) {
        return Err(format!(
            "the step map is not computed: ||A h||_1 = {} exceeds {} (Omega_z = {}, h = {}, largest coefficient {})",
            fmi2_types::number(norm),
            fmi2_types::number(MAX_STEP_NORM),
            fmi2_types::number(omega_z),
            fmi2_types::number(step),
            fmi2_types::number(coefficients.largest())
        ));
    }
    Ok((a, scaled))
}

fn overflow(coefficients: &Coefficients, omega_z: f64, step: f64) -> String {
    format!(
        "the step map overflows: an unstable mode grows past the largest number over h = {} (Omega_z = {}, largest coefficient {})",
        fmi2_types::number(step),
        fmi2_types::number(omega_z),
        fmi2_types::number(coefficients.largest())
    )
}

/// What a force ramp adds over one step: z(t + h) = [zero-order-hold map] + Gamma_ramp w' for a force
/// w(t + s) = w + w' s, s in [0, h] (a first-order hold). Gamma_ramp = Psi_2 B with
/// Psi_2 = integral_0^h exp(A (h - s)) s ds, the top-right block of exp([[A h, I h, 0], [0, 0, I h], [0, 0, 0]]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RampResponse {
    pub step: f64,
    pub omega_z: f64,
    pub coefficients: Coefficients,
    pub gain: Matrix4x2<f64>,
}

impl RampResponse {
    /// Refused on the same grounds as [`Discretization::new`].
    pub fn new(coefficients: Coefficients, omega_z: f64, step: f64) -> Result<Self, String> {
        let (_, scaled) = scaled_state_matrix(&coefficients, omega_z, step)?;
        let mut augmented = SMatrix::<f64, 12, 12>::zeros();
        augmented.fixed_view_mut::<4, 4>(0, 0).copy_from(&scaled);
        augmented.fixed_view_mut::<4, 4>(0, 4).copy_from(&(Matrix4::identity() * step));
        augmented.fixed_view_mut::<4, 4>(4, 8).copy_from(&(Matrix4::identity() * step));
        let psi_2: Matrix4<f64> = augmented.exp().fixed_view::<4, 4>(0, 8).into_owned();
        let gain: Matrix4x2<f64> = psi_2.fixed_view::<4, 2>(0, 2).into_owned();
        if !gain.iter().all(|x| x.is_finite()) {
            return Err(overflow(&coefficients, omega_z, step));
        }
        Ok(RampResponse { step, omega_z, coefficients, gain })
    }

    pub fn fits(&self, coefficients: &Coefficients, omega_z: f64, step: f64) -> bool {
        self.step == step && self.omega_z == omega_z && self.coefficients == *coefficients
    }
}

/// The largest 1-norm of A h for which a step is integrated. Scaling and squaring then takes at most
/// log2(1e6 / 5.4) = 18 squarings, and its rounding stays near 1e6 eps = 2e-10 relative; beyond that the
/// map is refused rather than computed: at a norm that overflows, the number of squarings becomes so large
/// that the exponential never returns.
pub const MAX_STEP_NORM: f64 = 1e6;

impl Discretization {
    /// Psi = integral_0^h exp(A s) ds is the top-right block of exp([[A h, I h], [0, 0]]); then
    /// Phi - I = A Psi and Gamma = Psi B. Refused when A h is not finite or its norm exceeds
    /// [`MAX_STEP_NORM`].
    pub fn new(coefficients: Coefficients, omega_z: f64, step: f64) -> Result<Self, String> {
        let (a, scaled) = scaled_state_matrix(&coefficients, omega_z, step)?;
        let mut augmented = SMatrix::<f64, 8, 8>::zeros();
        augmented.fixed_view_mut::<4, 4>(0, 0).copy_from(&scaled);
        augmented.fixed_view_mut::<4, 4>(0, 4).copy_from(&(Matrix4::identity() * step));
        let psi: Matrix4<f64> = augmented.exp().fixed_view::<4, 4>(0, 4).into_owned();
        let d = Discretization {
            step,
            omega_z,
            coefficients,
            phi_minus_identity: a * psi,
            gamma: psi.fixed_view::<4, 2>(0, 2).into_owned(),
        };
        if !(d.phi_minus_identity.iter().chain(d.gamma.iter()).all(|x| x.is_finite())) {
            return Err(overflow(&coefficients, omega_z, step));
        }
        Ok(d)
    }

    pub fn fits(&self, coefficients: &Coefficients, omega_z: f64, step: f64) -> bool {
        self.step == step && self.omega_z == omega_z && self.coefficients == *coefficients
    }

    pub fn advance(&self, z: &Vector4<f64>, force: &Vector2<f64>) -> Vector4<f64> {
        z + (self.phi_minus_identity * z + self.gamma * force)
    }

    /// The velocity rows of the map, as the controller's nominal model uses them.
    pub fn velocity_rows(&self) -> (Matrix2x4<f64>, Matrix2<f64>) {
        let mut phi = self.phi_minus_identity.fixed_view::<2, 4>(2, 0).into_owned();
        phi[(0, 2)] += 1.0;
        phi[(1, 3)] += 1.0;
        (phi, self.gamma.fixed_view::<2, 2>(2, 0).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eqs. (1)-(2) of the paper written out term by term in physical units, then scaled as eqs. (4)-(7):
    /// an independent reference for every entry of A, the Coriolis signs among them
    /// (m x'' = ... + 2 m Omega_z y', m y'' = ... - 2 m Omega_z x').
    fn paper_acceleration(p: &PhysicalParameters, omega_z: f64, z: [f64; 4], u: [f64; 2]) -> [f64; 2] {
        let (x, y, vx, vy) = (z[0] * p.q_0, z[1] * p.q_0, z[2] * p.q_0 * p.omega_0, z[3] * p.q_0 * p.omega_0);
        let (ux, uy) = (u[0] * p.force_scale(), u[1] * p.force_scale());
        let rate = omega_z * p.omega_0;
        let ax = (ux + 2.0 * p.mass * rate * vy - p.d_xx * vx - p.d_xy * vy - p.k_xx * x - p.k_xy * y) / p.mass;
        let ay = (uy - 2.0 * p.mass * rate * vx - p.d_xy * vx - p.d_yy * vy - p.k_xy * x - p.k_yy * y) / p.mass;
        let scale = p.q_0 * p.omega_0 * p.omega_0;
        [ax / scale, ay / scale]
    }

    #[test]
    fn the_state_matrix_is_the_papers_equations() {
        let p = PhysicalParameters { k_xy: 20.0, d_xy: 7e-7, ..PhysicalParameters::PAPER };
        let c = p.nondimensional();
        for omega_z in [0.1, -0.7, 3.0] {
            let a = c.state_matrix(omega_z);
            for (z, u) in [([0.3, -0.2, 1.5, -2.5], [4.0, -1.0]), ([-1.0, 2.0, -0.5, 0.25], [0.0, 3.0])] {
                let zv = Vector4::from(z);
                let dz = a * zv + Matrix4x2::from_fn(|i, j| if i == j + 2 { 1.0 } else { 0.0 }) * Vector2::from(u);
                let reference = paper_acceleration(&p, omega_z, z, u);
                assert_eq!([dz[0], dz[1]], [z[2], z[3]], "positions integrate the velocities");
                for i in 0..2 {
                    let tolerance = 1e-12 * (1.0 + reference[i].abs());
                    assert!(
                        (dz[2 + i] - reference[i]).abs() <= tolerance,
                        "Omega_z {omega_z}, axis {i}: {} vs {}",
                        dz[2 + i],
                        reference[i]
                    );
                }
            }
        }
    }

    #[test]
    fn physical_parameters_must_be_positive_where_they_scale() {
        assert_eq!(PhysicalParameters::PAPER.check(), Ok(()));
        for (name, broken) in [
            ("m", PhysicalParameters { mass: 0.0, ..PhysicalParameters::PAPER }),
            ("omega_0", PhysicalParameters { omega_0: -1.0, ..PhysicalParameters::PAPER }),
            ("q_0", PhysicalParameters { q_0: f64::NAN, ..PhysicalParameters::PAPER }),
        ] {
            let why = broken.check().unwrap_err();
            assert!(why.starts_with(&format!("{name} = ")) && why.ends_with("must be positive"), "{why}");
        }
        assert!(PhysicalParameters { mass: 1e-300, ..PhysicalParameters::PAPER }.check().is_ok(), "tiny but positive");
    }

    /// Every coefficient is checked, and the first non-finite one is named.
    #[test]
    fn non_finite_coefficients_are_named() {
        let c = PhysicalParameters::PAPER.nondimensional();
        assert_eq!(c.check_finite(), Ok(()));
        let names = ["omega_x2", "omega_y2", "omega_xy", "dn_xx", "dn_yy", "dn_xy"];
        for (i, name) in names.iter().enumerate() {
            let mut broken = c;
            let field = [
                &mut broken.omega_x2,
                &mut broken.omega_y2,
                &mut broken.omega_xy,
                &mut broken.d_xx,
                &mut broken.d_yy,
                &mut broken.d_xy,
            ];
            *field.into_iter().nth(i).unwrap() = if i % 2 == 0 { f64::INFINITY } else { f64::NAN };
            let why = broken.check_finite().unwrap_err();
            assert!(why.starts_with(&format!("{name} = ")), "{why}");
        }
        assert_eq!(Coefficients { d_xy: -7.5, ..c }.largest(), c.omega_y2.max(7.5));
        assert_eq!(Coefficients { omega_xy: -1e4, ..c }.largest(), 1e4);
    }

    /// Scaling multiplies the three stiffness terms by one factor and the three damping terms by the other.
    #[test]
    fn scaled_coefficients() {
        let c = PhysicalParameters::PAPER.nondimensional();
        let s = c.scaled(1.1, 0.5);
        assert_eq!([s.omega_x2, s.omega_y2, s.omega_xy], [c.omega_x2 * 1.1, c.omega_y2 * 1.1, c.omega_xy * 1.1]);
        assert_eq!([s.d_xx, s.d_yy, s.d_xy], [c.d_xx * 0.5, c.d_yy * 0.5, c.d_xy * 0.5]);
    }

    /// Without stiffness, damping and rotation A is nilpotent (exp(A t) = I + A t), so a ramp's response
    /// is known in closed form: positions gain h^3 / 6 per unit slope, velocities h^2 / 2. The zero-order
    /// hold's velocity rows are then [0 0 1 0; 0 0 0 1] and h I.
    #[test]
    fn the_ramp_response_of_a_free_mass() {
        let free = Coefficients { omega_x2: 0.0, omega_y2: 0.0, omega_xy: 0.0, d_xx: 0.0, d_yy: 0.0, d_xy: 0.0 };
        let h = 0.3;
        let ramp = RampResponse::new(free, 0.0, h).unwrap();
        let expected = Matrix4x2::new(h * h * h / 6.0, 0.0, 0.0, h * h * h / 6.0, h * h / 2.0, 0.0, 0.0, h * h / 2.0);
        assert!((ramp.gain - expected).abs().max() < 1e-15, "{}", ramp.gain);
        let d = Discretization::new(free, 0.0, h).unwrap();
        let (phi, gamma) = d.velocity_rows();
        assert_eq!(phi, Matrix2x4::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0));
        assert!((gamma - Matrix2::identity() * h).abs().max() < 1e-15, "{gamma}");
        // z(h) for x = 1, v = 2, force 0.5 + 4 s along x: x(h) = 1 + 2 h + 0.5 h^2 / 2 + 4 h^3 / 6.
        let z =
            d.advance(&Vector4::new(1.0, 0.0, 2.0, 0.0), &Vector2::new(0.5, 0.0)) + ramp.gain * Vector2::new(4.0, 0.0);
        assert!((z[0] - (1.0 + 2.0 * h + 0.25 * h * h + 4.0 * h * h * h / 6.0)).abs() < 1e-15);
        assert!((z[2] - (2.0 + 0.5 * h + 2.0 * h * h)).abs() < 1e-15);
    }

    /// A cached map serves only the coefficients, Omega_z and step it was made for.
    #[test]
    fn cached_maps_fit_only_their_own_key() {
        let c = PhysicalParameters::PAPER.nondimensional();
        let d = Discretization::new(c, 0.1, 1e-3).unwrap();
        let r = RampResponse::new(c, 0.1, 1e-3).unwrap();
        assert!(d.fits(&c, 0.1, 1e-3) && r.fits(&c, 0.1, 1e-3));
        for (coefficients, omega_z, step) in [(c.scaled(1.0, 2.0), 0.1, 1e-3), (c, 0.2, 1e-3), (c, 0.1, 2e-3)] {
            assert!(!d.fits(&coefficients, omega_z, step) && !r.fits(&coefficients, omega_z, step));
        }
        // The ramp is refused where the step map is.
        assert!(RampResponse::new(c, f64::INFINITY, 1.0).is_err());
        assert!(RampResponse::new(Coefficients { d_xx: -1e3, ..c }, 0.0, 1.0).unwrap_err().contains("overflows"));
    }

    /// The step map is computed up to ||A h||_1 = 1e6 and refused beyond, and when its result overflows.
    #[test]
    fn the_step_map_has_its_stated_limits() {
        let c = PhysicalParameters::PAPER.nondimensional();
        // ||A||_1 is the largest column sum: column 3 holds 1 + |d_xx| + |d_xy + 2 Omega_z|.
        let norm = |omega_z: f64| {
            let a = c.state_matrix(omega_z);
            (0..4).map(|j| a.column(j).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
        };
        let h = 1.0;
        let at_limit = (MAX_STEP_NORM - 1.0 - c.d_xx.abs()) / 2.0 - c.d_xy;
        assert!(norm(at_limit) * h <= MAX_STEP_NORM);
        assert!(Discretization::new(c, at_limit, h).is_ok(), "at the limit the map is computed");
        let beyond = Discretization::new(c, at_limit * (1.0 + 1e-9) + 1.0, h).unwrap_err();
        assert!(beyond.contains("exceeds 1000000"), "{beyond}");
        assert!(Discretization::new(c, f64::INFINITY, h).is_err());
        let unstable = Coefficients { d_xx: -1e3, ..c };
        let overflow = Discretization::new(unstable, 0.0, 1.0).unwrap_err();
        assert!(overflow.contains("overflows"), "{overflow}");
    }

    /// MAX_STEP_NORM's reason: at ||A h||_1 = 1e6 the exponential's rounding stays near 1e6 eps. A free
    /// mass under Coriolis alone turns its velocity by 2 Omega_z h, a closed form to compare with.
    #[test]
    fn the_step_map_at_its_norm_limit_rounds_near_its_estimate() {
        let free = Coefficients { omega_x2: 0.0, omega_y2: 0.0, omega_xy: 0.0, d_xx: 0.0, d_yy: 0.0, d_xy: 0.0 };
        let mut worst: f64 = 0.0;
        for norm in [1e2, 1e4, MAX_STEP_NORM] {
            // Column 3 of A: 1 + 2 Omega_z.
            let (omega_z, h) = ((norm - 1.0) / 2.0, 1.0);
            let map = Discretization::new(free, omega_z, h).unwrap();
            let angle = 2.0 * omega_z * h;
            let rotation = Matrix2::new(angle.cos(), angle.sin(), -angle.sin(), angle.cos());
            let phi_vv = map.phi_minus_identity.fixed_view::<2, 2>(2, 2) + Matrix2::identity();
            worst = (phi_vv - rotation).abs().max();
            eprintln!("velocity block at norm {norm:e}: {worst:e} from the rotation");
        }
        // Measured 5.6e-15, 1.5e-13 and 8.7e-11: the rounding grows with the norm, and at the limit stays
        // within the estimate 1e6 eps = 2.2e-10.
        assert!(worst < MAX_STEP_NORM * f64::EPSILON, "{worst:e}");
    }

    /// The Coriolis term alone: with no stiffness or damping, a velocity along x accelerates y by
    /// -2 Omega_z v_x and a velocity along y accelerates x by +2 Omega_z v_y (eqs. 1-2).
    #[test]
    fn the_coriolis_term_has_the_papers_sign() {
        let free = Coefficients { omega_x2: 0.0, omega_y2: 0.0, omega_xy: 0.0, d_xx: 0.0, d_yy: 0.0, d_xy: 0.0 };
        let a = free.acceleration(0.5, Vector2::zeros(), Vector2::new(2.0, 0.0), Vector2::zeros());
        assert_eq!(a, Vector2::new(0.0, -2.0));
        let a = free.acceleration(0.5, Vector2::zeros(), Vector2::new(0.0, 2.0), Vector2::zeros());
        assert_eq!(a, Vector2::new(2.0, 0.0));
    }
}
