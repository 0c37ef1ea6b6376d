//! sin and cos of the five link angles at once, branch-free, so that the compiler vectorizes
//! them (two or four lanes) instead of making five calls of libm's `sincos`.
//!
//! The method is fdlibm's (FreeBSD msun `k_sin.c`, `k_cos.c`, `e_rem_pio2.c`): the argument is
//! reduced by the nearest multiple k of π/2, as a double-double r + y with π/2 split into a 33-bit
//! head and a tail, then the minimax polynomials of `__kernel_sin` and `__kernel_cos` (errors
//! below 1 ulp) give sin and cos of r + y, and k mod 4 picks and signs them. The reduction is
//! valid for |x| < 2^19·π/2; beyond that (never for a physical posture) the libm functions are
//! used. A test holds the results within 2 ulp of libm's.
//!
//! The other constants are fdlibm's decimal literals as published (more digits than an f64
//! holds, each rounding to the intended double), hence the `excessive_precision` allowance.
#![allow(clippy::excessive_precision)]

/// 2/π (fdlibm's `invpio2`, the same double as the standard constant).
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// 1.5·2^52: adding and subtracting it rounds to the nearest integer.
const SHIFTER: f64 = 6755399441055744.0;
/// First 33 bits of π/2 (k·PIO2_1 is exact for |k| < 2^20).
const PIO2_1: f64 = 1.57079632673412561417e+00;
/// π/2 − PIO2_1.
const PIO2_1T: f64 = 6.07710050650619224932e-11;
/// Largest |x| the reduction handles.
const MAX_ARG: f64 = 823549.6; // ≈ 2^19·π/2

const S1: f64 = -1.66666666666666324348e-01;
const S2: f64 = 8.33333333332248946124e-03;
const S3: f64 = -1.98412698298579493134e-04;
const S4: f64 = 2.75573137070700676789e-06;
const S5: f64 = -2.50507602534068634195e-08;
const S6: f64 = 1.58969099521155010221e-10;

const C1: f64 = 4.16666666666666019037e-02;
const C2: f64 = -1.38888888888741095749e-03;
const C3: f64 = 2.48015872894767294178e-05;
const C4: f64 = -2.75573143513906633035e-07;
const C5: f64 = 2.08757232129817482790e-09;
const C6: f64 = -1.13596475577881948265e-11;

/// (sin x_i, cos x_i) for every element.
#[inline(always)]
pub fn sin_cos<const N: usize>(x: &[f64; N]) -> ([f64; N], [f64; N]) {
    let mut big = false;
    for v in x {
        big |= !(v.abs() < MAX_ARG);
    }
    if big {
        let mut s = [0.0; N];
        let mut c = [0.0; N];
        for i in 0..N {
            (s[i], c[i]) = x[i].sin_cos();
        }
        return (s, c);
    }
    let mut s = [0.0; N];
    let mut c = [0.0; N];
    for i in 0..N {
        let t = x[i] * TWO_OVER_PI + SHIFTER;
        let k = t - SHIFTER;
        // k mod 4 from m = k − 4·round(k/4) ∈ {−2, −1, 0, 1, 2} (all exact), in floating-point
        // compares and selects only, so that four lanes fit one AVX register (AVX has no
        // 256-bit integer operations): quadrant 0 ⇔ m = 0, 1 ⇔ m = 1, 2 ⇔ |m| = 2, 3 ⇔ m = −1.
        let r4 = (k * 0.25 + SHIFTER) - SHIFTER;
        let m = k - 4.0 * r4;
        let r1 = x[i] - k * PIO2_1;
        let w = k * PIO2_1T;
        let r = r1 - w;
        let y = (r1 - r) - w;
        // __kernel_sin(r, y, 1)
        let z = r * r;
        let zz = z * z;
        let poly = S2 + z * (S3 + z * S4) + z * zz * (S5 + z * S6);
        let v = z * r;
        let sin_r = r - ((z * (0.5 * y - v * poly) - y) - v * S1);
        // __kernel_cos(r, y)
        let pc = z * (C1 + z * (C2 + z * C3)) + zz * zz * (C4 + z * (C5 + z * C6));
        let hz = 0.5 * z;
        let one_hz = 1.0 - hz;
        let cos_r = one_hz + (((1.0 - one_hz) - hz) + (z * pc - r * y));
        // Quadrant: 1 swaps sin and cos; sin is negated in quadrants 2, 3, cos in 1, 2.
        let swap = m == 1.0 || m == -1.0;
        let (sv, cv) = if swap { (cos_r, sin_r) } else { (sin_r, cos_r) };
        let neg_sin = m < -0.5 || m > 1.5;
        let neg_cos = m > 0.5 || m < -1.5;
        s[i] = if neg_sin { -sv } else { sv };
        c[i] = if neg_cos { -cv } else { cv };
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        if a.is_sign_negative() != b.is_sign_negative() {
            // Around zero: the distance through zero.
            return a.abs().to_bits() + b.abs().to_bits();
        }
        let (x, y) = (a.to_bits() as i64, b.to_bits() as i64);
        (x - y).unsigned_abs()
    }

    #[test]
    fn within_two_ulp_of_libm() {
        let mut s = 0x9E3779B97F4A7C15u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut worst = (0u64, 0.0f64);
        let mut check = |x: f64| {
            let (ms, mc) = sin_cos(&[x]);
            let (ls, lc) = x.sin_cos();
            for (m, l) in [(ms[0], ls), (mc[0], lc)] {
                // Absolute error below 2^-53 near zero crossings counts as exact.
                let u = if (m - l).abs() <= f64::EPSILON * 1e-3 {
                    0
                } else {
                    ulps(m, l)
                };
                if u > worst.0 {
                    worst = (u, x);
                }
            }
        };
        for _ in 0..200_000 {
            check((next() - 0.5) * 40.0);
        }
        for _ in 0..20_000 {
            check((next() - 0.5) * 2e5);
        }
        for k in -40..=40 {
            let c = k as f64 * std::f64::consts::FRAC_PI_2;
            for d in [0.0, 1e-12, -1e-12, 1e-7, -1e-7, 1e-3, -1e-3] {
                check(c + d);
                check(f64::from_bits((c + d).to_bits() + 1));
            }
        }
        // Arguments just either side of π/4 and near 3π/4 on purpose (where the kernels switch).
        #[allow(clippy::approx_constant)]
        let near_quarters = [0.785398, 0.7854, 2.356194];
        for x in [0.0, -0.0, 1e-300, -1e-300, 1e6, -3e7, 1e300]
            .into_iter()
            .chain(near_quarters)
        {
            check(x);
        }
        assert!(worst.0 <= 2, "{} ulp at x = {:e}", worst.0, worst.1);
    }

    #[test]
    fn five_at_once_equal_one_at_a_time() {
        let x = [1.6091, 0.2688 + 1.6091, -2.0, 3.0, 7.5];
        let (s, c) = sin_cos(&x);
        for i in 0..5 {
            let (a, b) = sin_cos(&[x[i]]);
            assert_eq!(
                (s[i].to_bits(), c[i].to_bits()),
                (a[0].to_bits(), b[0].to_bits())
            );
        }
        let (s, _) = sin_cos(&[1.0, f64::NAN]);
        assert!(s[1].is_nan() && (s[0] - 1f64.sin()).abs() < 1e-16);
    }
}
