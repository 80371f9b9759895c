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
use std::cell::Cell;
use std::sync::Arc;

/// The exact window of lags 1..=WINDOW.
pub const WINDOW: usize = 16;

/// (lambda_k, c_k, lambda_k^(WINDOW + 1)) of each mode.
type Modes = Vec<(f64, f64, f64)>;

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
    /// How the modes were placed.
    pub method: SoeMethod,
}

/// How a design places its modes. Both meet the tolerance as measured lag by lag over the horizon, which
/// is what the a-priori bound rests on; they differ in how many modes they take for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SoeMethod {
    /// The trapezoidal rule in u = log s of the integral representation, its spacing the coarsest that
    /// meets the tolerance (58 modes for order 0.5 at 1e-9 over 100,001 lags).
    Trapezoidal,
    /// The trapezoidal design at a tenth of the tolerance, reduced by balanced truncation to the fewest
    /// modes that still meet the tolerance (24 for the same order, tolerance and horizon).
    Balanced,
}

fn nodes(order: f64, du: f64, u_min: f64, u_max: f64) -> Vec<(f64, f64, f64)> {
    let scale = -libm::sin(std::f64::consts::PI * order) / std::f64::consts::PI;
    let count = node_count(du, u_min, u_max) as usize;
    (0..count)
        .map(|k| {
            let s = libm::exp(u_min + k as f64 * du);
            let lambda = libm::exp(-s);
            let c = du * scale * libm::pow(libm::expm1(s), order) * s;
            (lambda, c, lambda.powi(WINDOW as i32 + 1))
        })
        .filter(|&(lambda, c, _)| lambda > 0.0 && c != 0.0)
        .collect()
}

/// sum over j in (WINDOW, horizon] of |g_j - approximation|, every lag counted; the sum only grows, so
/// the count stops once it passes `give_up_above` (the design is refused then anyway).
fn measured_error(order: f64, horizon: usize, modes: &[(f64, f64, f64)], give_up_above: f64) -> f64 {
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
        if error > give_up_above {
            break;
        }
    }
    error
}

/// Lags over which the node spacing is searched; the chosen design is then measured over its horizon.
const SEARCH_HORIZON: usize = 20_000;

/// The most exponential modes a design may have: it bounds the cost of a step and, with
/// [`MAX_NARROWINGS`], the cost of the design, which measures its error at every lag of the horizon.
pub const MAX_MODES: usize = 256;

/// How many times the spacing found on the first lags may be narrowed for the whole horizon.
const MAX_NARROWINGS: usize = 4;

fn node_count(du: f64, u_min: f64, u_max: f64) -> f64 {
    ((u_max - u_min) / du).ceil() + 1.0
}

