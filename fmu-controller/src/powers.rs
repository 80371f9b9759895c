//! x^y for four lanes at once, each lane the bits `libm::pow` gives: the law's four powers of a sample
//! (|e_x| and |e_y| to r/m and to r/2m) in one pass of four-wide registers instead of four calls.
//!
//! `libm::pow` is FreeBSD's `e_pow.c`: log2(x) in two pieces, times y in two pieces, then 2^that. Its
//! regular path (x positive, normal and not 1; y finite, not 0, +-1, 2 or 1/2 and |y| <= 2^31; a result
//! neither overflowing nor subnormal) is copied here operation for operation, with its branches made
//! selections, so that the compiler can compute four lanes in one. Every basic operation of IEEE 754
//! is correctly rounded and Rust never fuses a multiply and an add, so each lane has libm's bits
//! whether or not the lanes share a register. Any lane off that path sends all four to `libm::pow`.
// FreeBSD's constants below keep libm's digits, more than a double holds: the same numbers, to the bit.
#![allow(clippy::excessive_precision)]

const LANES: usize = 4;

type Lanes<T> = [T; LANES];

const BP: [f64; 2] = [1.0, 1.5];
const DP_H: [f64; 2] = [0.0, 5.84962487220764160156e-01];
const DP_L: [f64; 2] = [0.0, 1.35003920212974897128e-08];
const L1: f64 = 5.99999999999994648725e-01;
const L2: f64 = 4.28571428578550184252e-01;
const L3: f64 = 3.33333329818377432918e-01;
const L4: f64 = 2.72728123808534006489e-01;
const L5: f64 = 2.30660745775561754067e-01;
const L6: f64 = 2.06975017800338417784e-01;
const P1: f64 = 1.66666666666666019037e-01;
const P2: f64 = -2.77777777770155933842e-03;
const P3: f64 = 6.61375632143793436117e-05;
const P4: f64 = -1.65339022054652515390e-06;
const P5: f64 = 4.13813679705723846039e-08;
// ln 2 rounded, 0x3fe62e42_fefa39ef, as libm writes it.
const LG2: f64 = std::f64::consts::LN_2;
const LG2_H: f64 = 6.93147182464599609375e-01;
const LG2_L: f64 = -1.90465429995776804525e-09;
const CP: f64 = 9.61796693925975554329e-01;
const CP_H: f64 = 9.61796700954437255859e-01;
const CP_L: f64 = -7.02846165095275826516e-09;

/// Four exponents for `powers`, with what pow computes of the exponents alone done once: whether each
/// takes the regular path, and its two pieces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exponents {
    y: Lanes<f64>,
    /// y with its low word cleared, and the rest: y = high + low exactly.
    high: Lanes<f64>,
    low: Lanes<f64>,
    /// Every exponent finite, not 0, +-1, 2 or 1/2, and |y| <= 2^31.
    regular: bool,
    /// Whether the lanes take the AVX2 form: found once, here.
    wide: bool,
}

impl Exponents {
    pub fn new(y: Lanes<f64>) -> Exponents {
        let high = y.map(low_word_cleared);
        let regular = y.iter().all(|&y| {
            let (hy, ly) = (high_word(y), y.to_bits() as u32);
            let iy = hy & 0x7fff_ffff;
            let special = ly == 0 && (iy == 0x3ff0_0000 || hy == 0x4000_0000 || hy == 0x3fe0_0000);
            (iy | ly as i32) != 0 && iy <= 0x41e0_0000 && !special
        });
        #[cfg(target_arch = "x86_64")]
        let wide = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let wide = false;
        Exponents { y, high, low: lanes(|i| y[i] - high[i]), regular, wide }
    }
}

/// x[i]^y[i] for each lane, the bits of `libm::pow(x[i], y[i])`.
pub fn powers(x: Lanes<f64>, y: &Exponents) -> Lanes<f64> {
    #[cfg(target_arch = "x86_64")]
    if y.wide {
        // SAFETY: the CPU has AVX2, as Exponents::new found.
        return unsafe { powers_avx2(x, y) };
    }
    powers_portable(x, y)
}

/// The lanes in four-wide registers where the CPU has them: the same source, the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn powers_avx2(x: Lanes<f64>, y: &Exponents) -> Lanes<f64> {
    regular(x, y).unwrap_or_else(|| pow_each(x, y))
}

fn powers_portable(x: Lanes<f64>, y: &Exponents) -> Lanes<f64> {
    regular(x, y).unwrap_or_else(|| pow_each(x, y))
}

