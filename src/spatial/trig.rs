//! `sin` and `cos` of a joint angle together, cheaper than the C library's `sincos` (a fifth of
//! the time of CRBA and forward kinematics went there), with an absolute error below one unit in
//! the last place of 1 (2.2e-16) for |x| <= 1e5 and a relative one within 2 ulp for |x| <= pi/4.
//!
//! The angle is reduced to r in [-pi/4, pi/4] by subtracting k pi/2 in three parts (Cody and
//! Waite; the first two parts have 33 significant bits, so k times them is exact for |k| < 2^20),
//! then sin r and cos r are odd and even minimax polynomials of degree 13 and 14 (the classic
//! fdlibm kernels' coefficients). Beyond |x| = 1e5 rad, or for non-finite x, the C library's
//! full-range reduction is used instead.

use wide::f64x2;

/// pi/2 in three parts: PIO2_A + PIO2_B + PIO2_C = pi/2 to about 1e-40.
const PIO2_A: f64 = 1.5707963267341256;
const PIO2_B: f64 = 6.077100506506192e-11;
const PIO2_C: f64 = 2.0222662487959506e-21;

/// 1.5 * 2^52: adding it to |y| < 2^51 rounds y to an integer held in the low mantissa bits.
const ROUND_MAGIC: f64 = 6755399441055744.0;

/// sin r = r + r^3 (S1 + r^2 (S2 + ... r^2 S6)) on [-pi/4, pi/4].
const S: [f64; 6] = [
    -0.16666666666666632,
    0.00833333333332249,
    -0.0001984126982985795,
    2.7557313707070068e-06,
    -2.5050760253406863e-08,
    1.58969099521155e-10,
];

/// cos r = 1 - r^2/2 + r^4 (C1 + r^2 (C2 + ... r^2 C6)) on [-pi/4, pi/4].
const C: [f64; 6] = [
    0.0416666666666666,
    -0.001388888888887411,
    2.480158728947673e-05,
    -2.7557314351390663e-07,
    2.087572321298175e-09,
    -1.1359647557788195e-11,
];

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // Non-finite and far angles take the library path (NaN included).
    if x.is_nan() || x.abs() > 1e5 {
        return x.sin_cos();
    }
    // k = x / (pi/2) rounded to the nearest integer (ties to even) by the 1.5 * 2^52 trick, exact
    // for |x / (pi/2)| < 2^51: adding the constant leaves no fraction bits, and its low mantissa
    // bits hold k in two's complement. (`f64::round` is a library call without SSE4.1.)
    let t = x * std::f64::consts::FRAC_2_PI + ROUND_MAGIC;
    let quadrant = t.to_bits();
    let k = t - ROUND_MAGIC;
    let r = ((x - k * PIO2_A) - k * PIO2_B) - k * PIO2_C;
    let z = r * r;
    // Both polynomials at once, lane 0 sin's and lane 1 cos's (the same operations in the same
    // order as one at a time, so the same bits).
    let zz = f64x2::new([z, z]);
    let mut p = SC[5];
    for coefficients in SC[..5].iter().rev() {
        p = p * zz + *coefficients;
    }
    let [sp, cp] = p.to_array();
    let s = r + r * z * sp;
    // 1 - z/2 + z^2 cp, with the rounding of 1 - z/2 recovered (fdlibm's trick) so that cos
    // keeps its last bits near r = pi/4.
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z * z * cp);
    // (sin x, cos x) = (s, c), (c, -s), (-s, -c) or (-c, s) for k = 0, 1, 2, 3 (mod 4): a sum
    // of s and c weighted by 0 and +-1 from a table, without branches (random joint angles would
    // mispredict them). Products by 0 and 1 are exact, so the result is s, c or their negation.
    let quadrant = (quadrant & 3) as usize;
    let sc = f64x2::new([s, s]) * FROM_S[quadrant] + f64x2::new([c, c]) * FROM_C[quadrant];
    let [sin, cos] = sc.to_array();
    (sin, cos)
}

/// `(S_i, C_i)`, the two polynomials' coefficients side by side.
const SC: [f64x2; 6] = {
    let mut sc = [f64x2::new([0.0, 0.0]); 6];
    let mut i = 0;
    while i < 6 {
        sc[i] = f64x2::new([S[i], C[i]]);
        i += 1;
    }
    sc
};

/// Per quadrant `k mod 4`, the weights of `s` and of `c` in `(sin x, cos x)`.
const FROM_S: [f64x2; 4] = [
    f64x2::new([1.0, 0.0]),
    f64x2::new([0.0, -1.0]),
    f64x2::new([-1.0, 0.0]),
    f64x2::new([0.0, 1.0]),
];
const FROM_C: [f64x2; 4] = [
    f64x2::new([0.0, 1.0]),
    f64x2::new([1.0, 0.0]),
    f64x2::new([0.0, -1.0]),
    f64x2::new([-1.0, 0.0]),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        let scale = a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
        (a - b).abs() / (scale * f64::EPSILON)
    }

    #[test]
    fn matches_the_c_library() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut worst_abs: f64 = 0.0;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            for (a, b) in [(s, s0), (c, c0)] {
                worst_abs = worst_abs.max((a - b).abs());
                if x.abs() <= std::f64::consts::FRAC_PI_4 {
                    assert!(ulps(a, b) <= 2.0, "x = {x:e}: {a:e} vs {b:e}");
                }
            }
        };
        for _ in 0..200_000 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
            check((u - 0.5) * 20.0); // joint angles
            check((u - 0.5) * 2e5); // many turns
            check((u - 0.5) * 1.6); // the reduced range itself
            check((u - 0.5) * 1e-6); // near zero
        }
        for k in -40..=40 {
            let x = k as f64 * std::f64::consts::FRAC_PI_4;
            for d in [-1e-12, 0.0, 1e-12] {
                check(x + d);
            }
        }
        for x in [0.0, -0.0, 1e-300, 5e-324, 1e5, -1e5, 3e5, 1e300] {
            check(x);
        }
        assert!(worst_abs <= f64::EPSILON, "{worst_abs:e}");
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }
}
