//! Dense LU decomposition with partial pivoting on row-major slices.
//!
//! Rows are swapped physically, so after [`lu_factor`] the n·n slice holds
//! L (unit lower triangle, below the diagonal) and U (upper triangle) of
//! P·A, where P applies the swaps `piv[0]`, `piv[1]`, … in order. Row-major
//! storage keeps the elimination's inner loop contiguous. No heap, no
//! panics for any input (a zero or non-finite pivot is reported instead).
//!
//! Both integrator front ends share this code (see `crate::rosenbrock`):
//! `Integrator<N>` lends its `[[f64; N]; N]` flattened, and with the
//! dimension a `Fixed<N>` the trip counts are
//! compile-time constants, as they were when this worked on arrays.
//!
//! Why not nalgebra's `SMatrix::lu`: the generated Jacobians arrive as
//! row-major `[[f64; N]; N]` and are mostly zeros (the nine-speed model has
//! 120 structural non-zeros of 841); this elimination skips zero
//! multipliers, which a dense library LU does not, reports the column of a
//! zero pivot for the `Singular` error, and needs no conversion to
//! column-major storage.

use crate::math::{abs, is_finite};
use crate::rosenbrock::Dim;

/// Factors the n·n row-major `a` in place (n = `dim.n()`; `a` and `piv`
/// may be longer, the rest is untouched). On a zero (or non-finite) pivot
/// returns the index of the column in which elimination stopped.
#[allow(clippy::needless_range_loop)]
pub(crate) fn lu_factor<D: Dim>(dim: D, a: &mut [f64], piv: &mut [usize]) -> Result<(), usize> {
    let n = dim.n();
    let a = &mut a[..n * n];
    let piv = &mut piv[..n];
    for k in 0..n {
        let mut p = k;
        let mut big = abs(a[k * n + k]);
        for i in k + 1..n {
            let v = abs(a[i * n + k]);
            if v > big {
                big = v;
                p = i;
            }
        }
        piv[k] = p;
        if !(big > 0.0 && is_finite(big)) {
            return Err(k);
        }
        if p != k {
            let (top, bottom) = a.split_at_mut(p * n);
            top[k * n..k * n + n].swap_with_slice(&mut bottom[..n]);
        }
        let inv = 1.0 / a[k * n + k];
        let (top, bottom) = a.split_at_mut((k + 1) * n);
        let row_k = &top[k * n..k * n + n];
        for row in bottom.chunks_exact_mut(n) {
            let l = row[k] * inv;
            row[k] = l;
            if l != 0.0 {
                for j in k + 1..n {
                    row[j] -= l * row_k[j];
                }
            }
        }
    }
    Ok(())
}

/// Solves (P·A)·x = P·b in place with the factors from [`lu_factor`].
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(crate) fn lu_solve<D: Dim>(dim: D, lu: &[f64], piv: &[usize], b: &mut [f64]) {
    let n = dim.n();
    let lu = &lu[..n * n];
    let piv = &piv[..n];
    let b = &mut b[..n];
    // piv[n − 1] = n − 1 always (the last column has one candidate row).
    for k in 0..n.saturating_sub(1) {
        let p = piv[k];
        if p != k {
            b.swap(k, p);
        }
    }
    for i in 1..n {
        let row = &lu[i * n..i * n + n];
        let mut s = b[i];
        for j in 0..i {
            s -= row[j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let row = &lu[i * n..i * n + n];
        let mut s = b[i];
        for j in i + 1..n {
            s -= row[j] * b[j];
        }
        b[i] = s / row[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rosenbrock::{Fixed, Runtime};

    #[test]
    fn solves_a_system_that_needs_pivoting() {
        let a0 = [[0.0, 2.0, 1.0], [1.0, 1.0, 1.0], [4.0, -1.0, 3.0]];
        let x_true = [1.0, -2.0, 3.0];
        let mut b0 = [0.0; 3];
        for i in 0..3 {
            for j in 0..3 {
                b0[i] += a0[i][j] * x_true[j];
            }
        }
        // The same factors and solution whether n is a constant or not.
        let mut a = a0;
        let mut piv = [0; 3];
        let mut b = b0;
        lu_factor(Fixed::<3>, a.as_flattened_mut(), &mut piv).unwrap();
        lu_solve(Fixed::<3>, a.as_flattened(), &piv, &mut b);
        for i in 0..3 {
            assert!((b[i] - x_true[i]).abs() < 1e-14, "{b:?}");
        }
        let mut a2 = a0;
        let mut piv2 = [0; 3];
        let mut b2 = b0;
        lu_factor(Runtime(3), a2.as_flattened_mut(), &mut piv2).unwrap();
        lu_solve(Runtime(3), a2.as_flattened(), &piv2, &mut b2);
        assert_eq!(piv, piv2);
        assert_eq!(piv, [2, 2, 2]);
        assert_eq!(b.map(f64::to_bits), b2.map(f64::to_bits));
    }

    #[test]
    fn reports_the_singular_column() {
        let mut a = [1.0, 2.0, 2.0, 4.0];
        let mut piv = [0; 2];
        assert_eq!(lu_factor(Fixed::<2>, &mut a, &mut piv), Err(1));
        let mut z = [0.0; 4];
        assert_eq!(lu_factor(Runtime(2), &mut z, &mut piv), Err(0));
        let mut nan = [f64::NAN, 0.0, 0.0, 1.0];
        assert_eq!(lu_factor(Fixed::<2>, &mut nan, &mut piv), Err(0));
    }
}
