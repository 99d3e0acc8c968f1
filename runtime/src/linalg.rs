//! Dense LU decomposition with partial pivoting on fixed-size arrays.
//!
//! Rows are swapped physically, so after [`lu_factor`] the array holds L
//! (unit lower triangle, below the diagonal) and U (upper triangle) of P·A,
//! where P applies the swaps `piv[0]`, `piv[1]`, … in order. Row-major
//! storage keeps the elimination's inner loop contiguous. No heap, no
//! panics for any input (a zero or non-finite pivot is reported instead).
//!
//! Why not nalgebra's `SMatrix::lu`: the generated Jacobians arrive as
//! row-major `[[f64; N]; N]` and are mostly zeros (the nine-speed model has
//! 120 structural non-zeros of 841); this elimination skips zero
//! multipliers, which a dense library LU does not, reports the column of a
//! zero pivot for the `Singular` error, and needs no conversion to
//! column-major storage.

use crate::math::{abs, is_finite};

/// Factors `a` in place. On a zero (or non-finite) pivot returns the index
/// of the column in which elimination stopped.
#[allow(clippy::needless_range_loop)]
pub(crate) fn lu_factor<const N: usize>(
    a: &mut [[f64; N]; N],
    piv: &mut [usize; N],
) -> Result<(), usize> {
    for k in 0..N {
        let mut p = k;
        let mut big = abs(a[k][k]);
        for i in k + 1..N {
            let v = abs(a[i][k]);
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
            a.swap(k, p);
        }
        let inv = 1.0 / a[k][k];
        let (top, bottom) = a.split_at_mut(k + 1);
        let row_k = &top[k];
        for row in bottom.iter_mut() {
            let l = row[k] * inv;
            row[k] = l;
            if l != 0.0 {
                for j in k + 1..N {
                    row[j] -= l * row_k[j];
                }
            }
        }
    }
    Ok(())
}

/// Solves (P·A)·x = P·b in place with the factors from [`lu_factor`].
#[allow(clippy::needless_range_loop)]
pub(crate) fn lu_solve<const N: usize>(lu: &[[f64; N]; N], piv: &[usize; N], b: &mut [f64; N]) {
    for k in 0..N {
        let p = piv[k];
        if p != k {
            b.swap(k, p);
        }
    }
    for i in 1..N {
        let row = &lu[i];
        let mut s = b[i];
        for j in 0..i {
            s -= row[j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..N).rev() {
        let row = &lu[i];
        let mut s = b[i];
        for j in i + 1..N {
            s -= row[j] * b[j];
        }
        b[i] = s / row[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_system_that_needs_pivoting() {
        let a0 = [[0.0, 2.0, 1.0], [1.0, 1.0, 1.0], [4.0, -1.0, 3.0]];
        let x_true = [1.0, -2.0, 3.0];
        let mut b = [0.0; 3];
        for i in 0..3 {
            for j in 0..3 {
                b[i] += a0[i][j] * x_true[j];
            }
        }
        let mut a = a0;
        let mut piv = [0; 3];
        lu_factor(&mut a, &mut piv).unwrap();
        lu_solve(&a, &piv, &mut b);
        for i in 0..3 {
            assert!((b[i] - x_true[i]).abs() < 1e-14, "{b:?}");
        }
    }

    #[test]
    fn reports_the_singular_column() {
        let mut a = [[1.0, 2.0], [2.0, 4.0]];
        let mut piv = [0; 2];
        assert_eq!(lu_factor(&mut a, &mut piv), Err(1));
        let mut z = [[0.0; 2]; 2];
        assert_eq!(lu_factor(&mut z, &mut piv), Err(0));
        let mut nan = [[f64::NAN, 0.0], [0.0, 1.0]];
        assert_eq!(lu_factor(&mut nan, &mut piv), Err(0));
    }
}