impl SoeDesign {
    /// The design with the fewest modes (halving the node spacing) whose measured l1 weight error over
    /// the horizon is at most `tolerance`.
    pub fn new(order: f64, tolerance: f64, horizon: usize) -> Result<SoeDesign, String> {
        if !(order > 0.0 && order < 1.0) {
            return Err(format!("the exponential-sum memory takes a kernel order in (0, 1), not {order}"));
        }
        if !(tolerance > 0.0 && tolerance < 1.0) {
            return Err(format!("tolerance {tolerance:e} must lie in (0, 1)"));
        }
        let horizon = horizon.max(WINDOW + 1);
        let sine = libm::sin(std::f64::consts::PI * order) / std::f64::consts::PI;
        let log_tolerance = libm::log(1.0 / tolerance);
        // Nodes beyond s_max hardly weigh on lag WINDOW + 1; nodes below s_min (where exp(-j s) ~ 1 for
        // every j up to the horizon) together weigh at most sine N s_min^(1+q) / (1+q).
        let s_max = (log_tolerance + 10.0) / (WINDOW as f64 + 1.0 - order);
        let s_min = libm::pow(0.01 * tolerance * (1.0 + order) / (sine * horizon as f64), 1.0 / (1.0 + order));
        let (u_min, u_max) = (libm::log(s_min), libm::log(s_max) + 0.5);
        let mut exact = [0.0; WINDOW + 1];
        let mut w = Vec::new();
        extend_weights(&mut w, order, WINDOW + 1);
        exact.copy_from_slice(&w);
        let search = horizon.min(SEARCH_HORIZON);
        let design = |du: f64| {
            let modes = nodes(order, du, u_min, u_max);
            let weight_error = measured_error(order, search, &modes, tolerance);
            (modes, weight_error)
        };
        // Halve the node spacing until the tolerance is met, then widen it again by bisection: the
        // error falls geometrically with the spacing, so halving alone overshoots by orders of magnitude.
        let too_many = |du: f64| node_count(du, u_min, u_max) > MAX_MODES as f64;
        let unreachable = |best: f64| {
            format!(
                "no design of at most {MAX_MODES} modes reaches memory_tolerance = {tolerance:e} for order {order} over {horizon} lags \
                 (the error passed {best:.3e}): a larger tolerance is needed"
            )
        };
        let (mut fine, mut coarse) = (1.0, 2.0);
        let mut best = design(fine);
        while best.1 > tolerance {
            coarse = fine;
            fine /= 2.0;
            if too_many(fine) {
                return Err(unreachable(best.1));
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
        let (mut modes, mut weight_error) = best;
        for _ in 0..=MAX_NARROWINGS {
            weight_error = measured_error(order, horizon, &modes, tolerance);
            if weight_error <= tolerance {
                return Ok(SoeDesign {
                    order,
                    tolerance,
                    horizon,
                    exact,
                    modes,
                    weight_error,
                    method: SoeMethod::Trapezoidal,
                });
            }
            spacing *= 0.8;
            if too_many(spacing) {
                break;
            }
            modes = nodes(order, spacing, u_min, u_max);
        }
        Err(unreachable(weight_error))
    }

    /// A design of `method`; see [`SoeDesign::new`] and [`SoeDesign::balanced`].
    pub fn with_method(order: f64, tolerance: f64, horizon: usize, method: SoeMethod) -> Result<SoeDesign, String> {
        match method {
            SoeMethod::Trapezoidal => SoeDesign::new(order, tolerance, horizon),
            SoeMethod::Balanced => SoeDesign::balanced(order, tolerance, horizon),
        }
    }

    /// The design with fewer modes for the same tolerance: the trapezoidal design at a tenth of the
    /// tolerance, whose tail the truncation spends, reduced by balanced truncation over the horizon to the
    /// fewest modes (found by bisection) whose weight error, measured lag by lag as for [`SoeDesign::new`],
    /// meets the tolerance; where the finer design cannot be made or cut, the trapezoidal design for the
    /// tolerance itself, cut the same way. Where no cut has fewer modes than that design, that design (its
    /// `method` says so).
    ///
    /// The weights beyond the exact window are the impulse response of a diagonal system, h_i =
    /// sum_k c_k lambda_k^(WINDOW+1) lambda_k^i, whose coefficients share one sign: with b_k^2 =
    /// |c_k| lambda_k^(WINDOW+1) it is state-space symmetric, so its finite-horizon Gramian P (a closed
    /// form) is both Gramians, balancing is the orthogonal change to P's eigenvectors, and the system
    /// projected on the leading ones is symmetric again: its eigenvalues are the new lambdas, real and
    /// inside the old ones' range, and its input map gives the new coefficients, of the same sign.
    /// Only IEEE operations and the `libm` crate: the same bits on every platform.
    pub fn balanced(order: f64, tolerance: f64, horizon: usize) -> Result<SoeDesign, String> {
        let plain = SoeDesign::new(order, tolerance, horizon)?;
        // Where the finer design cannot be made or cut, the plain one may still be: its measured error is
        // often far below the tolerance.
        let fine = SoeDesign::new(order, tolerance / BALANCED_MARGIN, horizon).ok();
        let cut = fine.iter().chain([&plain]).find_map(|base| {
            let (modes, weight_error) = base.cut(tolerance)?;
            (modes.len() < plain.modes.len()).then_some((base, modes, weight_error))
        });
        Ok(match cut {
            Some((base, modes, weight_error)) => {
                SoeDesign { tolerance, modes, weight_error, method: SoeMethod::Balanced, ..base.clone() }
            }
            None => plain,
        })
    }

    /// This design cut by balanced truncation to the fewest modes whose measured weight error over the
    /// horizon meets `tolerance`, with that error; None where no cut does.
    fn cut(&self, tolerance: f64) -> Option<(Modes, f64)> {
        let reduction = Reduction::of(self)?;
        let error_within = |r: usize, lags: usize| {
            let modes = reduction.modes(r)?;
            let weight_error = measured_error(self.order, lags, &modes, tolerance);
            (weight_error <= tolerance).then_some((modes, weight_error))
        };
        // The error falls with the modes kept: bisection on the first lags, between a count that fails
        // and all of the design's (rotated, they meet its own tolerance); then the count grows until the
        // whole horizon meets the tolerance too, as in `new`.
        let search = self.horizon.min(SEARCH_HORIZON);
        let (mut failing, mut meeting) = (0, self.modes.len());
        while meeting - failing > 1 {
            let middle = (failing + meeting) / 2;
            match error_within(middle, search) {
                Some(_) => meeting = middle,
                None => failing = middle,
            }
        }
        (meeting..=self.modes.len()).find_map(|r| error_within(r, self.horizon))
    }

    /// The a-priori bound on |SoeGl - FullGl| for D^alpha in split form: h^-alpha times the l1 weight
    /// error times max |input|, valid while the sample count stays within the horizon.
    pub fn bound(&self, step: f64, alpha: f64, max_input: f64) -> f64 {
        libm::pow(step, -alpha) * self.weight_error * max_input
    }
}

/// The tolerance of the design a balanced one is reduced from, as a fraction of its own: the reduction's
/// error then has nine tenths of the tolerance to spend.
const BALANCED_MARGIN: f64 = 10.0;

/// A design's system in the coordinates of its Gramian's eigenvectors, largest first, ready to be cut.
struct Reduction {
    /// Per mode: 1 - lambda (exact for lambda >= 1/2).
    decay: Vec<f64>,
    /// Per mode: b = sqrt(|c| lambda^(WINDOW+1)).
    input: Vec<f64>,
    /// The eigenvectors of P, column by column, in order of decreasing eigenvalue.
    basis: Vec<Vec<f64>>,
    sign: f64,
}

impl Reduction {
    fn of(design: &SoeDesign) -> Option<Reduction> {
        let sign = design.modes.first()?.1.signum();
        if design.modes.iter().any(|m| m.1.signum() != sign || !(m.0 > 0.0 && m.0 < 1.0)) {
            return None;
        }
        let k = design.modes.len();
        // h_i for i in 0..lags: the lags WINDOW+1 ..= horizon.
        let lags = (design.horizon - WINDOW) as f64;
        let rate: Vec<f64> = design.modes.iter().map(|m| -libm::log(m.0)).collect();
        let input: Vec<f64> = design.modes.iter().map(|m| libm::sqrt((m.1 * m.2).abs())).collect();
        // P_ij = b_i b_j sum_{n < lags} (lambda_i lambda_j)^n.
        let gramian = nalgebra::DMatrix::from_fn(k, k, |i, j| {
            let rate = rate[i] + rate[j];
            input[i] * input[j] * libm::expm1(-lags * rate) / libm::expm1(-rate)
        });
        if gramian.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let eigen = nalgebra::SymmetricEigen::new(gramian);
        let mut by_size: Vec<usize> = (0..k).collect();
        by_size.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        let basis = by_size.iter().map(|&c| eigen.eigenvectors.column(c).iter().copied().collect()).collect();
        Some(Reduction { decay: design.modes.iter().map(|m| 1.0 - m.0).collect(), input, basis, sign })
    }

    /// The modes of the system cut to its `r` leading directions; None where one would not decay.
    fn modes(&self, r: usize) -> Option<Modes> {
        let basis = &self.basis[..r];
        // V_r^T (I - A) V_r and V_r^T b, summed in mode order (no matrix product of nalgebra's, whose
        // kernels differ from CPU to CPU).
        let projected = nalgebra::DMatrix::from_fn(r, r, |a, b| {
            basis[a].iter().zip(&basis[b]).zip(&self.decay).map(|((x, y), d)| x * d * y).sum::<f64>()
        });
        let input: Vec<f64> =
            basis.iter().map(|v| v.iter().zip(&self.input).map(|(x, b)| x * b).sum::<f64>()).collect();
        let eigen = nalgebra::SymmetricEigen::new(projected);
        let mut modes = Vec::with_capacity(r);
        for (k, &decay) in eigen.eigenvalues.iter().enumerate() {
            if !(decay > 0.0 && decay < 1.0) {
                return None;
            }
            let lambda = 1.0 - decay;
            let b = eigen.eigenvectors.column(k).iter().zip(&input).map(|(w, b)| w * b).sum::<f64>();
            let far = lambda.powi(WINDOW as i32 + 1);
            let c = self.sign * b * b / far;
            if !(far > 0.0 && c.is_finite() && c != 0.0) {
                return None;
            }
            modes.push((lambda, c, far));
        }
        modes.sort_by(|a, b| b.0.total_cmp(&a.0));
        Some(modes)
    }
}

/// The modes as separate arrays padded to a multiple of LANES with zero modes, and the exact weights,
/// for the hot loops.
#[derive(Clone, Debug, PartialEq)]
struct Lanes {
    lambda: Chunks,
    weight: Chunks,
    far: Chunks,
    /// g_1 ..= g_WINDOW, against lags 1 ..= WINDOW.
    exact: Aligned<[f64; WINDOW]>,
    /// g_2 ..= g_WINDOW and a zero: the exact weights one lag later.
    shifted: Aligned<[f64; WINDOW]>,
    /// The chunks of LANES modes that every column holds.
    chunks: usize,
    /// The form the passes over memories of these lanes take: found once, here.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    form: PassForm,
}

/// The forms of the pass over the memories (`push_pass`): the portable one, and where the CPU has them
/// (every x86_64 CPU since 2011 has AVX; Zen 4 and 5 and Intel's server CPUs since 2017 have AVX-512),
/// ones on four-wide and on eight-wide registers, which the compiler does not find by itself. Every form
/// multiplies and adds lane by lane in the same order for each memory, with no fused multiply-add, so
/// all give the same bits: the choice, made at run time, is only about speed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassForm {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl PassForm {
    /// Every form, the slowest first.
    const ALL: &[PassForm] = &[
        PassForm::Portable,
        #[cfg(target_arch = "x86_64")]
        PassForm::Avx,
        #[cfg(target_arch = "x86_64")]
        PassForm::Avx512,
    ];

    /// Whether this CPU has what the form needs.
    pub fn runs_here(self) -> bool {
        match self {
            PassForm::Portable => true,
            #[cfg(target_arch = "x86_64")]
            PassForm::Avx => std::arch::is_x86_feature_detected!("avx"),
            #[cfg(target_arch = "x86_64")]
            PassForm::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
        }
    }

    /// The fastest form this CPU can take: the one every memory takes when it is made.
    pub fn fastest() -> PassForm {
        PassForm::available().last().copied().unwrap_or(PassForm::Portable)
    }

    /// The forms this CPU can take, the slowest first.
    pub fn available() -> Vec<PassForm> {
        PassForm::ALL.iter().copied().filter(|form| form.runs_here()).collect()
    }
}

const LANES: usize = 4;

#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
struct Aligned<T>(T);

impl<T> std::ops::Deref for Aligned<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

impl<T> std::ops::DerefMut for Aligned<T> {
    fn deref_mut(&mut self) -> &mut T {
        &mut self.0
    }
}

/// The numbers of LANES modes or lags, one per lane.
type Lane = [f64; LANES];

/// LANES numbers on a 32-byte boundary: a four-wide load or store of them never straddles two cache
/// lines, which cost Zen 4 about a sixth more per SoeGl step at K = 58 than aligned numbers (the
/// allocator aligns a `Vec<f64>` to 16 bytes only).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
struct Chunk(Lane);

/// Two chunks on a 64-byte boundary, so that the eight-wide loads and stores of the AVX-512 form never
/// straddle two cache lines either.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
struct Block([Chunk; 2]);

/// Numbers padded with zeros to whole chunks, seen as one slice of them; held in whole blocks, whose
/// last chunk, where their count is odd, is no part of the slice: a design's columns in a Vec of just
/// those blocks, a memory's modes in room of a fixed size (`ModeChunks`), of which the blocks past the
/// slice are no part either. `chunks` is set only where the blocks are made, never more than they hold.
#[derive(Clone, Debug, PartialEq)]
struct Chunks<B = Vec<Block>> {
    blocks: B,
    chunks: usize,
}

/// The blocks that hold the most modes a design may have.
const MODE_BLOCKS: usize = MAX_MODES.div_ceil(2 * LANES);

/// A memory's modes, held in its `State`, with room for the most modes a design may have.
type ModeChunks = Chunks<[Block; MODE_BLOCKS]>;

impl ModeChunks {
    /// Room for `numbers` zeros, or None where they are more than a design may have.
    fn room(numbers: usize) -> Option<ModeChunks> {
        let chunks = numbers.div_ceil(LANES);
        (chunks.div_ceil(2) <= MODE_BLOCKS).then(|| Chunks { blocks: [Block::default(); MODE_BLOCKS], chunks })
    }
}

impl Chunks {
    fn of(numbers: &[f64]) -> Chunks {
        let count = numbers.len().div_ceil(LANES);
        let mut chunks = Chunks { blocks: vec![Block::default(); count.div_ceil(2)], chunks: count };
        chunks[..numbers.len()].copy_from_slice(numbers);
        chunks
    }
}

impl<B: AsRef<[Block]>> std::ops::Deref for Chunks<B> {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        let blocks = self.blocks.as_ref();
        debug_assert!(self.chunks <= 2 * blocks.len());
        // SAFETY: a Block is two Chunks and a Chunk LANES numbers, with no padding (see the assertions
        // below), so the blocks hold 2 LANES numbers each in a row, and at least `chunks` LANES in all.
        unsafe { std::slice::from_raw_parts(blocks.as_ptr().cast::<f64>(), self.chunks * LANES) }
    }
}

