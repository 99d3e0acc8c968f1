//! Float functions for `no_std` code.
//!
//! `core` provides no transcendental functions, so generated models and the
//! integrators call these thin wrappers over `libm` instead of `f64::sqrt`
//! and friends. The module also holds the smooth table interpolation that
//! generated code uses for measured curves (friction coefficient over slip
//! speed, engine torque over speed).

/// |x|.
#[inline]
pub fn abs(x: f64) -> f64 {
    libm::fabs(x)
}

/// Sign of x: −1, 0 or +1 (0 at x = 0, so that d|x|/dx at the kink is 0).
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The larger of a and b (b when they are equal).
#[inline]
pub fn max(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// The smaller of a and b (b when they are equal).
#[inline]
pub fn min(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// Heaviside step: 1 where x > 0, else 0 (the derivative of `max(x, 0)`).
#[inline]
pub fn step(x: f64) -> f64 {
    if x > 0.0 { 1.0 } else { 0.0 }
}

/// √x.
#[inline]
pub fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

/// eˣ.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// Natural logarithm.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// Hyperbolic tangent.
#[inline]
pub fn tanh(x: f64) -> f64 {
    libm::tanh(x)
}

/// Arc tangent.
#[inline]
pub fn atan(x: f64) -> f64 {
    libm::atan(x)
}

/// Sine.
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// Cosine.
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// xʸ.
#[inline]
pub fn pow(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}

/// xⁿ for an integer n, by repeated multiplication (exact for small n).
#[inline]
pub fn powi(x: f64, n: i32) -> f64 {
    let mut result = 1.0;
    let mut base = if n < 0 { 1.0 / x } else { x };
    let mut e = n.unsigned_abs();
    while e > 0 {
        if e & 1 == 1 {
            result *= base;
        }
        base *= base;
        e >>= 1;
    }
    result
}

/// Whether x is neither infinite nor NaN.
#[inline]
pub fn is_finite(x: f64) -> bool {
    x.is_finite()
}

/// Fritsch–Carlson slopes for a monotone piecewise-cubic Hermite interpolant
/// (PCHIP) through the points (xs[i], ys[i]); xs strictly increasing.
///
/// F. N. Fritsch and R. E. Carlson, "Monotone piecewise cubic interpolation",
/// SIAM J. Numer. Anal. 17(2), 1980: interior slopes are the weighted harmonic
/// mean of the neighbouring secant slopes (zero where they differ in sign),
/// end slopes from the one-sided three-point formula, limited so the
/// interpolant stays monotone on every interval where the data are.
///
/// `slopes` must have the length of `xs`. With fewer than two points the
/// slope is zero.
pub fn pchip_slopes(xs: &[f64], ys: &[f64], slopes: &mut [f64]) {
    let n = xs.len();
    for s in slopes.iter_mut() {
        *s = 0.0;
    }
    if n < 2 {
        return;
    }
    let h = |i: usize| xs[i + 1] - xs[i];
    let delta = |i: usize| (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]);
    if n == 2 {
        slopes[0] = delta(0);
        slopes[1] = delta(0);
        return;
    }
    for (i, slope) in slopes.iter_mut().enumerate().take(n - 1).skip(1) {
        let (d0, d1) = (delta(i - 1), delta(i));
        *slope = if d0 * d1 <= 0.0 {
            0.0
        } else {
            let (h0, h1) = (h(i - 1), h(i));
            let w1 = 2.0 * h1 + h0;
            let w2 = h1 + 2.0 * h0;
            (w1 + w2) / (w1 / d0 + w2 / d1)
        };
    }
    let end = |h0: f64, h1: f64, d0: f64, d1: f64| {
        let s = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if s * d0 <= 0.0 {
            0.0
        } else if d0 * d1 <= 0.0 && abs(s) > abs(3.0 * d0) {
            3.0 * d0
        } else {
            s
        }
    };
    slopes[0] = end(h(0), h(1), delta(0), delta(1));
    slopes[n - 1] = end(h(n - 2), h(n - 3), delta(n - 2), delta(n - 3));
}

/// The interval i with xs[i] ≤ x < xs[i+1] (the last one includes its right
/// end), or `None` outside [xs[0], xs[n-1]]; xs strictly increasing.
///
/// The index is counted, not searched: i = #{k in 1..n−1 : xs[k] ≤ x}, which
/// for increasing knots is the interval a left-to-right scan stops at. The
/// count has no data-dependent branch, so a slip speed that crosses knots
/// from one stage to the next costs no mispredicted branch, and with the
/// table's length known at the call site (a generated model passes its
/// `const` arrays) it unrolls. Issue 11: the tables were a tenth of a
/// Rodas4 step of the nine-speed model.
#[inline]
fn interval(xs: &[f64], x: f64) -> Option<usize> {
    let n = xs.len();
    if n < 2 || !(x >= xs[0] && x <= xs[n - 1]) {
        return None;
    }
    Some(xs[1..n - 1].iter().map(|&k| usize::from(k <= x)).sum())
}

/// Value of the cubic Hermite interpolant with knots `xs`, values `ys` and
/// slopes `ms` (see [`pchip_slopes`]) at x. Outside the table the end value
/// is held constant.
#[inline(always)]
pub fn pchip(xs: &[f64], ys: &[f64], ms: &[f64], x: f64) -> f64 {
    match interval(xs, x) {
        Some(i) => {
            let h = xs[i + 1] - xs[i];
            let s = (x - xs[i]) / h;
            let s2 = s * s;
            let s3 = s2 * s;
            let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
            let h10 = s3 - 2.0 * s2 + s;
            let h01 = -2.0 * s3 + 3.0 * s2;
            let h11 = s3 - s2;
            h00 * ys[i] + h10 * h * ms[i] + h01 * ys[i + 1] + h11 * h * ms[i + 1]
        }
        None if ys.is_empty() => 0.0,
        None if x < xs[0] => ys[0],
        None => ys[ys.len() - 1],
    }
}

/// First derivative of [`pchip`] with respect to x (zero outside the table).
#[inline(always)]
pub fn pchip_d1(xs: &[f64], ys: &[f64], ms: &[f64], x: f64) -> f64 {
    match interval(xs, x) {
        Some(i) => {
            let h = xs[i + 1] - xs[i];
            let s = (x - xs[i]) / h;
            let s2 = s * s;
            let d00 = 6.0 * s2 - 6.0 * s;
            let d10 = 3.0 * s2 - 4.0 * s + 1.0;
            let d01 = -6.0 * s2 + 6.0 * s;
            let d11 = 3.0 * s2 - 2.0 * s;
            (d00 * ys[i] + d01 * ys[i + 1]) / h + d10 * ms[i] + d11 * ms[i + 1]
        }
        None => 0.0,
    }
}

/// Second derivative of [`pchip`] with respect to x (zero outside the table).
#[inline]
pub fn pchip_d2(xs: &[f64], ys: &[f64], ms: &[f64], x: f64) -> f64 {
    match interval(xs, x) {
        Some(i) => {
            let h = xs[i + 1] - xs[i];
            let s = (x - xs[i]) / h;
            let e00 = 12.0 * s - 6.0;
            let e10 = 6.0 * s - 4.0;
            let e01 = -12.0 * s + 6.0;
            let e11 = 6.0 * s - 2.0;
            (e00 * ys[i] + e01 * ys[i + 1]) / (h * h) + (e10 * ms[i] + e11 * ms[i + 1]) / h
        }
        None => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const XS: [f64; 7] = [0.0, 0.5, 2.0, 10.0, 50.0, 200.0, 500.0];
    const YS: [f64; 7] = [0.100, 0.110, 0.120, 0.125, 0.125, 0.123, 0.120];

    fn slopes() -> [f64; 7] {
        let mut m = [0.0; 7];
        pchip_slopes(&XS, &YS, &mut m);
        m
    }

    #[test]
    fn pchip_interpolates_the_knots() {
        let m = slopes();
        for i in 0..XS.len() {
            assert!((pchip(&XS, &YS, &m, XS[i]) - YS[i]).abs() < 1e-15);
        }
    }

    #[test]
    fn pchip_stays_within_neighbouring_values() {
        // Monotone data on each interval give a monotone interpolant: no overshoot
        // above the friction plateau of 0.125.
        let m = slopes();
        for k in 0..=5000 {
            let x = k as f64 * 0.1;
            let y = pchip(&XS, &YS, &m, x);
            assert!(y <= 0.125 + 1e-15 && y >= 0.1 - 1e-15, "x = {x}, y = {y}");
        }
    }

    #[test]
    fn pchip_derivatives_match_finite_differences() {
        let m = slopes();
        for &x in &[0.2, 0.7, 1.9, 3.0, 17.0, 120.0, 300.0] {
            let h = 1e-6 * (1.0 + x);
            let fd1 = (pchip(&XS, &YS, &m, x + h) - pchip(&XS, &YS, &m, x - h)) / (2.0 * h);
            let fd2 = (pchip_d1(&XS, &YS, &m, x + h) - pchip_d1(&XS, &YS, &m, x - h)) / (2.0 * h);
            assert!((fd1 - pchip_d1(&XS, &YS, &m, x)).abs() < 1e-7, "d1 at {x}");
            assert!((fd2 - pchip_d2(&XS, &YS, &m, x)).abs() < 1e-5, "d2 at {x}");
        }
    }

    #[test]
    fn the_counted_interval_is_the_one_a_scan_finds() {
        // The scan the count replaced: the first i with x < xs[i + 1], the
        // last interval including its right end.
        let scan = |x: f64| {
            let mut i = 0;
            while i + 2 < XS.len() && x >= XS[i + 1] {
                i += 1;
            }
            i
        };
        let grid = (0..=5200).map(|k| k as f64 * 0.1 - 10.0);
        for x in grid.chain(XS) {
            let expected = (x >= XS[0] && x <= XS[6]).then(|| scan(x));
            assert_eq!(interval(&XS, x), expected, "x = {x}");
        }
        assert_eq!(interval(&XS, f64::NAN), None);
        assert_eq!(interval(&XS[..1], 0.0), None);
        assert_eq!(interval(&XS[..2], 0.5), Some(0));
    }

    #[test]
    fn pchip_holds_end_values_outside() {
        let m = slopes();
        assert_eq!(pchip(&XS, &YS, &m, -1.0), 0.100);
        assert_eq!(pchip(&XS, &YS, &m, 900.0), 0.120);
        assert_eq!(pchip_d1(&XS, &YS, &m, 900.0), 0.0);
    }

    #[test]
    fn powi_matches_repeated_multiplication() {
        assert_eq!(powi(3.0, 4), 81.0);
        assert_eq!(powi(2.0, -2), 0.25);
        assert_eq!(powi(5.0, 0), 1.0);
    }
}
