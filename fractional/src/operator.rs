use crate::{GlMemory, Memory, MemoryFactory};

/// D^alpha of a sampled signal in split form: alpha = m + q with 0 < q < 1, the order-q kernel applied
/// to the m-th backward difference (zero until m samples exist).
#[derive(Clone, Debug)]
pub struct Operator {
    alpha: f64,
    m: usize,
    /// The last m samples, newest first.
    previous: [f64; 3],
    seen: usize,
    kernel: GlMemory,
    /// The last step size and its h^-alpha: a master steps by one h, and pow is dear at every step.
    scale: (f64, f64),
}

impl Operator {
    /// `factory` must be made for the kernel order alpha - floor(alpha).
    pub fn new(alpha: f64, factory: &MemoryFactory, capacity: usize) -> Result<Operator, String> {
        let m = alpha.floor() as usize;
        if m > 3 || (alpha - m as f64 - factory.order).abs() > 1e-12 {
            return Err(format!("order {alpha} does not split as m + {} with m <= 3", factory.order));
        }
        Ok(Operator {
            alpha,
            m,
            previous: [0.0; 3],
            seen: 0,
            kernel: factory.empty(capacity)?,
            scale: (f64::NAN, f64::NAN),
        })
    }

    /// The m-th backward difference of x with the samples held.
    fn difference(&self, x: f64) -> f64 {
        if self.seen < self.m {
            return 0.0;
        }
        let p = &self.previous;
        match self.m {
            0 => x,
            1 => x - p[0],
            2 => x - 2.0 * p[0] + p[1],
            _ => x - 3.0 * p[0] + 3.0 * p[1] - p[2],
        }
    }

    /// D^alpha at the new sample x, which then joins the memory.
    pub fn step(&mut self, x: f64, h: f64) -> f64 {
        let input = self.difference(x);
        if self.scale.0.to_bits() != h.to_bits() {
            self.scale = (h, libm::pow(h, -self.alpha));
        }
        let d = self.kernel.scaled_sum(input, self.scale.1);
        self.kernel.push(input);
        self.previous = [x, self.previous[0], self.previous[1]];
        self.seen += 1;
        d
    }

    /// A full-memory operator that has already seen `seen` samples, whose differences are `history` and
    /// whose last samples are `previous` (newest first): for benchmarks at a large n without the O(n^2)
    /// cost of getting there.
    pub fn preload_full(&mut self, history: Vec<f64>, previous: [f64; 3], seen: usize, capacity: usize) {
        let mut memory = crate::FullGl::from_history(self.alpha - self.m as f64, history);
        memory.reserve(capacity);
        self.kernel = GlMemory::Full(memory);
        self.previous = previous;
        self.seen = seen;
    }

    pub fn kernel(&self) -> &GlMemory {
        &self.kernel
    }
}