impl<B: AsRef<[Block]> + AsMut<[Block]>> std::ops::DerefMut for Chunks<B> {
    fn deref_mut(&mut self) -> &mut [f64] {
        let blocks = self.blocks.as_mut();
        debug_assert!(self.chunks <= 2 * blocks.len());
        // SAFETY: as for deref, borrowed mutably.
        unsafe { std::slice::from_raw_parts_mut(blocks.as_mut_ptr().cast::<f64>(), self.chunks * LANES) }
    }
}

const _: () = assert!(std::mem::size_of::<Chunk>() == LANES * std::mem::size_of::<f64>());
const _: () = assert!(std::mem::size_of::<Block>() == 2 * std::mem::size_of::<Chunk>());

impl Lanes {
    fn of(design: &SoeDesign) -> Lanes {
        let mut exact = [0.0; WINDOW];
        exact.copy_from_slice(&design.exact[1..]);
        let mut shifted = [0.0; WINDOW];
        shifted[..WINDOW - 1].copy_from_slice(&design.exact[2..]);
        let column = |pick: fn(&(f64, f64, f64)) -> f64| Chunks::of(&design.modes.iter().map(pick).collect::<Vec<_>>());
        Lanes::new([column(|m| m.0), column(|m| m.1), column(|m| m.2)], exact, shifted)
    }

    fn new([lambda, weight, far]: [Chunks; 3], exact: [f64; WINDOW], shifted: [f64; WINDOW]) -> Lanes {
        let chunks = lambda.len().min(weight.len()).min(far.len()) / LANES;
        Lanes {
            lambda,
            weight,
            far,
            exact: Aligned(exact),
            shifted: Aligned(shifted),
            chunks,
            form: PassForm::fastest(),
        }
    }

    fn window_weights(&self, kind: WindowWeights) -> &[f64; WINDOW] {
        match kind {
            WindowWeights::Exact => &self.exact,
            WindowWeights::Shifted => &self.shifted,
        }
    }

    /// The window against the weights of `kind`, in the portable form: the sum the AVX pass makes, the
    /// same numbers added in the same order.
    #[inline(always)]
    fn window_sum(&self, lags: &[f64; WINDOW], kind: WindowWeights) -> f64 {
        reduce(dot_lanes(self.window_weights(kind), lags))
    }
}

/// What a push computes for the queries until the next one: one sum of the window, and the weights
/// against the modes one push later (read by the pass before it moves them on), their lanes added as
/// far as every query adds them (the pass adds them in the registers that hold them).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Sums {
    /// The window against `window_weights`.
    window: f64,
    window_weights: WindowWeights,
    weighted_ahead: Pair,
}

/// The weights of a sum of the window: `lagged_sum`'s, g_j against lag j, or `lagged_sum_after`'s,
/// g_(j+1) against lag j. A memory's queries are of one kind (the law asks the acceleration's memories
/// for the sum after the newest sample, the others for the sum), so a push sums the window for the kind
/// of the last query, and a query of the other kind sums it itself, the same numbers in the same order.
/// A push that made both sums would cost every memory the other's work, about a twentieth of a SoeGl
/// step on Zen 4, where the CPU holds about one push's instructions at a time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum WindowWeights {
    #[default]
    Exact,
    Shifted,
}

/// A dot product's lanes added in pairs, (l0 + l1, l2 + l3): the dot product is their sum, and a query
/// adds another number between them.
type Pair = [f64; 2];

/// A memory that may be a SoeGl: what a pass over several memories takes, as SoeGl or GlMemory.
pub(crate) trait AsSoeGl {
    fn as_soe_gl(&mut self) -> Option<&mut SoeGl>;
}

impl AsSoeGl for SoeGl {
    #[inline]
    fn as_soe_gl(&mut self) -> Option<&mut SoeGl> {
        Some(self)
    }
}

impl<T: AsSoeGl + ?Sized> AsSoeGl for &mut T {
    #[inline]
    fn as_soe_gl(&mut self) -> Option<&mut SoeGl> {
        (**self).as_soe_gl()
    }
}

/// The pass over the windows and the modes of N memories of one design, every one a SoeGl (a memory
/// that is not is left out), in the form the design's lanes chose when they were made (`PassForm`): a push
/// then does not ask the CPU's features again. A memory's bits do not depend on the others in its pass.
/// The sums go straight into each memory, and the portable form is not inlined: the call around the
/// other forms is then a few instructions, which every push pays.
/// The memories come as pointers to their states, which a caller can gather from memories of any kind
/// without moving them into a new array.
/// Each memory's sample is shifted into its window by the pass itself (`State::shift_in`), not before
/// it: the new position of the window and the sample then stay in registers, not read back from the
/// memory just after they were stored.
/// SAFETY: each pointer is to the state of a live SoeGl, no two to the same, and nothing else reads or
/// writes them until the pass returns.
unsafe fn push_pass<const N: usize>(memories: [*mut State; N], xs: [f64; N]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(&first) = memories.first() {
        // SAFETY: the memory is live, by the caller; each form is chosen only where the CPU has it, and
        // the memories are as this function's caller says.
        match unsafe { &*first }.lanes.form {
            PassForm::Avx512 => return unsafe { wide::push_pass_512(memories, xs) },
            PassForm::Avx => return unsafe { wide::push_pass(memories, xs) },
            PassForm::Portable => {}
        }
    }
    // SAFETY: as this function's caller says.
    unsafe { push_pass_portable(memories, xs) }
}

/// The lanes of a dot product added in pairs.
#[inline(always)]
fn pair(acc: Lane) -> Pair {
    [acc[0] + acc[1], acc[2] + acc[3]]
}

/// The lanes of a dot product summed in the one order every caller uses.
#[inline(always)]
fn reduce(acc: Lane) -> f64 {
    let [low, high] = pair(acc);
    low + high
}

/// sum_i a_i b_i by lane: lane l sums the products at l, l + LANES, ... in that order.
#[inline(always)]
fn dot_lanes(a: &[f64], b: &[f64]) -> Lane {
    let mut acc = [0.0; LANES];
    for (ca, cb) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
        for lane in 0..LANES {
            acc[lane] += ca[lane] * cb[lane];
        }
    }
    acc
}

