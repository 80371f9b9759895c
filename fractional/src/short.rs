use crate::{Memory, gl_weights};

/// Podlubny's short-memory principle: only the last `length` lags, with their exact weights. A different
/// law from full-memory GL, labelled as such wherever it is used.
#[derive(Clone, Debug, PartialEq)]
pub struct ShortMemory {
    order: f64,
    weights: Vec<f64>,
    /// The last `length` samples, oldest first, as a ring starting at `start`.
    recent: Vec<f64>,
    start: usize,
    count: usize,
}

impl ShortMemory {
    pub fn new(order: f64, length: usize) -> Self {
        let length = length.max(1);
        ShortMemory {
            order,
            weights: gl_weights(order, length + 2),
            recent: Vec::with_capacity(length),
            start: 0,
            count: 0,
        }
    }

    pub fn length(&self) -> usize {
        self.weights.len() - 2
    }

    /// Podlubny's bound in its discrete form: the weights left out sum to |g_0 + ... + g_L| (all GL
    /// weights sum to zero), so the error is at most h^-alpha |g_0 + ... + g_L| max |input|, about
    /// max |input| (L h)^-q / Gamma(1 - q) h^(q - alpha) for large L.
    pub fn bound(&self, step: f64, alpha: f64, max_input: f64) -> f64 {
        let left_out: f64 = self.weights[..=self.length()].iter().sum();
        libm::pow(step, -alpha) * left_out.abs() * max_input
    }

    /// Lag j (1-based) of the samples held.
    fn lag(&self, j: usize) -> f64 {
        let n = self.recent.len();
        self.recent[(self.start + n - j) % n]
    }

    pub fn to_numbers(&self) -> Vec<f64> {
        let mut out = vec![self.count as f64];
        out.extend((1..=self.recent.len()).rev().map(|j| self.lag(j)));
        out
    }

    pub fn from_numbers(order: f64, length: usize, numbers: &[f64]) -> Result<ShortMemory, String> {
        let mut memory = ShortMemory::new(order, length);
        let (&count, samples) = numbers.split_first().ok_or("no sample count")?;
        if !(count >= 0.0 && count.fract() == 0.0) || samples.len() != (count as usize).min(memory.length()) {
            return Err(format!(
                "{} samples for a count of {count:e} and a window of {}",
                samples.len(),
                memory.length()
            ));
        }
        for &x in samples {
            memory.push(x);
        }
        memory.count = count as usize;
        Ok(memory)
    }
}

impl Memory for ShortMemory {
    fn lagged_sum(&self) -> f64 {
        (1..=self.recent.len()).map(|j| self.weights[j] * self.lag(j)).sum()
    }

    fn lagged_sum_after(&self, newest: f64) -> f64 {
        let kept = self.recent.len().min(self.length() - 1);
        self.weights[1] * newest + (1..=kept).map(|j| self.weights[j + 1] * self.lag(j)).sum::<f64>()
    }

    fn push(&mut self, x: f64) {
        if self.recent.len() < self.length() {
            self.recent.push(x);
        } else {
            self.recent[self.start] = x;
            self.start = (self.start + 1) % self.recent.len();
        }
        self.count += 1;
    }

    fn len(&self) -> usize {
        self.count
    }
}