/// Off the regular path: libm's own pow, lane by lane.
#[cold]
#[inline(never)]
fn pow_each(x: Lanes<f64>, y: &Exponents) -> Lanes<f64> {
    lanes(|i| libm::pow(x[i], y.y[i]))
}

fn lanes<T>(f: impl FnMut(usize) -> T) -> Lanes<T> {
    std::array::from_fn(f)
}

fn high_word(x: f64) -> i32 {
    (x.to_bits() >> 32) as i32
}

/// x with its low 32 bits cleared.
fn low_word_cleared(x: f64) -> f64 {
    f64::from_bits(x.to_bits() & 0xffff_ffff_0000_0000)
}

/// x with its high 32 bits replaced.
fn with_high(x: f64, high: i32) -> f64 {
    f64::from_bits((x.to_bits() & 0xffff_ffff) | (u64::from(high as u32) << 32))
}

/// Whether every lane holds: tested without branches (`&`, not `&&`), so that four lanes are tested at
/// once.
fn all(lanes: Lanes<bool>) -> bool {
    // As a mask of one bit per lane, which is what the registers' sign bits give in one instruction.
    let mask = lanes.iter().enumerate().fold(0u32, |mask, (i, &lane)| mask | (u32::from(lane) << i));
    mask == (1 << LANES) - 1
}

#[inline(always)]
fn regular(x: Lanes<f64>, y: &Exponents) -> Option<Lanes<f64>> {
    // x positive, normal and not 1.
    let hx = lanes(|i| high_word(x[i]));
    if !(y.regular & all(lanes(|i| (hx[i] >= 0x0010_0000) & (hx[i] < 0x7ff0_0000) & (x[i] != 1.0)))) {
        return None;
    }
    // log2(x) = t1 + t2, x = 2^n ax with ax in [sqrt(3)/2, sqrt(3)) taken about 1 (k = 0) or 1.5 (k = 1).
    let j = lanes(|i| hx[i] & 0x000f_ffff);
    let k = lanes(|i| (j[i] > 0x3988e) & (j[i] < 0xbb67a));
    // pow's tables at k, as selections: four lanes then pick in one instruction, not four loads.
    let at_k = |table: [f64; 2], k: bool| if k { table[1] } else { table[0] };
    let up = lanes(|i| i32::from(j[i] >= 0xbb67a));
    let n = lanes(|i| (hx[i] >> 20) - 0x3ff + up[i]);
    let ix = lanes(|i| (j[i] | 0x3ff0_0000) - (up[i] << 20));
    let ax = lanes(|i| with_high(x[i], ix[i]));
    let bp = lanes(|i| at_k(BP, k[i]));
    let u = lanes(|i| ax[i] - bp[i]);
    let v = lanes(|i| 1.0 / (ax[i] + bp[i]));
    let ss = lanes(|i| u[i] * v[i]);
    let s_h = lanes(|i| low_word_cleared(ss[i]));
    let t_h = lanes(|i| with_high(0.0, ((ix[i] >> 1) | 0x2000_0000) + 0x0008_0000 + (i32::from(k[i]) << 18)));
    let t_l = lanes(|i| ax[i] - (t_h[i] - bp[i]));
    let s_l = lanes(|i| v[i] * ((u[i] - s_h[i] * t_h[i]) - s_h[i] * t_l[i]));
    let s2 = lanes(|i| ss[i] * ss[i]);
    let r = lanes(|i| {
        let s2 = s2[i];
        s2 * s2 * (L1 + s2 * (L2 + s2 * (L3 + s2 * (L4 + s2 * (L5 + s2 * L6)))))
    });
    let r = lanes(|i| r[i] + s_l[i] * (s_h[i] + ss[i]));
    let s2 = lanes(|i| s_h[i] * s_h[i]);
    let t_h = lanes(|i| low_word_cleared(3.0 + s2[i] + r[i]));
    let t_l = lanes(|i| r[i] - ((t_h[i] - 3.0) - s2[i]));
    let u = lanes(|i| s_h[i] * t_h[i]);
    let v = lanes(|i| s_l[i] * t_h[i] + t_l[i] * ss[i]);
    let p_h = lanes(|i| low_word_cleared(u[i] + v[i]));
    let p_l = lanes(|i| v[i] - (p_h[i] - u[i]));
    let z_h = lanes(|i| CP_H * p_h[i]);
    let z_l = lanes(|i| CP_L * p_h[i] + p_l[i] * CP + at_k(DP_L, k[i]));
    let t = lanes(|i| f64::from(n[i]));
    let t1 = lanes(|i| low_word_cleared(((z_h[i] + z_l[i]) + at_k(DP_H, k[i])) + t[i]));
    let t2 = lanes(|i| z_l[i] - (((t1[i] - t[i]) - at_k(DP_H, k[i])) - z_h[i]));

    // y log2(x) = p_h + p_l, y split in two as well.
    let p_l = lanes(|i| y.low[i] * t1[i] + y.y[i] * t2[i]);
    let p_h = lanes(|i| y.high[i] * t1[i]);
    let z = lanes(|i| p_l[i] + p_h[i]);
    let j = lanes(|i| high_word(z[i]));
    // z >= 1024 or z <= -1075: pow's overflow and underflow tests.
    if !all(lanes(|i| (j[i] < 0x4090_0000) & ((j[i] & 0x7fff_ffff) < 0x4090_cc00))) {
        return None;
    }

    // 2^(p_h + p_l) = 2^n 2^(p_h + p_l - n), with n the nearest integer where |z| > 1/2.
    let i_abs = lanes(|i| j[i] & 0x7fff_ffff);
    let far = lanes(|i| i_abs[i] > 0x3fe0_0000);
    let k = lanes(|i| (i_abs[i] >> 20) - 0x3ff);
    let rounded = lanes(|i| j[i].wrapping_add(0x0010_0000i32.wrapping_shr((k[i] + 1) as u32)));
    let k = lanes(|i| ((rounded[i] & 0x7fff_ffff) >> 20) - 0x3ff);
    let whole = lanes(|i| with_high(0.0, rounded[i] & !0x000f_ffffi32.wrapping_shr(k[i] as u32)));
    let count = lanes(|i| ((rounded[i] & 0x000f_ffff) | 0x0010_0000).wrapping_shr((20 - k[i]) as u32));
    let n = lanes(|i| {
        if !far[i] {
            0
        } else if j[i] < 0 {
            -count[i]
        } else {
            count[i]
        }
    });
    let p_h = lanes(|i| if far[i] { p_h[i] - whole[i] } else { p_h[i] });
    let t = lanes(|i| low_word_cleared(p_l[i] + p_h[i]));
    let u = lanes(|i| t[i] * LG2_H);
    let v = lanes(|i| (p_l[i] - (t[i] - p_h[i])) * LG2 + t[i] * LG2_L);
    let z = lanes(|i| u[i] + v[i]);
    let w = lanes(|i| v[i] - (z[i] - u[i]));
    let t = lanes(|i| z[i] * z[i]);
    let t1 = lanes(|i| z[i] - t[i] * (P1 + t[i] * (P2 + t[i] * (P3 + t[i] * (P4 + t[i] * P5)))));
    let r = lanes(|i| (z[i] * t1[i]) / (t1[i] - 2.0) - (w[i] + z[i] * w[i]));
    let z = lanes(|i| 1.0 - (r[i] - z[i]));
    let j = lanes(|i| high_word(z[i]).wrapping_add(n[i] << 20));
    // A subnormal result, which pow scales with scalbn.
    if !all(lanes(|i| (j[i] >> 20) > 0)) {
        return None;
    }
    Some(lanes(|i| with_high(z[i], j[i])))
}