/// The AVX and AVX-512 forms of `push_pass_portable`, operation for operation.
#[cfg(target_arch = "x86_64")]
mod wide {
    use super::{LANES, Lanes, Pair, State, Sums, WINDOW, lags_of};
    use std::arch::x86_64::{
        __m128d, __m256d, __m512d, _mm_cvtsd_f64, _mm_hadd_pd, _mm_set_pd, _mm_storeu_pd, _mm256_add_pd,
        _mm256_castpd128_pd256, _mm256_castpd256_pd128, _mm256_extractf128_pd, _mm256_insertf128_pd, _mm256_loadu_pd,
        _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd, _mm512_add_pd, _mm512_castpd512_pd256, _mm512_extractf64x4_pd,
        _mm512_loadu_pd, _mm512_mul_pd, _mm512_set1_pd, _mm512_storeu_pd,
    };

    /// Four lanes from `x[4 c ..]`; the callers keep 4 c + 4 within the slice.
    #[inline]
    #[target_feature(enable = "avx")]
    unsafe fn load(x: &[f64], c: usize) -> __m256d {
        debug_assert!(LANES * c + LANES <= x.len());
        // SAFETY: by the caller, the four numbers lie within x.
        unsafe { _mm256_loadu_pd(x.as_ptr().add(LANES * c)) }
    }

    /// The eight lanes of chunks 2 p and 2 p + 1 from `x`; the callers keep 8 p + 8 within the slice.
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn load_two(x: &[f64], p: usize) -> __m512d {
        debug_assert!(2 * LANES * p + 2 * LANES <= x.len());
        // SAFETY: by the caller, the eight numbers lie within x.
        unsafe { _mm512_loadu_pd(x.as_ptr().add(2 * LANES * p)) }
    }

    /// Lags 1 to 4, lag 1 being `newest`, the sample the push just wrote. Written as eight bytes, lags 1
    /// to 3 may still be in the store queue: a load of 32 bytes over them would wait for those stores to
    /// reach the cache, a third of a SoeGl step at K = 24 on Zen 4. Loads of the stores' own width take
    /// their numbers straight from the stores.
    #[inline]
    #[target_feature(enable = "avx")]
    fn newest_lags(lags: &[f64; WINDOW], newest: f64) -> __m256d {
        // SAFETY: the three are numbers of the array. Volatile, each one: the compiler would otherwise
        // merge them into wider loads.
        let [l2, l3, l4] = std::array::from_fn(|j| unsafe { std::ptr::read_volatile(&lags[j + 1]) });
        _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_set_pd(l2, newest)), _mm_set_pd(l4, l3))
    }

    /// `super::pair` of the lanes, added in registers: the adds of the pairs are the same.
    #[inline]
    #[target_feature(enable = "avx")]
    fn pairs(v: __m256d) -> __m128d {
        _mm_hadd_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd::<1>(v))
    }

    #[inline]
    #[target_feature(enable = "avx")]
    fn pair_of(v: __m256d) -> Pair {
        let mut out = [0.0; 2];
        // SAFETY: out holds two numbers.
        unsafe { _mm_storeu_pd(out.as_mut_ptr(), pairs(v)) };
        out
    }

    /// `super::reduce` of the lanes.
    #[inline]
    #[target_feature(enable = "avx")]
    fn reduced(v: __m256d) -> f64 {
        let p = pairs(v);
        _mm_cvtsd_f64(_mm_hadd_pd(p, p))
    }

    /// The memories in groups of at most `$size`, each group one pass over the modes, by `$group`: each
    /// chunk's coefficients are loaded once for a group, from the first memory's lanes, which are every
    /// memory's, as their design is. A memory's numbers do not depend on its group. `$n` are the sizes
    /// of a last group smaller than `$size`.
    macro_rules! in_groups {
        ($group:ident, $size:literal, $memories:expr, $xs:expr, $($n:literal)*) => {{
            let (memories, xs) = ($memories, $xs);
            let mut start = 0;
            while start < N {
                // N is a constant, so each group's size is one too.
                // SAFETY: as the caller of the function this expands in says, for each group of its memories.
                unsafe {
                    match N - start {
                        $($n => $group::<$n>(
                            memories[start..].try_into().expect("a last group"),
                            xs[start..].try_into().expect("a last group"),
                        ),)*
                        _ => $group::<$size>(
                            memories[start..start + $size].try_into().expect("a group"),
                            xs[start..start + $size].try_into().expect("a group"),
                        ),
                    }
                }
                start += $size;
            }
        }};
    }

    /// The AVX form.
    /// SAFETY: AVX, and the memories as for `super::push_pass`.
    #[target_feature(enable = "avx")]
    pub(super) unsafe fn push_pass<const N: usize>(memories: [*mut State; N], xs: [f64; N]) {
        // Each memory holds two registers through the pass (its sum and the sample that moves its modes
        // on), beside the chunk's three coefficients: three memories fit AVX's sixteen registers; six
        // spilled some to the stack at every chunk (the controller's six memories: 995 instructions a
        // loop step in one pass, 968 in two groups).
        in_groups!(group, 3, memories, xs, 1 2)
    }

    /// The AVX-512 form: two chunks a turn, their products added into each memory's four lanes as two
    /// chunks one after the other, as the other forms add them.
    /// SAFETY: AVX-512F, and the memories as for `super::push_pass`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn push_pass_512<const N: usize>(memories: [*mut State; N], xs: [f64; N]) {
        // Thirty-two registers: the controller's six memories in one group.
        in_groups!(group_512, 6, memories, xs, 1 2 3 4 5)
    }

    /// The start of a pass over a group: each memory's sample shifted in; then the design's columns, from
    /// the first memory's lanes, the chunks every memory and the columns hold, each memory's modes, the
    /// sample that moves each memory's modes on, and each memory's head. None for no memories.
    /// SAFETY: as for `push_pass`, for the group; the columns live while the first memory does, and the
    /// pass writes only the memories' windows, modes and sums, never the lanes.
    #[inline]
    #[target_feature(enable = "avx")]
    unsafe fn start<'a, const N: usize>(memories: [*mut State; N], xs: [f64; N]) -> Option<Group<'a, N>> {
        let &first = memories.first()?;
        // Every shift before the lanes are borrowed: a shift borrows its whole memory.
        let mut heads = [0; N];
        for ((&memory, x), head) in memories.iter().zip(xs).zip(&mut heads) {
            // SAFETY: by the caller, the memory is live and this pass's alone.
            *head = unsafe { (*memory).shift_in(x) };
        }
        // SAFETY: as this function's caller says.
        let lanes: &'a Lanes = unsafe { &(*first).lanes };
        let mut chunks = lanes.chunks;
        // Each memory's pointer in a register, not read again through the memory at every chunk.
        let mut modes = [std::ptr::null_mut(); N];
        let mut next_leaving = [0.0; N];
        for i in 0..N {
            // SAFETY: by the caller, memory i is live and this pass's alone. Field by field, never the
            // whole memory: the first one's lanes are borrowed above.
            let (m_modes, window) = unsafe { (&mut (*memories[i]).modes, &(*memories[i]).window) };
            chunks = chunks.min(m_modes.chunks);
            modes[i] = m_modes.as_mut_ptr();
            next_leaving[i] = lags_of(window, heads[i])[WINDOW - 2];
        }
        Some(Group { columns: Columns::of(lanes), chunks, modes, next_leaving, heads })
    }

    /// What `start` finds for a group's pass.
    struct Group<'a, const N: usize> {
        columns: Columns<'a>,
        /// The chunks every memory and the columns hold.
        chunks: usize,
        modes: [*mut f64; N],
        next_leaving: [f64; N],
        heads: [usize; N],
    }

    /// The design's columns as slices, taken once for a pass: read through the lanes at every chunk,
    /// their addresses were read again after each store into the modes, which could have been the
    /// Vecs' own.
    #[derive(Clone, Copy)]
    struct Columns<'a> {
        lambda: &'a [f64],
        far: &'a [f64],
        weight: &'a [f64],
    }

    impl Columns<'_> {
        fn of(lanes: &Lanes) -> Columns<'_> {
            Columns { lambda: &lanes.lambda, far: &lanes.far, weight: &lanes.weight }
        }
    }

    /// One chunk of a group's pass: the modes at 4 c one push later added into the sums, then the modes
    /// two pushes later stored over them.
    /// SAFETY: c < len / 4 for every memory's modes and the columns, so that the loads and the store of
    /// four numbers at 4 c lie within them; the modes as for `start`.
    #[inline]
    #[target_feature(enable = "avx")]
    unsafe fn chunk<const N: usize>(
        c: usize,
        columns: Columns,
        modes: [*mut f64; N],
        next_leaving: [__m256d; N],
        sum: &mut [__m256d; N],
    ) {
        // SAFETY: as this function's caller says.
        unsafe {
            let (lambda, far, weight) = (load(columns.lambda, c), load(columns.far, c), load(columns.weight, c));
            for i in 0..N {
                let z = _mm256_loadu_pd(modes[i].add(LANES * c));
                sum[i] = _mm256_add_pd(sum[i], _mm256_mul_pd(weight, z));
                let later = _mm256_add_pd(_mm256_mul_pd(lambda, z), _mm256_mul_pd(far, next_leaving[i]));
                _mm256_storeu_pd(modes[i].add(LANES * c), later);
            }
        }
    }

    /// The end of a pass over a group: each memory's window (at its head, from `start`) against the
    /// weights of its last query, and its sums stored.
    /// SAFETY: as for `start`; the pointers into the modes and the first memory's lanes no longer used.
    #[inline]
    #[target_feature(enable = "avx")]
    unsafe fn finish<const N: usize>(memories: [*mut State; N], xs: [f64; N], heads: [usize; N], sum: [__m256d; N]) {
        for (((memory, sum), x), head) in memories.into_iter().zip(sum).zip(xs).zip(heads) {
            // SAFETY: as this function's caller says.
            let m = unsafe { &mut *memory };
            let lags = lags_of(&m.window, head);
            let kind = m.last_query.get();
            let weights = m.lanes.window_weights(kind);
            let mut window = _mm256_set1_pd(0.0);
            for c in 0..WINDOW / LANES {
                // SAFETY: both arrays hold WINDOW numbers.
                unsafe {
                    let lag = if c == 0 { newest_lags(lags, x) } else { load(lags, c) };
                    window = _mm256_add_pd(window, _mm256_mul_pd(load(weights, c), lag));
                }
            }
            m.sums = Sums { window: reduced(window), window_weights: kind, weighted_ahead: pair_of(sum) };
        }
    }

    /// `push_pass` of one group.
    /// SAFETY: as for `push_pass`.
    #[inline]
    #[target_feature(enable = "avx")]
    unsafe fn group<const N: usize>(memories: [*mut State; N], xs: [f64; N]) {
        // SAFETY: as this function's caller says.
        let Some(Group { columns, chunks, modes, next_leaving, heads }) = (unsafe { start(memories, xs) }) else {
            return;
        };
        let next_leaving = next_leaving.map(|x| _mm256_set1_pd(x));
        let mut sum = [_mm256_set1_pd(0.0); N];
        // Four chunks a turn: the loop's own count and branch then cost a quarter as much.
        // SAFETY (of the chunks): c < chunks, which every memory's modes and the lanes hold.
        for four in 0..chunks / 4 {
            for c in 4 * four..4 * four + 4 {
                unsafe { chunk(c, columns, modes, next_leaving, &mut sum) };
            }
        }
        // The last one to three chunks in straight lines, each count its own (a SoeGl step at K = 58,
        // fifteen chunks: 257 instructions, against 268 in a loop and 264 as three chunks each under
        // its own test).
        let last = chunks / 4 * 4;
        // SAFETY (of the chunks): as above, last + chunks % 4 = chunks.
        unsafe {
            match chunks % 4 {
                3 => {
                    chunk(last, columns, modes, next_leaving, &mut sum);
                    chunk(last + 1, columns, modes, next_leaving, &mut sum);
                    chunk(last + 2, columns, modes, next_leaving, &mut sum);
                }
                2 => {
                    chunk(last, columns, modes, next_leaving, &mut sum);
                    chunk(last + 1, columns, modes, next_leaving, &mut sum);
                }
                1 => chunk(last, columns, modes, next_leaving, &mut sum),
                _ => {}
            }
        }
        // SAFETY: as this function's caller says.
        unsafe { finish(memories, xs, heads, sum) }
    }

    /// `push_pass_512` of one group.
    /// SAFETY: as for `push_pass_512`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn group_512<const N: usize>(memories: [*mut State; N], xs: [f64; N]) {
        // SAFETY: as this function's caller says.
        let Some(Group { columns, chunks, modes, next_leaving, heads }) = (unsafe { start(memories, xs) }) else {
            return;
        };
        let next_leaving_two = next_leaving.map(|x| _mm512_set1_pd(x));
        let mut sum = [_mm256_set1_pd(0.0); N];
        // SAFETY (of the loads and stores): 2 p + 1 < chunks, which every memory's modes and the lanes
        // hold.
        for p in 0..chunks / 2 {
            unsafe {
                let (lambda, far, weight) =
                    (load_two(columns.lambda, p), load_two(columns.far, p), load_two(columns.weight, p));
                for i in 0..N {
                    let z = _mm512_loadu_pd(modes[i].add(2 * LANES * p));
                    let products = _mm512_mul_pd(weight, z);
                    sum[i] = _mm256_add_pd(sum[i], _mm512_castpd512_pd256(products));
                    sum[i] = _mm256_add_pd(sum[i], _mm512_extractf64x4_pd::<1>(products));
                    let later = _mm512_add_pd(_mm512_mul_pd(lambda, z), _mm512_mul_pd(far, next_leaving_two[i]));
                    _mm512_storeu_pd(modes[i].add(2 * LANES * p), later);
                }
            }
        }
        if chunks % 2 == 1 {
            // SAFETY: chunks - 1 < chunks.
            unsafe { chunk(chunks - 1, columns, modes, next_leaving.map(|x| _mm256_set1_pd(x)), &mut sum) };
        }
        // SAFETY: as this function's caller says.
        unsafe { finish(memories, xs, heads, sum) }
    }
}

