use crate::{Memory, extend_weights};

/// Full-memory GL: every past sample with its exact weight. O(n) per step; the definition, and the
/// reference the faster memories are measured against.
#[derive(Clone, Debug, PartialEq)]
pub struct FullGl {
    order: f64,
    weights: Vec<f64>,
    history: Vec<f64>,
}

impl FullGl {
    pub fn new(order: f64) -> Self {
        FullGl { order, weights: crate::gl_weights(order, 2), history: Vec::new() }
    }

    /// Reserves room for `n` samples so that stepping does not allocate.
    pub fn with_capacity(order: f64, n: usize) -> Self {
        let mut memory = FullGl::new(order);
        memory.history.reserve(n);
        extend_weights(&mut memory.weights, order, n + 2);
        memory
    }

    pub fn history(&self) -> &[f64] {
        &self.history
    }

    /// Rebuilds a memory from saved samples.
    pub fn from_history(order: f64, history: Vec<f64>) -> Self {
        let mut memory = FullGl::new(order);
        extend_weights(&mut memory.weights, order, history.len() + 2);
        memory.history = history;
        memory
    }

    /// Room for `n` samples in all, so that stepping up to there does not allocate.
    pub fn reserve(&mut self, n: usize) {
        self.history.reserve(n.saturating_sub(self.history.len()));
        extend_weights(&mut self.weights, self.order, n + 2);
    }

    fn weights_up_to(&self, n: usize) -> &[f64] {
        &self.weights[..n]
    }

    fn ensure_weights(&mut self, n: usize) {
        if self.weights.len() < n {
            let target = n.max(2 * self.weights.len());
            extend_weights(&mut self.weights, self.order, target);
        }
    }
}

/// sum_i x_i w_{offset + n - 1 - i}: the samples against the weights in reverse.
fn reversed_dot(history: &[f64], weights: &[f64]) -> f64 {
    debug_assert_eq!(history.len(), weights.len());
    let mut lanes = [0.0f64; 4];
    let n = history.len();
    let chunks = n / 4;
    for c in 0..chunks {
        for lane in 0..4 {
            let i = 4 * c + lane;
            lanes[lane] += history[i] * weights[n - 1 - i];
        }
    }
    let mut sum = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
    for i in 4 * chunks..n {
        sum += history[i] * weights[n - 1 - i];
    }
    sum
}

impl Memory for FullGl {
    fn lagged_sum(&self) -> f64 {
        let n = self.history.len();
        reversed_dot(&self.history, &self.weights_up_to(n + 1)[1..])
    }

    fn lagged_sum_after(&self, newest: f64) -> f64 {
        let n = self.history.len();
        let w = self.weights_up_to(n + 2);
        w[1] * newest + reversed_dot(&self.history, &w[2..])
    }

    fn push(&mut self, x: f64) {
        self.history.push(x);
        let n = self.history.len();
        self.ensure_weights(n + 2);
    }

    fn len(&self) -> usize {
        self.history.len()
    }
}
