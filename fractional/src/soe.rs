//! GL memory at constant cost per step: the most recent lags with their exact weights, all older lags
//! through a sum of real exponentials.
//!
//! For 0 < q < 1 and j >= 1 the GL weights have the exact integral representation
//!     g_j = -(sin(pi q) / pi) * integral_0^inf exp(-j s) (e^s - 1)^q ds,
//! (from the Beta integral of Gamma(j - q) / Gamma(j + 1)). With s = e^u the integrand decays double
//! exponentially for u -> inf and like e^((1+q) u) for u -> -inf, so the trapezoidal rule in u converges
//! geometrically: g_j ~ sum_k c_k lambda_k^j with lambda_k = exp(-s_k), a diagonal state space. Each
//! mode z_k = sum_{j>L} lambda_k^j x_(n-j) is updated with one multiply-add per step.

use crate::{Memory, extend_weights};
use std::sync::Arc;

/// The exact window of lags 1..=WINDOW.
pub const WINDOW: usize = 16;

/// A sum-of-exponentials design for one order, tolerance and horizon.
#[derive(Clone, Debug, PartialEq)]
pub struct SoeDesign {
    pub order: f64,
    pub tolerance: f64,
    pub horizon: usize,
    /// Exact weights g_0 ..= g_WINDOW.
    pub exact: [f64; WINDOW + 1],
    /// lambda_k, c_k and lambda_k^(WINDOW + 1).
    pub modes: Vec<(f64, f64, f64)>,
    /// sum_{j = WINDOW+1 .. horizon} |g_j - sum_k c_k lambda_k^j|, measured at design time.
    pub weight_error: f64,
}

fn nodes(order: f64, du: f64, u_min: f64, u_max: f64) -> Vec<(f64, f64, f64)> {
    let scale = -(std::f64::consts::PI * order).sin() / std::f64::consts::PI;
    let count = ((u_max - u_min) / du).ceil() as usize + 1;
    (0..count)
        .map(|k| {
            let s = (u_min + k as f64 * du).exp();
            let lambda = (-s).exp();
            let c = du * scale * s.exp_m1().powf(order) * s;
            (lambda, c, lambda.powi(WINDOW as i32 + 1))
        })
        .filter(|&(lambda, c, _)| lambda > 0.0 && c != 0.0)
        .collect()
}

/// sum over j in (WINDOW, horizon] of |g_j - approximation|, every lag counted.
fn measured_error(order: f64, horizon: usize, modes: &[(f64, f64, f64)]) -> f64 {
    const LANES: usize = 4;
    let k = modes.len().div_ceil(LANES) * LANES;
    let mut lambda = vec![0.0; k];
    let mut weight = vec![0.0; k];
    let mut power = vec![0.0; k];
    for (i, m) in modes.iter().enumerate() {
        lambda[i] = m.0;
        weight[i] = m.1;
        power[i] = m.2;
    }
    let mut g = Vec::with_capacity(WINDOW + 2);
    extend_weights(&mut g, order, WINDOW + 2);
    let mut exact = g[WINDOW + 1];
    let mut error = 0.0;
    for j in WINDOW + 1..=horizon {
        if j > WINDOW + 1 {
            exact *= 1.0 - (order + 1.0) / j as f64;
            for i in 0..k {
                // Flushed to zero before it turns subnormal: subnormal arithmetic is two orders slower.
                let next = power[i] * lambda[i];
                power[i] = if next < 1e-280 { 0.0 } else { next };
            }
        }
        let mut lanes = [0.0; LANES];
        for chunk in 0..k / LANES {
            for lane in 0..LANES {
                let i = chunk * LANES + lane;
                lanes[lane] += power[i] * weight[i];
            }
        }
        let approximation = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
        error += (exact - approximation).abs();
    }
    error
}

/// Lags over which the node spacing is searched; the chosen design is then measured over its horizon.
const SEARCH_HORIZON: usize = 20_000;