/// For each memory: its sample shifted in; the window against the weights of its last query; sum_k w_k
/// z_k of the modes one push later; and z_k <- lambda_k z_k + far_k s, the modes two pushes later, with
/// s the sample now at lag WINDOW - 1, which leaves the window into them at the next push. All by lane.
/// SAFETY: the memories as for `push_pass`.
#[inline(never)]
unsafe fn push_pass_portable<const N: usize>(memories: [*mut State; N], xs: [f64; N]) {
    for (memory, x) in memories.into_iter().zip(xs) {
        // SAFETY: by the caller, the memory is live and this pass's alone.
        let m = unsafe { &mut *memory };
        m.shift_in(x);
        let State { lanes: l, window, head, modes, sums, last_query, .. } = m;
        let lags = lags_of(window, *head);
        let next_leaving = lags[WINDOW - 2];
        let mut acc = [0.0; LANES];
        let chunks = modes
            .chunks_exact_mut(LANES)
            .zip(l.weight.chunks_exact(LANES).zip(l.lambda.chunks_exact(LANES).zip(l.far.chunks_exact(LANES))));
        for (z, (w, (lambda, far))) in chunks {
            for lane in 0..LANES {
                acc[lane] += w[lane] * z[lane];
                z[lane] = lambda[lane] * z[lane] + far[lane] * next_leaving;
            }
        }
        let kind = last_query.get();
        *sums = Sums { window: l.window_sum(lags, kind), window_weights: kind, weighted_ahead: pair(acc) };
    }
}

#[derive(Clone, Debug)]
pub struct SoeGl {
    design: Arc<SoeDesign>,
    state: Box<State>,
}