#[cfg(test)]
mod tests {
    use super::{Exponents, powers, powers_portable, regular};

    /// Numbers of every binade and sign, and the special ones, from a fixed seed.
    fn numbers() -> impl FnMut() -> f64 {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            match state % 16 {
                0 => [0.0, -0.0, 1.0, -1.0, 2.0, 0.5, f64::INFINITY, f64::NAN, 1e-310, f64::MAX]
                    [(state >> 8) as usize % 10],
                1..=4 => f64::from_bits(state >> 4),
                // About 1, where log2 is small and its pieces matter most.
                5..=7 => 1.0 + ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-3,
                _ => f64::from_bits((state >> 12) | 0x3f00_0000_0000_0000) * 8.0,
            }
        }
    }

    fn bits(x: [f64; 4]) -> [u64; 4] {
        x.map(f64::to_bits)
    }

    #[test]
    fn every_lane_has_the_bits_of_libm_pow() {
        let mut number = numbers();
        let exponents = [1.2, 0.6, 1.0 / 3.0, 7.5, -0.6, 1e-3, 40.0];
        let mut regular_lanes = 0;
        for _ in 0..300_000 {
            let x: [f64; 4] = std::array::from_fn(|_| number().abs());
            let y: [f64; 4] =
                std::array::from_fn(|i| if i % 2 == 0 { exponents[(x[i].to_bits() % 7) as usize] } else { number() });
            let expected = std::array::from_fn(|i| libm::pow(x[i], y[i]));
            let exponents = Exponents::new(y);
            assert_eq!(bits(powers(x, &exponents)), bits(expected), "{x:?} ^ {y:?}");
            assert_eq!(bits(powers_portable(x, &exponents)), bits(expected), "{x:?} ^ {y:?}");
            regular_lanes += usize::from(regular(x, &exponents).is_some());
        }
        // The draws take the lanes' own path often enough to test it, and leave it often enough too.
        assert!((30_000..270_000).contains(&regular_lanes), "{regular_lanes} of 300000 on the regular path");
    }

    #[test]
    fn the_edges_of_pow_s_branches_have_libm_s_bits() {
        let check = |x: [f64; 4], y: [f64; 4]| {
            let exponents = Exponents::new(y);
            let expected = std::array::from_fn(|i| libm::pow(x[i], y[i]));
            assert_eq!(bits(powers(x, &exponents)), bits(expected), "{x:?} ^ {y:?}");
            assert!(regular(x, &exponents).is_some(), "{x:?} ^ {y:?} left the regular path");
        };
        let y = [1.2, 0.6, 7.5, -0.6];
        // The mantissa's edges between pow's intervals about 1 and 1.5 (j = 0x3988e, 0xbb67a), in binades
        // about 2^0, 2^-20 and 2^20.
        for j in [0x3988d, 0x3988e, 0x3988f, 0xbb679, 0xbb67a, 0xbb67b] {
            for exponent in [0x3ff, 0x3eb, 0x413] {
                for low in [0, 1, 0x8000_0000, 0xffff_ffff] {
                    let x = f64::from_bits(((exponent << 20 | j) << 32) | low);
                    check([x; 4], y);
                }
            }
        }
        // At the first edge both intervals give libm's bits for most x, not for these (found by a scan of
        // 1.6e7 mantissas there: 2,535 of 9.6e7 powers differ when j = 0x3988e is taken about 1.5).
        check([f64::from_bits(0x3ff3_988e_188d_df23); 4], [7.5; 4]);
        check([f64::from_bits(0x3ff3_988e_228c_e86f); 4], [-0.6; 4]);
        // log2(x) and y log2(x) are each carried as a high part and a low one; splitting them another way
        // keeps their sums and almost every result, not these (scans of 8e7 powers each).
        check([f64::from_bits(0x3f35_2be5_14f8_97df); 4], [7.5; 4]);
        check([f64::from_bits(0x3f32_f2e8_653a_44c6); 4], [0.6; 4]);
        check([f64::from_bits(0x3f34_c555_ca76_8fd1); 4], [7.5; 4]);
        // y log2(x) about +-1/2, where pow starts to take the nearest integer out: x about 2^(+-1/2y).
        for y in [1.2, 0.6, 7.5] {
            for sign in [1.0, -1.0] {
                let x = libm::exp2(sign * 0.5 / y);
                let mut near = x.to_bits() - 2000;
                while near < x.to_bits() + 2000 {
                    let x = std::array::from_fn(|i| f64::from_bits(near + i as u64));
                    check(x, [y; 4]);
                    near += 4;
                }
            }
        }
    }

    #[test]
    fn powers_about_overflow_and_underflow_have_libm_s_bits() {
        // y log2(x) about 1024 and -1075, where pow overflows to infinity and underflows to 0 or a
        // subnormal number: libm's own answer, each lane.
        for y in [7.5, 40.0, -7.5] {
            for z in [1024.0, -1075.0, -1022.5] {
                let x = libm::exp2(z / y);
                let mut near = x.to_bits() - 3000;
                while near < x.to_bits() + 3000 {
                    let x = std::array::from_fn(|i| f64::from_bits(near + i as u64));
                    let expected = std::array::from_fn(|i| libm::pow(x[i], y));
                    assert_eq!(bits(powers(x, &Exponents::new([y; 4]))), bits(expected), "{x:?} ^ {y}");
                    near += 4;
                }
            }
        }
    }

    #[test]
    fn the_law_s_powers_of_errors_of_every_size_have_libm_s_bits() {
        // |e| from 1e-300 to 1e300 by factors near 1.001, to 1.2 and 0.6 as the law takes them.
        let mut e = 1e-300;
        while e < 1e300 {
            let x = [e, e * 1.0000001, e, e * 0.9999999];
            let y = [1.2, 1.2, 0.6, 0.6];
            let expected = std::array::from_fn(|i| libm::pow(x[i], y[i]));
            assert_eq!(bits(powers(x, &Exponents::new(y))), bits(expected), "{x:?}");
            // Where no power overflows or underflows, the lanes' own path answers, not libm's.
            if (1e-250..1e250).contains(&e) {
                assert!(regular(x, &Exponents::new(y)).is_some(), "{x:?} left the regular path");
            }
            e *= 1.001;
        }
    }
}
