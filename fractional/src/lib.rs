//! Grunwald-Letnikov (GL) operators on sampled signals.
//!
//! D^q x(t_k) ~ h^-q sum_{j=0..k} g_j x_{k-j}, with g_0 = 1 and g_j = g_{j-1} (1 - (q + 1) / j).
//! An order above 1 is applied in split form: the order-(q - m) kernel on the m-th difference or on a
//! measured derivative, never the direct sum of order-q weights, which loses about 1e-4 to rounding at
//! q = 2.5 (the weights grow like j^(-q-1) with alternating large early terms).

mod choice;
mod full;
mod operator;
mod short;
mod soe;

pub use choice::{GlMemory, MemoryChoice, MemoryFactory};
pub use full::FullGl;
pub use operator::Operator;
pub use short::ShortMemory;
pub use soe::{PassForm, SoeDesign, SoeGl, SoeMethod, WINDOW};

/// Gamma(x) by the Lanczos approximation (g = 7, nine terms), accurate to about 1e-15 relative, with the
/// reflection formula below 1/2: for closed-form fractional derivatives and bounds.
pub fn gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return std::f64::consts::PI / (libm::sin(std::f64::consts::PI * x) * gamma(1.0 - x));
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let mut a = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * libm::pow(t, x + 0.5) * libm::exp(-t) * a
}

/// The first `n` GL weights of order `q`.
pub fn gl_weights(q: f64, n: usize) -> Vec<f64> {
    let mut w = Vec::with_capacity(n);
    extend_weights(&mut w, q, n);
    w
}

/// Grows `w` to `n` GL weights of order `q`.
pub fn extend_weights(w: &mut Vec<f64>, q: f64, n: usize) {
    if w.is_empty() && n > 0 {
        w.push(1.0);
    }
    while w.len() < n {
        let j = w.len() as f64;
        let next = w[w.len() - 1] * (1.0 - (q + 1.0) / j);
        w.push(next);
    }
}

/// The memory of one GL operator: the past samples x_0 .. x_{k-1} of a signal, to be combined with the
/// sample at t_k, whose weight is g_0 = 1.
pub trait Memory {
    /// sum_{j>=1} g_j x_{k-j}: what the past contributes to the GL sum at the next sample.
    fn lagged_sum(&self) -> f64;

    /// The same sum one sample later, as if `newest` had been pushed first, without pushing it.
    fn lagged_sum_after(&self, newest: f64) -> f64;

    fn push(&mut self, x: f64);

    fn len(&self) -> usize;

    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The GL approximation of D^q at the next sample, `current` being the value there.
    fn derivative(&self, current: f64, step: f64, order: f64) -> f64 {
        self.scaled_sum(current, libm::pow(step, -order))
    }

    /// The GL sum at the next sample times `scale` (h^-q, computed once by a caller that calls often).
    fn scaled_sum(&self, current: f64, scale: f64) -> f64 {
        (current + self.lagged_sum()) * scale
    }
}

#[cfg(test)]
mod tests;