/// Everything of a memory that a push reads or writes, but the numbers of the design's columns, in one
/// page of its own, laid out alike in every memory: no other number of a memory's that a push stores then
/// matches its modes' addresses in the low 12 bits, on which a later load may wait for an earlier store
/// still in flight (4K aliasing; what the slow placements had in common, though not counted, as no
/// counter of it can be read here). With the modes in an allocation of their own, where they fell modulo
/// 4 KiB against the numbers a push stores just before it loads them (window, head, sums) was a matter
/// of the heap: on Zen 5 the AVX form measured 1.00 to 1.18 times the C floor at K = 58 by where a
/// 64-byte pad put the memory against its modes (sixteen places), and 0.98 to 1.06 with both in this
/// page, wherever the pads put it (fifty runs). A page of its own also keeps one memory's modes off the
/// other memories' numbers in a pass over several. The columns are only loaded, never stored, and where
/// the pads put them made no difference.
#[derive(Clone, Debug)]
#[repr(C, align(4096))]
struct State {
    /// In the memory itself, not behind a shared pointer: the pass then finds its columns with one load
    /// fewer before its first (Zen 4: about 0.04 off the ratio to the C floor at K = 58).
    lanes: Lanes,
    /// Lags 1..=WINDOW are `window[head..head + WINDOW]`, newest first: each sample is written twice,
    /// WINDOW apart, so that the window is always one contiguous slice. Unfilled lags are zero.
    window: Aligned<[f64; 2 * WINDOW]>,
    head: usize,
    count: usize,
    /// The modes two pushes later, z_k = sum_{j > WINDOW} lambda_k^j x_(n+2-j), padded like the lanes:
    /// the modes one push later moved on by the sample now at lag WINDOW - 1, which leaves the window at
    /// the next push (the modes at any push depend only on the samples that left the window before it).
    /// The queries need the modes now and one push later only as their weighted sums (`weighted`,
    /// `Sums::weighted_ahead`). Kept two pushes ahead, so that each push is one pass over them, in
    /// place, which sums the modes one push later as it loads them, before it moves them on: the sums
    /// then wait for no arithmetic of this push. Kept one push ahead, the pass summed the modes it had
    /// just computed from the sample leaving, and the chain of adds began only once that sample was
    /// loaded (on Zen 5, C code of this order 1.05 to 1.17 times the C floor at K = 58 over 64 stack
    /// depths, C code of the other 1.04 to 1.34 at single depths; this code in its AVX form 0.93 to 0.99
    /// times the one-push-ahead code's over 64 depths).
    /// In place, at one address: a pass reads the modes that the last one stored, at addresses it knows
    /// without reading anything the push has just written (two buffers swapped, or a flag choosing
    /// between them, cost Zen 4 about an eighth more per SoeGl step at K = 58, waiting for those stores).
    /// Held here, with room for MAX_MODES, so that they share the page of the numbers a push stores.
    modes: ModeChunks,
    /// sum_k w_k z_k of the modes now, by pairs of lanes, the modes' part of `lagged_sum`: the
    /// `weighted_ahead` of the push before, the same numbers summed the same way.
    weighted: Pair,
    /// The sums for the queries, made by the last push.
    sums: Sums,
    /// The kind of the last query, whose sum of the window the next push makes.
    last_query: Cell<WindowWeights>,
}

// The state fits its page: the modes' room, the window and the rest.
const _: () = assert!(std::mem::size_of::<State>() == 4096);

/// Equal memories hold the same numbers; which sum of the window the last push made is left out, as
/// the queries answer the same either way.
impl PartialEq for SoeGl {
    fn eq(&self, other: &SoeGl) -> bool {
        let (a, b) = (&self.state, &other.state);
        self.design == other.design
            && a.lags() == b.lags()
            && a.count == b.count
            && a.modes[..] == b.modes[..]
            && a.weighted == b.weighted
            && a.sums.weighted_ahead == b.sums.weighted_ahead
    }
}

/// Lags 1..=WINDOW of a window whose newest sample is at `head`.
#[inline(always)]
fn lags_of(window: &[f64; 2 * WINDOW], head: usize) -> &[f64; WINDOW] {
    // head < WINDOW always; the mask says so to the compiler, which then checks nothing.
    let head = head % WINDOW;
    window[head..head + WINDOW].try_into().expect("WINDOW numbers")
}

impl SoeGl {
    /// An empty memory of the design; refused where the design has more modes than [`MAX_MODES`], which
    /// no design this crate makes has.
    pub fn new(design: Arc<SoeDesign>) -> Result<Self, String> {
        let lanes = Lanes::of(&design);
        let modes = ModeChunks::room(lanes.lambda.len()).ok_or_else(|| {
            format!("an exponential-sum memory holds at most {MAX_MODES} modes, not {}", design.modes.len())
        })?;
        // All zeros: the modes one push later and every sum of an empty memory.
        let state = Box::new(State {
            lanes,
            window: Aligned([0.0; 2 * WINDOW]),
            head: 0,
            count: 0,
            modes,
            weighted: [0.0; 2],
            sums: Sums::default(),
            last_query: Cell::new(WindowWeights::default()),
        });
        Ok(SoeGl { design, state })
    }

    pub fn design(&self) -> &SoeDesign {
        &self.design
    }

    /// The form of the pass this memory's pushes take.
    pub fn pass_form(&self) -> PassForm {
        self.state.lanes.form
    }

    /// Makes this memory's pushes take `form`, not the fastest the CPU has: for benchmarks of the form a
    /// CPU without the wider registers takes. The bits are the same in every form. A form this CPU
    /// cannot run is refused. A pass over several memories takes the first one's form.
    pub fn take_pass_form(&mut self, form: PassForm) -> Result<(), String> {
        if !form.runs_here() {
            return Err(format!("this CPU cannot run the {form:?} form of the exponential-sum pass"));
        }
        self.state.lanes.form = form;
        Ok(())
    }

    /// Pushes xs[i] into memories[i]: where they share one design, one pass over the modes for all of
    /// them, each chunk of the design's numbers loaded once. Each memory gets the bits its own push
    /// would give.
    pub fn push_together<const N: usize>(mut memories: [&mut SoeGl; N], xs: [f64; N]) {
        if !push_together(&mut memories, xs) {
            for (memory, x) in memories.into_iter().zip(xs) {
                memory.push(x);
            }
        }
    }

    /// Numbers that restore the memory: count, the window (lag 1 first), the modes two pushes later,
    /// and the weighted sums of the modes now and one push later, each by its two pairs of lanes.
    pub fn to_numbers(&self) -> Vec<f64> {
        let s = &self.state;
        let mut out = vec![s.count as f64];
        out.extend_from_slice(s.lags());
        out.extend_from_slice(&s.modes[..self.design.modes.len()]);
        out.extend_from_slice(&s.weighted);
        out.extend_from_slice(&s.sums.weighted_ahead);
        out
    }

    pub fn from_numbers(design: Arc<SoeDesign>, numbers: &[f64]) -> Result<SoeGl, String> {
        let mut memory = SoeGl::new(design)?;
        let k = memory.design.modes.len();
        if numbers.len() != 1 + WINDOW + k + 4 {
            return Err(format!("{} numbers for an exponential-sum memory of {k} modes", numbers.len()));
        }
        let count = numbers[0];
        if !(count >= 0.0 && count.fract() == 0.0) {
            return Err(format!("sample count {count:e} is not a count"));
        }
        let s = &mut *memory.state;
        s.count = count as usize;
        let (lags, rest) = numbers[1..].split_at(WINDOW);
        let (modes, sums) = rest.split_at(k);
        s.window[..WINDOW].copy_from_slice(lags);
        s.window[WINDOW..].copy_from_slice(lags);
        s.modes[..k].copy_from_slice(modes);
        s.weighted.copy_from_slice(&sums[..2]);
        // The sum of the window the last pass made: the same numbers added in the same order.
        let (l, lags) = (&s.lanes, lags_of(&s.window, s.head));
        let kind = s.last_query.get();
        s.sums = Sums { window: l.window_sum(lags, kind), window_weights: kind, weighted_ahead: [sums[2], sums[3]] };
        Ok(memory)
    }

    /// The memory's state, as the passes take it: borrowed mutably for as long as the pointer is used.
    #[inline(always)]
    fn state_pointer(&mut self) -> *mut State {
        &mut *self.state
    }
}

impl State {
    #[inline(always)]
    fn lags(&self) -> &[f64; WINDOW] {
        lags_of(&self.window, self.head)
    }

    /// The start of a push, made by its pass: the modes one push later become the modes now, x is
    /// written into the window. Returns the window's new head, which the pass then keeps in a register.
    #[inline]
    fn shift_in(&mut self, x: f64) -> usize {
        self.weighted = self.sums.weighted_ahead;
        let head = (self.head + WINDOW - 1) % WINDOW;
        self.head = head;
        self.window[head] = x;
        self.window[head + WINDOW] = x;
        self.count += 1;
        head
    }

