//! The small dense linear algebra the analyses share: rank, null space and
//! least-squares solves by singular value decomposition (nalgebra).
//!
//! Everything here returns `None`/empty instead of panicking: the SVD is run
//! with an iteration limit, and empty matrices are handled before nalgebra
//! sees them.

use nalgebra::{DMatrix, DVector};

/// Relative tolerance of rank decisions on constraint matrices: a singular
/// value counts as zero when it is below `RANK_RTOL` × the largest one.
pub(crate) const RANK_RTOL: f64 = 1e-9;

/// Absolute tolerance for matrices built from orthonormal basis vectors (their
/// singular values are O(1) or zero, so no rescaling is needed).
pub(crate) const BASIS_TOL: f64 = 1e-9;

/// Iteration limit of the SVD (it converges in a few dozen sweeps for the
/// matrices met here; the limit only guards against non-finite input).
const SVD_MAX_ITER: usize = 10_000;

/// A dense `rows.len() × n` matrix from row vectors (short rows are padded
/// with zeros, long rows truncated).
pub(crate) fn matrix_from_rows(rows: &[Vec<f64>], n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), n, |i, j| rows[i].get(j).copied().unwrap_or(0.0))
}

/// Singular values and right singular vectors (as the rows of Vᵀ, `n × n`) of
/// `a`. `a` is padded with zero rows to at least `n` rows, so that Vᵀ is
/// square and also spans the null space.
fn full_svd(a: &DMatrix<f64>) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let n = a.ncols();
    if n == 0 || !a.iter().all(|x| x.is_finite()) {
        return None;
    }
    let m = a.nrows().max(n);
    let padded = DMatrix::from_fn(m, n, |i, j| if i < a.nrows() { a[(i, j)] } else { 0.0 });
    let svd = padded.try_svd(false, true, f64::EPSILON, SVD_MAX_ITER)?;
    let v_t = svd.v_t?;
    Some((svd.singular_values, v_t))
}

/// Rank with a tolerance relative to the largest singular value
/// ([`RANK_RTOL`]); `None` only for non-finite input.
pub(crate) fn rank(a: &DMatrix<f64>) -> Option<usize> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return Some(0);
    }
    let (sv, _) = full_svd(a)?;
    let tol = RANK_RTOL * sv.max();
    Some(sv.iter().filter(|&&s| s > tol).count())
}

/// Rank with an absolute tolerance ([`BASIS_TOL`]), for matrices whose columns
/// are (pieces of) orthonormal vectors.
pub(crate) fn rank_abs(a: &DMatrix<f64>) -> Option<usize> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return Some(0);
    }
    let (sv, _) = full_svd(a)?;
    Some(sv.iter().filter(|&&s| s > BASIS_TOL).count())
}

/// An orthonormal basis of the null space {x : a·x = 0}, one vector per
/// entry; the tolerance is relative ([`RANK_RTOL`]). A matrix without rows
/// has the whole space as its null space.
pub(crate) fn null_space(a: &DMatrix<f64>) -> Option<Vec<DVector<f64>>> {
    let n = a.ncols();
    if a.nrows() == 0 {
        return Some(
            (0..n)
                .map(|j| DVector::from_fn(n, |i, _| if i == j { 1.0 } else { 0.0 }))
                .collect(),
        );
    }
    let (sv, v_t) = full_svd(a)?;
    let tol = RANK_RTOL * sv.max();
    Some(
        (0..n)
            .filter(|&i| sv[i] <= tol)
            .map(|i| v_t.row(i).transpose())
            .collect(),
    )
}

/// The unique solution of the (possibly over-determined) system a·x = b, or
/// `None` when a does not have full column rank or the system is
/// inconsistent (residual above `RANK_RTOL` relative to ‖b‖ and ‖a‖).
pub(crate) fn solve_unique(a: &DMatrix<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
    let (m, n) = a.shape();
    if n == 0 || m < n || b.len() != m || !a.iter().chain(b.iter()).all(|x| x.is_finite()) {
        return None;
    }
    let svd = a.clone().try_svd(true, true, f64::EPSILON, SVD_MAX_ITER)?;
    let tol = RANK_RTOL * svd.singular_values.max();
    if svd.rank(tol) < n {
        return None;
    }
    let x = svd.solve(b, tol).ok()?;
    let scale = 1.0 + a.norm() * x.norm() + b.norm();
    ((a * &x - b).norm() <= 1e3 * RANK_RTOL * scale).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_and_null_space_of_a_wide_matrix() {
        let a = matrix_from_rows(&[vec![1.0, -1.0, 0.0], vec![0.0, 1.0, -1.0]], 3);
        assert_eq!(rank(&a), Some(2));
        let ns = null_space(&a).unwrap();
        assert_eq!(ns.len(), 1);
        let v = &ns[0];
        assert!((v[0] - v[1]).abs() < 1e-12 && (v[1] - v[2]).abs() < 1e-12);
    }

    #[test]
    fn empty_and_degenerate_input_does_not_panic() {
        assert_eq!(rank(&DMatrix::zeros(0, 0)), Some(0));
        assert_eq!(rank(&DMatrix::zeros(3, 2)), Some(0));
        assert_eq!(null_space(&DMatrix::zeros(0, 2)).unwrap().len(), 2);
        assert!(null_space(&DMatrix::from_element(1, 1, f64::NAN)).is_none());
        let singular = matrix_from_rows(&[vec![1.0, 1.0], vec![1.0, 1.0]], 2);
        assert!(solve_unique(&singular, &DVector::from_vec(vec![1.0, 1.0])).is_none());
    }
}