impl SoeDesign {
    /// The design with the fewest modes (halving the node spacing) whose measured l1 weight error over
    /// the horizon is at most `tolerance`.
    pub fn new(order: f64, tolerance: f64, horizon: usize) -> Result<SoeDesign, String> {
        if !(order > 0.0 && order < 1.0) {
            return Err(format!("the exponential-sum memory takes a kernel order in (0, 1), not {order}"));
        }
        if !(tolerance > 0.0 && tolerance < 1.0) {
            return Err(format!("tolerance {tolerance} must lie in (0, 1)"));
        }
        let horizon = horizon.max(WINDOW + 1);
        let sine = (std::f64::consts::PI * order).sin() / std::f64::consts::PI;
        let log_tolerance = (1.0 / tolerance).ln();
        // Nodes beyond s_max hardly weigh on lag WINDOW + 1; nodes below s_min (where exp(-j s) ~ 1 for
        // every j up to the horizon) together weigh at most sine N s_min^(1+q) / (1+q).
        let s_max = (log_tolerance + 10.0) / (WINDOW as f64 + 1.0 - order);
        let s_min = (0.01 * tolerance * (1.0 + order) / (sine * horizon as f64)).powf(1.0 / (1.0 + order));
        let (u_min, u_max) = (s_min.ln(), s_max.ln() + 0.5);
        let mut exact = [0.0; WINDOW + 1];
        let mut w = Vec::new();
        extend_weights(&mut w, order, WINDOW + 1);
        exact.copy_from_slice(&w);
        let search = horizon.min(SEARCH_HORIZON);
        let design = |du: f64| {
            let modes = nodes(order, du, u_min, u_max);
            let weight_error = measured_error(order, search, &modes);
            (modes, weight_error)
        };
        // Halve the node spacing until the tolerance is met, then widen it again by bisection: the
        // error falls geometrically with the spacing, so halving alone overshoots by orders of magnitude.
        let (mut fine, mut coarse) = (1.0, 2.0);
        let mut best = design(fine);
        while best.1 > tolerance {
            coarse = fine;
            fine /= 2.0;
            if fine < 1e-3 {
                return Err(format!("no design reaches tolerance {tolerance} (best {:e})", best.1));
            }
            best = design(fine);
        }
        for _ in 0..6 {
            let middle = 0.5 * (fine + coarse);
            let candidate = design(middle);
            if candidate.1 <= tolerance {
                fine = middle;
                best = candidate;
            } else {
                coarse = middle;
            }
        }
        // The search saw the first lags only; the exposed error counts every lag of the horizon, and the
        // spacing narrows until that meets the tolerance too.
        let mut spacing = fine;
        let (mut modes, _) = best;
        loop {
            let weight_error = measured_error(order, horizon, &modes);
            if weight_error <= tolerance {
                return Ok(SoeDesign { order, tolerance, horizon, exact, modes, weight_error });
            }
            spacing *= 0.8;
            if spacing < 1e-3 {
                return Err(format!("no design reaches tolerance {tolerance} over {horizon} lags (best {weight_error:e})"));
            }
            modes = nodes(order, spacing, u_min, u_max);
        }
    }

    /// The a-priori bound on |SoeGl - FullGl| for D^alpha in split form: h^-alpha times the l1 weight
    /// error times max |input|, valid while the sample count stays within the horizon.
    pub fn bound(&self, step: f64, alpha: f64, max_input: f64) -> f64 {
        step.powf(-alpha) * self.weight_error * max_input
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct SoeGl {
    design: Arc<SoeDesign>,
    /// x_(n-1), x_(n-2), ... x_(n-WINDOW), newest first, as a ring: `recent[head]` is the newest.
    recent: [f64; WINDOW],
    head: usize,
    count: usize,
    modes: Vec<f64>,
}

impl SoeGl {
    pub fn new(design: Arc<SoeDesign>) -> Self {
        let modes = vec![0.0; design.modes.len()];
        SoeGl { design, recent: [0.0; WINDOW], head: WINDOW - 1, count: 0, modes }
    }

    pub fn design(&self) -> &SoeDesign {
        &self.design
    }

    /// The sample at lag j (1-based), if it is in the window.
    fn lag(&self, j: usize) -> f64 {
        self.recent[(self.head + WINDOW + 1 - j) % WINDOW]
    }

    fn exact_part(&self, newest: Option<f64>) -> f64 {
        let g = &self.design.exact;
        let available = self.count.min(WINDOW);
        match newest {
            None => (1..=available).map(|j| g[j] * self.lag(j)).sum(),
            Some(x) => g[1] * x + (1..=available.min(WINDOW - 1)).map(|j| g[j + 1] * self.lag(j)).sum::<f64>(),
        }
    }

    fn tail(&self) -> f64 {
        self.modes.iter().zip(&self.design.modes).map(|(z, m)| z * m.1).sum()
    }

    /// Numbers that restore the memory: count, the window, the modes.
    pub fn to_numbers(&self) -> Vec<f64> {
        let mut out = vec![self.count as f64];
        out.extend((1..=WINDOW).map(|j| self.lag(j)));
        out.extend(&self.modes);
        out
    }

    pub fn from_numbers(design: Arc<SoeDesign>, numbers: &[f64]) -> Result<SoeGl, String> {
        let mut memory = SoeGl::new(design);
        let k = memory.modes.len();
        if numbers.len() != 1 + WINDOW + k {
            return Err(format!("{} numbers for an exponential-sum memory of {k} modes", numbers.len()));
        }
        let count = numbers[0];
        if !(count >= 0.0 && count.fract() == 0.0) {
            return Err(format!("sample count {count} is not a count"));
        }
        memory.count = count as usize;
        memory.head = WINDOW - 1;
        for j in 1..=WINDOW {
            memory.recent[(memory.head + WINDOW + 1 - j) % WINDOW] = numbers[j];
        }
        memory.modes.copy_from_slice(&numbers[1 + WINDOW..]);
        Ok(memory)
    }
}

impl Memory for SoeGl {
    fn lagged_sum(&self) -> f64 {
        self.exact_part(None) + self.tail()
    }

    fn lagged_sum_after(&self, newest: f64) -> f64 {
        let tail = if self.count >= WINDOW {
            let leaving = self.lag(WINDOW);
            self.modes
                .iter()
                .zip(&self.design.modes)
                .map(|(z, &(lambda, c, far))| c * (lambda * z + far * leaving))
                .sum()
        } else {
            0.0
        };
        self.exact_part(Some(newest)) + tail
    }

    fn push(&mut self, x: f64) {
        if self.count >= WINDOW {
            let leaving = self.lag(WINDOW);
            for (z, &(lambda, _, far)) in self.modes.iter_mut().zip(&self.design.modes) {
                *z = lambda * *z + far * leaving;
            }
        }
        self.head = (self.head + 1) % WINDOW;
        self.recent[self.head] = x;
        self.count += 1;
    }

    fn len(&self) -> usize {
        self.count
    }
}