    /// The window against the weights of `kind`: the last push's sum where it was of that kind, or else
    /// the same sum made here, and then made by the pushes (see `WindowWeights`).
    #[inline(always)]
    fn window_sum(&self, kind: WindowWeights) -> f64 {
        if self.sums.window_weights == kind {
            return self.sums.window;
        }
        self.last_query.set(kind);
        self.lanes.window_sum(self.lags(), kind)
    }
}

impl Memory for SoeGl {
    #[inline]
    fn lagged_sum(&self) -> f64 {
        let s = &self.state;
        s.window_sum(WindowWeights::Exact) + (s.weighted[0] + s.weighted[1])
    }

    #[inline]
    fn lagged_sum_after(&self, newest: f64) -> f64 {
        // g_(j+1) against lag j for j < WINDOW, with a zero weight against lag WINDOW: one aligned dot.
        let s = &self.state;
        let exact = s.lanes.exact[0] * newest + s.window_sum(WindowWeights::Shifted);
        // The sample at lag WINDOW leaves the window into the modes (zero while the window fills).
        let [low, high] = s.sums.weighted_ahead;
        exact + low + high
    }

    fn push(&mut self, x: f64) {
        // SAFETY: the one memory, borrowed mutably for the pass.
        unsafe { push_pass([self.state_pointer()], [x]) }
    }

    fn len(&self) -> usize {
        self.state.count
    }
}

/// Pushes xs[i] into memories[i] in one pass where every one is a SoeGl and all share one design: then
/// true; otherwise false, and nothing was pushed.
pub(crate) fn push_together<M: AsSoeGl, const N: usize>(memories: &mut [M; N], xs: [f64; N]) -> bool {
    let mut design = None;
    let mut soe = [std::ptr::null_mut(); N];
    for (pointer, memory) in soe.iter_mut().zip(memories.iter_mut()) {
        let Some(m) = memory.as_soe_gl() else { return false };
        if *design.get_or_insert(Arc::as_ptr(&m.design)) != Arc::as_ptr(&m.design) {
            return false;
        }
        *pointer = m.state_pointer();
    }
    // SAFETY: the pointers come from the N distinct memories borrowed mutably here, unused meanwhile.
    unsafe { push_pass(soe, xs) };
    true
}

#[cfg(test)]
mod tests {
    use super::{
        Aligned, Chunks, Lanes, MAX_MODES, ModeChunks, PassForm, SoeDesign, SoeGl, WINDOW, WindowWeights, nodes,
        push_pass, push_pass_portable, push_together,
    };
    use crate::{GlMemory, Memory, ShortMemory};
    use std::sync::Arc;

    /// The bits of the numbers, to compare numbers exactly (NaN and the sign of zero included).
    fn bits(x: &[f64]) -> Vec<u64> {
        x.iter().map(|x| x.to_bits()).collect()
    }

