use crate::soe::AsSoeGl;
use crate::{FullGl, Memory, ShortMemory, SoeDesign, SoeGl, SoeMethod};
use std::sync::Arc;

/// Which memory a GL operator keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MemoryChoice {
    /// Every past sample: the definition, O(n) per step.
    Full,
    /// Exact recent lags plus a sum of exponentials, designed for a tolerance and a horizon in samples.
    SumOfExponentials { tolerance: f64, horizon: usize, method: SoeMethod },
    /// Podlubny's window of the last `length` samples: a different law.
    Short { length: usize },
}

/// One GL memory of any kind, cloneable and restorable from plain numbers.
// Kept inline: an operator holds one memory for its life, and a Box would add an indirection to every step.
#[allow(clippy::large_enum_variant)]
// An explicit tag: a match then loads one byte, where decoding the compiler's niche in a Vec's capacity took
// five instructions more at every query and push.
#[derive(Clone, Debug, PartialEq)]
#[repr(u8)]
pub enum GlMemory {
    Full(FullGl),
    Soe(SoeGl),
    Short(ShortMemory),
}

/// Builds memories of one order; a sum-of-exponentials design is made once and shared.
#[derive(Clone, Debug)]
pub struct MemoryFactory {
    pub order: f64,
    pub choice: MemoryChoice,
    pub design: Option<Arc<SoeDesign>>,
}

impl MemoryFactory {
    pub fn new(order: f64, choice: MemoryChoice) -> Result<Self, String> {
        let design = match &choice {
            MemoryChoice::SumOfExponentials { tolerance, horizon, method } => {
                Some(Arc::new(SoeDesign::with_method(order, *tolerance, *horizon, *method)?))
            }
            _ => None,
        };
        Ok(MemoryFactory { order, choice, design })
    }

    /// An empty memory of this factory's kind; refused only for a design set by hand with more modes than
    /// a sum-of-exponentials memory holds (`SoeGl::new`).
    pub fn empty(&self, capacity: usize) -> Result<GlMemory, String> {
        Ok(match (&self.choice, &self.design) {
            (MemoryChoice::SumOfExponentials { .. }, Some(design)) => GlMemory::Soe(SoeGl::new(design.clone())?),
            (MemoryChoice::Short { length }, _) => GlMemory::Short(ShortMemory::new(self.order, *length)),
            _ => GlMemory::Full(FullGl::with_capacity(self.order, capacity)),
        })
    }

    pub fn restore(&self, numbers: &[f64]) -> Result<GlMemory, String> {
        if numbers.iter().any(|x| !x.is_finite()) {
            return Err("a memory holds a non-finite number".into());
        }
        match (&self.choice, &self.design) {
            (MemoryChoice::SumOfExponentials { .. }, Some(design)) => {
                Ok(GlMemory::Soe(SoeGl::from_numbers(design.clone(), numbers)?))
            }
            (MemoryChoice::Short { length }, _) => {
                Ok(GlMemory::Short(ShortMemory::from_numbers(self.order, *length, numbers)?))
            }
            _ => Ok(GlMemory::Full(FullGl::from_history(self.order, numbers.to_vec()))),
        }
    }

    /// A line for the log: the memory and what it costs and guarantees.
    pub fn describe(&self, step: f64) -> String {
        match (&self.choice, &self.design) {
            (MemoryChoice::SumOfExponentials { tolerance, horizon, method }, Some(d)) => format!(
                "memory SoeGl: order {}, {} exact lags + K = {} exponential modes ({}), designed for tolerance {tolerance:e} over {horizon} samples; \
                 l1 weight error {:.3e}, so |D - D_full| <= h^-alpha * {:.3e} * max|input| (h^-q * that = {:.3e} * max|input| for the order-q kernel)",
                self.order,
                crate::WINDOW,
                d.modes.len(),
                match (method, d.method) {
                    (SoeMethod::Trapezoidal, _) => "trapezoidal design",
                    (SoeMethod::Balanced, SoeMethod::Balanced) => "trapezoidal design reduced by balanced truncation",
                    (SoeMethod::Balanced, SoeMethod::Trapezoidal) => {
                        "trapezoidal design: balanced truncation found no smaller one within the tolerance"
                    }
                },
                d.weight_error,
                d.weight_error,
                d.bound(step, self.order, 1.0)
            ),
            (MemoryChoice::Short { length }, _) => {
                let bound = ShortMemory::new(self.order, *length).bound(step, self.order, 1.0);
                format!(
                    "memory ShortMemory (a different law from full-memory GL): order {}, window of {length} samples = {} time units; \
                     Podlubny's bound |D - D_full| <= {bound:.3e} * max|input| for the order-q kernel",
                    self.order,
                    *length as f64 * step
                )
            }
            _ => format!("memory FullGl: order {}, every past sample (O(n) per step)", self.order),
        }
    }