    fn random_numbers() -> impl FnMut() -> f64 {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let mantissa = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            mantissa * libm::exp2(((seed % 600) as f64) - 300.0)
        }
    }

    /// N memories of K modes with random windows and modes, of one design with random numbers, the
    /// pass over them together (AVX on a CPU that has it) against the portable pass over each alone.
    fn compare_passes<const N: usize>(form: PassForm, k: usize, number: &mut impl FnMut() -> f64) {
        let window = |number: &mut dyn FnMut() -> f64| std::array::from_fn::<f64, WINDOW, _>(|_| number());
        let column = |number: &mut dyn FnMut() -> f64| (0..k).map(|_| number()).collect::<Vec<f64>>();
        let (exact, shifted) = (window(number), window(number));
        let (lambda, weight, far) = (column(number), column(number), column(number));
        let mut lanes = Lanes::new([Chunks::of(&lambda), Chunks::of(&weight), Chunks::of(&far)], exact, shifted);
        lanes.form = form;
        let design = Arc::new(SoeDesign::new(0.5, 1e-3, 100).expect("a design"));
        let mut memories: [SoeGl; N] = std::array::from_fn(|_| {
            let mut memory = SoeGl::new(Arc::clone(&design)).expect("a memory");
            memory.state.lanes = lanes.clone();
            memory.state.head = (number().to_bits() % WINDOW as u64) as usize;
            let lags = window(number);
            memory.state.window = Aligned(std::array::from_fn(|i| lags[i % WINDOW]));
            let modes = column(number);
            memory.state.modes = ModeChunks::room(k).expect("room for the modes");
            memory.state.modes[..k].copy_from_slice(&modes);
            memory.state.last_query.set(if number() > 0.0 { WindowWeights::Shifted } else { WindowWeights::Exact });
            memory
        });
        memories[0].state.modes[0] = 1e-310;
        let xs: [f64; N] = std::array::from_fn(|_| number());
        let mut alone = memories.clone();
        // SAFETY: N distinct memories, borrowed mutably for the pass.
        unsafe { push_pass::<N>(memories.each_mut().map(SoeGl::state_pointer), xs) };
        for (i, ((together, alone), x)) in memories.iter().zip(&mut alone).zip(xs).enumerate() {
            // SAFETY: one memory, borrowed mutably for the pass.
            unsafe { push_pass_portable([alone.state_pointer()], [x]) };
            assert_eq!(together.state.lags()[0].to_bits(), x.to_bits(), "memory {i} of {N}: the sample shifted in");
            assert_eq!(
                (together.state.head, together.state.count),
                (alone.state.head, alone.state.count),
                "memory {i} of {N}"
            );
            for (w, n) in [
                (&together.state.window[..], &alone.state.window[..]),
                (&together.state.weighted[..], &alone.state.weighted[..]),
                (&[together.state.sums.window][..], &[alone.state.sums.window][..]),
                (&[together.state.sums.window_weights as u8 as f64], &[alone.state.sums.window_weights as u8 as f64]),
                (&together.state.sums.weighted_ahead, &alone.state.sums.weighted_ahead),
            ] {
                assert_eq!(bits(w), bits(n), "memory {i} of {N}, K = {k}");
            }
            assert_eq!(bits(&together.state.modes), bits(&alone.state.modes), "memory {i} of {N}, K = {k}");
        }
    }

    /// Each form of the pass this CPU has (AVX and AVX-512 where it has them: every CI machine has AVX,
    /// and the ones seen here since Zen 4 AVX-512), for one memory and for several in one pass (the law
    /// passes six, or four), gives each memory the very bits of the portable pass over it alone, on
    /// numbers of every magnitude and sign, subnormals included, for even and odd numbers of chunks.
    #[test]
    fn every_form_gives_the_portable_bits() {
        let forms = PassForm::available();
        eprintln!("forms of this CPU: {forms:?}");
        let mut number = random_numbers();
        for form in forms {
            for k in [4, 5, 8, 12, 58, 64, 256] {
                for _ in 0..30 {
                    // Each way of splitting memories into groups of three (AVX) or six (AVX-512): whole
                    // groups, and some left.
                    compare_passes::<1>(form, k, &mut number);
                    compare_passes::<2>(form, k, &mut number);
                    compare_passes::<3>(form, k, &mut number);
                    compare_passes::<4>(form, k, &mut number);
                    compare_passes::<5>(form, k, &mut number);
                    compare_passes::<6>(form, k, &mut number);
                    compare_passes::<7>(form, k, &mut number);
                }
            }
        }
    }

    /// A memory takes the forms this CPU runs and refuses the others with a message; in each form it
    /// takes, its pushes take that form and give the numbers of a memory in the fastest form.
    #[test]
    fn a_memory_takes_only_the_forms_this_cpu_runs() {
        let design = Arc::new(SoeDesign::new(0.5, 1e-9, 1000).expect("a design"));
        let mut number = random_numbers();
        let samples: Vec<f64> = (0..300).map(|_| number()).collect();
        let mut fastest = SoeGl::new(Arc::clone(&design)).expect("a memory");
        assert_eq!(fastest.pass_form(), PassForm::fastest());
        samples.iter().for_each(|&x| fastest.push(x));
        for &form in PassForm::ALL {
            let mut memory = SoeGl::new(Arc::clone(&design)).expect("a memory");
            match memory.take_pass_form(form) {
                Ok(()) => {
                    assert!(form.runs_here(), "{form:?} taken where the CPU cannot run it");
                    assert_eq!(memory.pass_form(), form);
                    samples.iter().for_each(|&x| memory.push(x));
                    assert_eq!(bits(&memory.to_numbers()), bits(&fastest.to_numbers()), "{form:?}");
                }
                Err(message) => {
                    assert!(!form.runs_here(), "{form:?} refused where the CPU runs it: {message}");
                    assert!(message.contains(&format!("{form:?}")), "{message}");
                }
            }
        }
    }

    /// A design of more modes than a memory has room for, which only a design made by hand can have,
    /// is refused with a message, not cut short; one of MAX_MODES modes is taken.
    #[test]
    fn a_memory_refuses_a_design_of_more_modes_than_it_holds() {
        let design = SoeDesign::new(0.5, 1e-9, 1000).expect("a design");
        let with =
            |k: usize| SoeDesign { modes: design.modes.iter().copied().cycle().take(k).collect(), ..design.clone() };
        let message = SoeGl::new(Arc::new(with(MAX_MODES + 1))).expect_err("too many modes");
        assert!(message.contains(&format!("at most {MAX_MODES} modes, not {}", MAX_MODES + 1)), "{message}");
        let mut full = SoeGl::new(Arc::new(with(MAX_MODES))).expect("room for MAX_MODES");
        full.push(1.0);
        full.push(2.0);
        assert_eq!(full.to_numbers().len(), 1 + WINDOW + MAX_MODES + 4);
    }

    /// A query answers the same bits whether the last push summed the window for it or the query sums
    /// it itself: at every sample, for each kind of query, a copy whose push is marked as having made
    /// the other sum (and whose sum is spoiled) answers with the memory's own bits, whichever kinds of
    /// query came before.
    #[test]
    fn the_window_sum_a_push_makes_is_the_one_a_query_makes() {
        let design = Arc::new(SoeDesign::new(0.5, 1e-9, 1000).expect("a design"));
        let mut number = random_numbers();
        let mut memory = SoeGl::new(design).expect("a memory");
        let query = |m: &SoeGl, kind| match kind {
            WindowWeights::Exact => m.lagged_sum().to_bits(),
            WindowWeights::Shifted => m.lagged_sum_after(0.375).to_bits(),
        };
        let (mut made_by_push, mut made_by_query) = (0, 0);
        for k in 0..200 {
            memory.push(number());
            // Some stretches of one kind of query, some of both, so that pushes make either sum.
            let kinds = match (k / 20) % 3 {
                0 => vec![WindowWeights::Exact],
                1 => vec![WindowWeights::Shifted],
                _ => vec![WindowWeights::Shifted, WindowWeights::Exact],
            };
            for kind in [WindowWeights::Exact, WindowWeights::Shifted] {
                // A copy whose push made the other sum, which it must then not take.
                let mut other = memory.clone();
                other.state.sums.window_weights =
                    if kind == WindowWeights::Exact { WindowWeights::Shifted } else { WindowWeights::Exact };
                other.state.sums.window = f64::NAN;
                let made = memory.state.sums.window_weights;
                // The memory asked through a copy too: a query may change which sum the next push makes.
                assert_eq!(
                    query(&other, kind),
                    query(&memory.clone(), kind),
                    "sample {k}: {kind:?}, the push made {made:?}"
                );
            }
            for kind in kinds {
                (made_by_push, made_by_query) = if kind == memory.state.sums.window_weights {
                    (made_by_push + 1, made_by_query)
                } else {
                    (made_by_push, made_by_query + 1)
                };
                match kind {
                    WindowWeights::Exact => memory.lagged_sum(),
                    WindowWeights::Shifted => memory.lagged_sum_after(0.5),
                };
            }
        }
        assert!(made_by_push > 100 && made_by_query > 50, "{made_by_push} sums by pushes, {made_by_query} by queries");
    }

    /// Memories pushed together hold the numbers and give the sums of the same memories pushed one by
    /// one, bit for bit, for a design they share; memories of different designs are pushed one by one.
    #[test]
    fn memories_pushed_together_are_memories_pushed_alone() {
        let shared = Arc::new(SoeDesign::new(0.5, 1e-6, 2_000).expect("a design"));
        let other = Arc::new(SoeDesign::new(0.5, 1e-5, 2_000).expect("a design"));
        for designs in [[&shared, &shared, &shared], [&shared, &other, &shared]] {
            let mut together = designs.map(|d| SoeGl::new(Arc::clone(d)).expect("a memory"));
            let mut alone = together.clone();
            for step in 0..300 {
                let xs = [1.0, 2.0, 3.0].map(|i| libm::sin(0.05 * i * step as f64) + i);
                let [a, b, c] = &mut together;
                SoeGl::push_together([a, b, c], xs);
                for (memory, x) in alone.iter_mut().zip(xs) {
                    memory.push(x);
                }
                for (t, a) in together.iter().zip(&alone) {
                    let bits = |m: &SoeGl| {
                        let sums = [m.lagged_sum(), m.lagged_sum_after(0.25)];
                        m.to_numbers().into_iter().chain(sums).map(f64::to_bits).collect::<Vec<_>>()
                    };
                    assert_eq!(bits(t), bits(a));
                }
            }
        }
    }

    /// The one pass takes memories of one design, as SoeGl or as GlMemory, and nothing else: where it
    /// refuses, it pushes nothing, and the callers push one by one.
    #[test]
    fn the_pass_takes_memories_of_one_design_only() {
        let shared = Arc::new(SoeDesign::new(0.5, 1e-6, 2_000).expect("a design"));
        let other = Arc::new(SoeDesign::new(0.5, 1e-5, 2_000).expect("a design"));
        let mut owned =
            [SoeGl::new(Arc::clone(&shared)).expect("a memory"), SoeGl::new(Arc::clone(&shared)).expect("a memory")];
        assert!(push_together(&mut owned, [1.0, 2.0]));
        let [a, b] = &mut owned;
        assert!(push_together(&mut [a, b], [3.0, 4.0]));
        assert!(owned.iter().all(|m| m.len() == 2));
        let mut mixed = [SoeGl::new(Arc::clone(&shared)).expect("a memory"), SoeGl::new(other).expect("a memory")];
        assert!(!push_together(&mut mixed, [1.0, 2.0]));
        assert!(mixed.iter().all(|m| m.is_empty()), "a refused pass pushes nothing");
        let soe = || GlMemory::Soe(SoeGl::new(Arc::clone(&shared)).expect("a memory"));
        assert!(push_together(&mut [soe(), soe()], [1.0, 2.0]));
        let mut with_short = [soe(), GlMemory::Short(ShortMemory::new(0.5, 8))];
        assert!(!push_together(&mut with_short, [1.0, 2.0]));
        assert!(with_short.iter().all(|m| m.is_empty()), "a refused pass pushes nothing");
    }

    /// The quadrature nodes u_k = u_min + k du (s_k = e^(u_k), lambda_k = e^(-s_k)) are the fewest of that
    /// spacing that reach u_max: the last is at or past it, the one before is short of it. With one node
    /// fewer the range loses its top, the nodes with the largest s, which carry the early lags. u is read
    /// back from lambda, to 2.4e-6 at s = e^-23 (lambda = 1 - s rounds): checked to 1e-4, against du >= 0.1.
    #[test]
    fn the_nodes_are_the_fewest_that_cover_the_range() {
        let tol = 1e-4;
        for (du, u_min, u_max) in
            [(1.0, -20.0, 1.5), (0.5, -20.0, 1.5), (0.37, -23.1, 2.4), (0.25, -10.0, 0.0), (0.1, -3.05, 1.0)]
        {
            let u: Vec<f64> = nodes(0.5, du, u_min, u_max).iter().map(|&(lambda, _, _)| (-lambda.ln()).ln()).collect();
            assert!((u[0] - u_min).abs() < tol, "first node {} for u_min {u_min}", u[0]);
            for pair in u.windows(2) {
                assert!((pair[1] - pair[0] - du).abs() < tol, "spacing {} for {du}", pair[1] - pair[0]);
            }
            let (last, before) = (u[u.len() - 1], u[u.len() - 2]);
            assert!(
                last >= u_max - tol && before < u_max - tol,
                "du {du}: last nodes {before}, {last} for u_max {u_max}"
            );
        }
    }
}