    pub fn modes(&self) -> usize {
        self.design.as_ref().map_or(0, |d| d.modes.len())
    }

    pub fn weight_error(&self) -> f64 {
        self.design.as_ref().map_or(0.0, |d| d.weight_error)
    }
}

impl AsSoeGl for GlMemory {
    #[inline]
    fn as_soe_gl(&mut self) -> Option<&mut SoeGl> {
        match self {
            GlMemory::Soe(m) => Some(m),
            _ => None,
        }
    }
}

impl GlMemory {
    /// Pushes xs[i] into memories[i], as each push would: sum-of-exponentials memories of one design in
    /// one pass over their modes ([`SoeGl::push_together`]), any others one by one.
    pub fn push_together<const N: usize>(mut memories: [&mut GlMemory; N], xs: [f64; N]) {
        if crate::soe::push_together(&mut memories, xs) {
            return;
        }
        for (memory, x) in memories.into_iter().zip(xs) {
            memory.push(x);
        }
    }

    pub fn to_numbers(&self) -> Vec<f64> {
        match self {
            GlMemory::Full(m) => m.history().to_vec(),
            GlMemory::Soe(m) => m.to_numbers(),
            GlMemory::Short(m) => m.to_numbers(),
        }
    }
}

/// The exponential sum's queries and push inline, the other kinds' out of line: the calls that must be
/// fast then inline into their callers as a test of the kind and the SoeGl's own code, and its push
/// saves no registers around its pass. Out of line, the queries were a call of their own that also
/// tested for the other kinds: a SoeGl step 11 instructions more (279 against 268), a loop step 12
/// fewer (4,970 against 4,982: the law's six queries inline take more than the calls), on Zen 5 a
/// SoeGl step called as a SoeGl 1.10 times the C floor at three of four stack depths where through the
/// out-of-line queries it was 1.17 to 1.22.
impl Memory for GlMemory {
    #[inline]
    fn lagged_sum(&self) -> f64 {
        #[cold]
        #[inline(never)]
        fn other(memory: &GlMemory) -> f64 {
            match memory {
                GlMemory::Full(m) => m.lagged_sum(),
                GlMemory::Soe(m) => m.lagged_sum(),
                GlMemory::Short(m) => m.lagged_sum(),
            }
        }
        match self {
            GlMemory::Soe(m) => m.lagged_sum(),
            other_kind => other(other_kind),
        }
    }

    #[inline]
    fn lagged_sum_after(&self, newest: f64) -> f64 {
        #[cold]
        #[inline(never)]
        fn other(memory: &GlMemory, newest: f64) -> f64 {
            match memory {
                GlMemory::Full(m) => m.lagged_sum_after(newest),
                GlMemory::Soe(m) => m.lagged_sum_after(newest),
                GlMemory::Short(m) => m.lagged_sum_after(newest),
            }
        }
        match self {
            GlMemory::Soe(m) => m.lagged_sum_after(newest),
            other_kind => other(other_kind, newest),
        }
    }

    #[inline]
    fn push(&mut self, x: f64) {
        #[cold]
        #[inline(never)]
        fn other(memory: &mut GlMemory, x: f64) {
            match memory {
                GlMemory::Full(m) => m.push(x),
                GlMemory::Soe(m) => m.push(x),
                GlMemory::Short(m) => m.push(x),
            }
        }
        match self {
            GlMemory::Soe(m) => m.push(x),
            other_kind => other(other_kind, x),
        }
    }

    fn len(&self) -> usize {
        match self {
            GlMemory::Full(m) => m.len(),
            GlMemory::Soe(m) => m.len(),
            GlMemory::Short(m) => m.len(),
        }
    }
}
