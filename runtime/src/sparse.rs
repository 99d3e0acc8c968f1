//! Sparse LU of the Rosenbrock iteration matrix 1/(hγ)·I − J along a plan
//! fixed before the integration starts.
//!
//! The Jacobians of generated models are sparse (the nine-speed model:
//! 120 structural non-zeros of 841) and their pattern is known at compile
//! time, so everything symbolic about the factorization — the pivot order,
//! the fill-in, where every update lands — is decided once by
//! [`OwnedLuPlan::build`](crate::sparse::OwnedLuPlan::build) (feature `alloc`; the
//! compiler calls it and writes the plan into the generated code as a
//! `static`). What is left for run time is a short index tape: gather J's
//! non-zeros, add the shift, eliminate, and two triangular sweeps. J comes
//! as its *values*: the structural non-zeros in the order of
//! [`LuPlan::entries`] (row-major), which is the order a generated model
//! writes them in (`System::jacobian_values`), so no dense N×N matrix is
//! formed (for the nine-speed model 120 values instead of 841 entries);
//! [`gather`] takes them out of a dense Jacobian. For a
//! generated model the compiler also writes that tape out as straight-line
//! code ([`Compiled`], every index a literal: about a fifth of the
//! instructions of interpreting the tape), which [`factor`], [`solve`] and
//! [`backward_error`] run when the plan has it. No heap, no panics for any
//! matrix (a plan from the planner or the compiler is consistent; a
//! hand-made one can be checked with [`LuPlan::is_consistent`]).
//!
//! Pivots are static and on the diagonal, in the planner's order. Whether
//! that is accurate for a given matrix cannot be judged by comparing the
//! sizes of entries: a model's states differ by ten orders of magnitude in
//! their units (a bristle deflection of 1e-5 rad, a pressure of 1e6 Pa), so
//! any magnitude rule (threshold pivoting's |a_kk| ≥ τ·max_i |a_ik|) answers
//! for the units, not for the matrix — measured, it rejected nearly every
//! factorization of the nine-speed launch at a scalar tolerance, and a
//! fifth with per-state tolerances, although the static pivots were
//! accurate. So the check is a posteriori and free of units: after the
//! first solve with new factors the integrator computes the componentwise
//! backward error (Oettli–Prager) of that solution,
//! ω = max_i |b − M·x|_i / (|M|·|x| + |b|)_i ([`backward_error`]), which
//! does not change when rows or columns are rescaled. A stable
//! factorization gives ω of a few ulp; if ω exceeds [`MAX_BACKWARD_ERROR`]
//! (or a pivot is zero or not finite, [`PivotRejected`]) the integrator
//! factors the same matrix with the dense pivoted LU (`crate::linalg`) and
//! solves again: a poor static pivot costs time, never accuracy.
//!
//! Why diagonal pivots suit this matrix: for small hγ the shift 1/(hγ)
//! dominates the diagonal; and the energy quadratures of an audited model
//! (states that nothing reads, whose Jacobian columns are empty) are
//! eliminated with no update to the dynamic block, so their rows can no
//! longer take pivots from it, as they did in the dense pivoted LU (issue
//! 11: 80–90× the steps at rtol 1e-12).

use crate::math::{abs, is_finite, max};

/// The largest componentwise backward error of a solve with the static
/// pivots that the integrator accepts (see the module docs). Measured once
/// on the nine-speed audit model at 13 states of the full-throttle run ×
/// h = 1e-4…0.1 s: the static pivots give at most 2e-13, while the dense
/// partial-pivoting LU reaches 1e-4…1 on the same matrices — row swaps by
/// magnitude mix rows of different units. 1e-10 sits well above the first
/// and far below any tolerance the integrator accepts.
pub const MAX_BACKWARD_ERROR: f64 = 1e-10;

/// The symbolic LU factorization of an n × n matrix with a given pattern:
/// its pivot order and the index tape that eliminates along it. Borrowed
/// slices, so a generated model holds it in a `static` and a run-time model
/// lends its [`OwnedLuPlan`](crate::sparse::OwnedLuPlan).
///
/// Value slots: the factors (L strictly below, U on and above the diagonal,
/// in the original row and column indices) live in `slots` values of a
/// flat buffer; the tape addresses them by slot number.
#[derive(Clone, Copy, Debug)]
pub struct LuPlan<'a> {
    /// The dimension n.
    pub n: usize,
    /// Number of value slots of the factors (structural non-zeros of L + U,
    /// fill-in included).
    pub slots: usize,
    /// For every structural non-zero (i, j) of J, its row-major dense index
    /// i·n + j and its slot, in row-major order. The k-th entry is the k-th
    /// of J's values that [`factor`] and [`backward_error`] read.
    pub entries: &'a [(u32, u32)],
    /// The slot of the diagonal (i, i), by row i.
    pub diag: &'a [u32],
    /// The pivot order: step s eliminates row and column `order[s]`.
    pub order: &'a [u32],
    /// Step s's column below the pivot is `lower[lower_start[s]..lower_start[s + 1]]`.
    pub lower_start: &'a [u32],
    /// (row i, slot of (i, k)) of the entries of L, step by step.
    pub lower: &'a [(u32, u32)],
    /// Step s's row right of the pivot is `upper[upper_start[s]..upper_start[s + 1]]`.
    pub upper_start: &'a [u32],
    /// (column j, slot of (k, j)) of the entries of U off the diagonal, step by step.
    pub upper: &'a [(u32, u32)],
    /// The slots the updates a_ij −= l_ik·u_kj write, step by step, for each
    /// lower entry (in order) the upper entries (in order).
    pub updates: &'a [u32],
    /// The same tape compiled to straight-line code, if the plan has it (a
    /// generated model's plan: the compiler emits it next to the tape);
    /// [`factor`] and [`solve`] then run it instead of interpreting the
    /// tape. `None` for a plan built at run time.
    pub compiled: Option<&'a Compiled>,
}

/// Two plans are equal when their tapes are: the compiled form is the same
/// tape as code (and function addresses are not comparable anyway).
impl PartialEq for LuPlan<'_> {
    fn eq(&self, other: &Self) -> bool {
        self.n == other.n
            && self.slots == other.slots
            && self.entries == other.entries
            && self.diag == other.diag
            && self.order == other.order
            && self.lower_start == other.lower_start
            && self.lower == other.lower
            && self.upper_start == other.upper_start
            && self.upper == other.upper
            && self.updates == other.updates
    }
}

impl Eq for LuPlan<'_> {}

/// [`Compiled::factor`]: (J's values, shift, vals) → the factors in `vals`.
pub type FactorFn = fn(&[f64], f64, &mut [f64]) -> Result<(), PivotRejected>;

/// [`Compiled::backward_error`]: (J's values, shift, b, x) → ω.
pub type BackwardErrorFn = fn(&[f64], f64, &[f64], &[f64]) -> Option<f64>;

/// A plan's tape as straight-line code, generated by the compiler with
/// every index a constant: the interpreted tape costs about 20 instructions
/// per entry in the loads of its index arrays and their bounds, the
/// straight-line form 2–3 (issue 11). Both do the same floating-point
/// operations in the same order (the tape skips no zero multiplier, so that
/// they do), hence bit-identical results: a generated model and the same
/// model interpreted, whose plan is built at run time without code,
/// integrate identically.
///
/// The functions take slices so that one type serves every model; a slice
/// shorter than the plan's non-zeros, slots or n is reported, not indexed out of
/// bounds (`factor` as a rejected pivot of row 0, `solve` by returning
/// `false`; the integrator's buffers are never short, see
/// [`LuPlan::is_consistent`]).
#[derive(Clone, Copy, Debug)]
pub struct Compiled {
    /// [`factor`]'s work: J's values (in [`LuPlan::entries`] order), the
    /// shift 1/(hγ) and the value slots.
    pub factor: FactorFn,
    /// [`solve`]'s work: the factors and b, solved in place; `false` (and b
    /// untouched) if a slice is too short.
    pub solve: fn(&[f64], &mut [f64]) -> bool,
    /// [`backward_error`]'s work: J's values, the shift, b and x; `None`
    /// if a slice is too short.
    pub backward_error: BackwardErrorFn,
}

/// A static pivot was zero or not finite: the matrix must be factored with
/// pivoting. Carries the row/column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PivotRejected(pub usize);

impl LuPlan<'_> {
    /// Whether the tape is consistent (every index in range, every start
    /// array monotone and complete), so that [`factor`] and [`solve`]
    /// cannot index out of bounds. The integrator checks it once per
    /// integration and ignores a plan that fails (dense LU then).
    pub fn is_consistent(&self, n: usize) -> bool {
        let n_ok = self.n == n;
        let slots = self.slots;
        let in_slots = |s: u32| (s as usize) < slots;
        let in_n = |i: u32| (i as usize) < n;
        let starts_ok = |start: &[u32], len: usize| {
            start.len() == n + 1
                && start.first() == Some(&0)
                && start.last().map(|&e| e as usize) == Some(len)
                && start.windows(2).all(|w| w[0] <= w[1])
        };
        if !(n_ok
            && self.diag.len() == n
            && self.order.len() == n
            && starts_ok(self.lower_start, self.lower.len())
            && starts_ok(self.upper_start, self.upper.len())
            && slots <= n * n)
        {
            return false;
        }
        let mut updates = 0usize;
        for s in 0..n {
            let nl = (self.lower_start[s + 1] - self.lower_start[s]) as usize;
            let nu = (self.upper_start[s + 1] - self.upper_start[s]) as usize;
            updates += nl * nu;
        }
        updates == self.updates.len()
            && self.entries.windows(2).all(|w| w[0].0 < w[1].0)
            && self
                .entries
                .iter()
                .all(|&(d, s)| (d as usize) < n * n && in_slots(s))
            && self.diag.iter().all(|&s| in_slots(s))
            && self.order.iter().all(|&k| in_n(k))
            && self.lower.iter().all(|&(i, s)| in_n(i) && in_slots(s))
            && self.upper.iter().all(|&(j, s)| in_n(j) && in_slots(s))
            && self.updates.iter().all(|&s| in_slots(s))
    }
}

/// Factors 1/(hγ)·I − J into `vals` (at least `plan.slots` long) along the
/// plan: `jac` holds J's values in [`LuPlan::entries`] order (at least
/// `plan.entries.len()`; [`gather`] makes them from a dense Jacobian),
/// `shift` = 1/(hγ). On
/// success the diagonal slots hold the reciprocals of the pivots (the
/// solves multiply). On a rejected pivot `vals` is garbage. Success says
/// nothing about accuracy: that is [`backward_error`]'s job.
///
/// The plan must be consistent for n ([`LuPlan::is_consistent`]); the
/// integrator checks that before it uses one.
#[inline]
pub fn factor(
    plan: &LuPlan<'_>,
    jac: &[f64],
    shift: f64,
    vals: &mut [f64],
) -> Result<(), PivotRejected> {
    if let Some(c) = plan.compiled {
        return (c.factor)(jac, shift, vals);
    }
    factor_tape(plan, jac, shift, vals)
}

/// [`factor`] by interpreting the tape (whatever `plan.compiled` says; the
/// tests compare the two forms through it).
pub fn factor_tape(
    plan: &LuPlan<'_>,
    jac: &[f64],
    shift: f64,
    vals: &mut [f64],
) -> Result<(), PivotRejected> {
    let vals = &mut vals[..plan.slots];
    vals.fill(0.0);
    for (&(_, s), &v) in plan.entries.iter().zip(&jac[..plan.entries.len()]) {
        vals[s as usize] = -v;
    }
    for &s in plan.diag {
        vals[s as usize] += shift;
    }
    let mut up = 0usize;
    for step in 0..plan.n {
        let k = plan.order[step] as usize;
        let lower =
            &plan.lower[plan.lower_start[step] as usize..plan.lower_start[step + 1] as usize];
        let upper =
            &plan.upper[plan.upper_start[step] as usize..plan.upper_start[step + 1] as usize];
        let dk_slot = plan.diag[k] as usize;
        let pivot = vals[dk_slot];
        if !(is_finite(pivot) && pivot != 0.0) {
            return Err(PivotRejected(k));
        }
        let inv = 1.0 / pivot;
        vals[dk_slot] = inv;
        for &(_, ls) in lower {
            let l = vals[ls as usize] * inv;
            vals[ls as usize] = l;
            let targets = &plan.updates[up..up + upper.len()];
            up += upper.len();
            for (&(_, us), &t) in upper.iter().zip(targets) {
                vals[t as usize] -= l * vals[us as usize];
            }
        }
    }
    Ok(())
}

/// Solves (1/(hγ)·I − J)·x = b in place with the factors of [`factor`].
#[inline]
pub fn solve(plan: &LuPlan<'_>, vals: &[f64], b: &mut [f64]) {
    if let Some(c) = plan.compiled {
        if (c.solve)(vals, b) {
            return;
        }
    }
    solve_tape(plan, vals, b)
}

/// [`solve`] by interpreting the tape (whatever `plan.compiled` says).
pub fn solve_tape(plan: &LuPlan<'_>, vals: &[f64], b: &mut [f64]) {
    let n = plan.n;
    let b = &mut b[..n];
    let vals = &vals[..plan.slots];
    let (order, lower, upper) = (plan.order, plan.lower, plan.upper);
    // Steps zipped with their [start, end) windows: no index checks on the
    // tape's own arrays in the loops.
    for (&k, w) in order.iter().zip(plan.lower_start.windows(2)) {
        let bk = b[k as usize];
        for &(i, s) in &lower[w[0] as usize..w[1] as usize] {
            b[i as usize] -= vals[s as usize] * bk;
        }
    }
    for (&k, w) in order.iter().zip(plan.upper_start.windows(2)).rev() {
        let mut x = b[k as usize];
        for &(j, s) in &upper[w[0] as usize..w[1] as usize] {
            x -= vals[s as usize] * b[j as usize];
        }
        b[k as usize] = x * vals[plan.diag[k as usize] as usize];
    }
}

/// The componentwise backward error ω = max_i |b − M·x|_i / (|M|·|x| + |b|)_i
/// of a solution x of M·x = b, M = `shift`·I − J, with J's values in
/// `jac` ([`LuPlan::entries`] order, as for [`factor`]): the smallest relative perturbation of
/// every entry of M and b for which x is exact (Oettli and Prager 1964). It
/// does not change when rows or columns of M are rescaled, which is why the
/// integrator judges the static pivots by it. NaN if anything is not
/// finite. Needs the plan's entries in row-major order (as the planner
/// writes them; [`LuPlan::is_consistent`] checks it).
pub fn backward_error(plan: &LuPlan<'_>, jac: &[f64], shift: f64, b: &[f64], x: &[f64]) -> f64 {
    if let Some(c) = plan.compiled {
        if let Some(w) = (c.backward_error)(jac, shift, b, x) {
            return w;
        }
    }
    backward_error_tape(plan, jac, shift, b, x)
}

/// [`backward_error`] by interpreting the plan's entries (whatever
/// `plan.compiled` says).
pub fn backward_error_tape(
    plan: &LuPlan<'_>,
    jac: &[f64],
    shift: f64,
    b: &[f64],
    x: &[f64],
) -> f64 {
    let n = plan.n;
    let (b, x) = (&b[..n], &x[..n]);
    let entries = plan.entries;
    let jac = &jac[..entries.len()];
    let mut e = 0;
    let mut worst = 0.0;
    for i in 0..n {
        let diag = shift * x[i];
        let mut r = diag - b[i];
        let mut s = abs(diag) + abs(b[i]);
        let end = (i + 1) * n;
        while e < entries.len() && (entries[e].0 as usize) < end {
            let d = entries[e].0 as usize;
            let v = jac[e] * x[d - i * n];
            r -= v;
            s += abs(v);
            e += 1;
        }
        // A floor for rows whose every term has underflowed (a decayed
        // pressure of 1e-322 Pa), where the ratio of two subnormals means
        // nothing.
        let w = abs(r) / max(s, UNDERFLOW_FLOOR);
        // A NaN is carried through (and stays).
        if w.is_nan() || w > worst {
            worst = w;
        }
    }
    worst
}

/// J's values in [`LuPlan::entries`] order out of the dense row-major n·n
/// Jacobian `dense`, into `values` (at least `plan.entries.len()` long):
/// what [`factor`] and [`backward_error`] read, for a system that writes only
/// the dense form.
pub fn gather(plan: &LuPlan<'_>, dense: &[f64], values: &mut [f64]) {
    for (&(d, _), v) in plan.entries.iter().zip(values.iter_mut()) {
        *v = dense[d as usize];
    }
}

/// [`gather`] within one buffer: the dense Jacobian in `buf[..n·n]` becomes
/// its values in `buf[..plan.entries.len()]` (the rest is left as it was).
/// Safe in place because the entries are strictly increasing, so the k-th
/// dense index is at least k and is read before anything overwrites it.
pub(crate) fn gather_in_place(plan: &LuPlan<'_>, buf: &mut [f64]) {
    for (k, &(d, _)) in plan.entries.iter().enumerate() {
        buf[k] = buf[d as usize];
    }
}

/// The dense row-major 1/(hγ)·I − J (`shift` = 1/(hγ)) into `m[..n·n]`
/// from J's values (the dense fallback of a sparse factorization). The
/// entries outside the pattern are −0.0, the negation of the zeros a dense
/// Jacobian holds there, so the dense LU sees bit for bit the matrix it saw
/// when it was formed from the dense Jacobian.
pub(crate) fn iteration_matrix(plan: &LuPlan<'_>, jac: &[f64], shift: f64, m: &mut [f64]) {
    let n = plan.n;
    let m = &mut m[..n * n];
    m.fill(-0.0);
    for (&(d, _), &v) in plan.entries.iter().zip(jac) {
        m[d as usize] = -v;
    }
    for i in 0..n {
        m[i * n + i] += shift;
    }
}

/// Row scales below this (f64's smallest normal number over ε, 1e-292) are
/// treated as this in [`backward_error`] (public for its compiled form).
pub const UNDERFLOW_FLOOR: f64 = f64::MIN_POSITIVE / f64::EPSILON;

#[cfg(feature = "alloc")]
pub use plan::OwnedLuPlan;

#[cfg(feature = "alloc")]
mod plan {
    //! The planner: a Markowitz order of diagonal pivots and the symbolic
    //! elimination that records the tape.
    use alloc::collections::BTreeSet;
    use alloc::vec::Vec;

    use super::LuPlan;

    /// An [`LuPlan`] that owns its tape (built at run time, or by the
    /// compiler before it writes the plan out as a `static`).
    #[derive(Clone, Debug, PartialEq, Eq)]
    pub struct OwnedLuPlan {
        /// The dimension.
        pub n: usize,
        /// See [`LuPlan::slots`].
        pub slots: usize,
        /// See [`LuPlan::entries`].
        pub entries: Vec<(u32, u32)>,
        /// See [`LuPlan::diag`].
        pub diag: Vec<u32>,
        /// See [`LuPlan::order`].
        pub order: Vec<u32>,
        /// See [`LuPlan::lower_start`].
        pub lower_start: Vec<u32>,
        /// See [`LuPlan::lower`].
        pub lower: Vec<(u32, u32)>,
        /// See [`LuPlan::upper_start`].
        pub upper_start: Vec<u32>,
        /// See [`LuPlan::upper`].
        pub upper: Vec<(u32, u32)>,
        /// See [`LuPlan::updates`].
        pub updates: Vec<u32>,
    }

    impl OwnedLuPlan {
        /// Plans the LU of an n × n matrix whose structural non-zeros are
        /// `pattern` ((row, column) pairs; the diagonal is added, duplicates
        /// and out-of-range pairs are ignored).
        ///
        /// Order: Markowitz's rule restricted to the diagonal — at each step
        /// the pivot k with the fewest (r_k − 1)·(c_k − 1) updates in the
        /// remaining pattern (ties: fewer r_k + c_k, then the lower index),
        /// which keeps fill-in low and eliminates rows whose columns are
        /// empty (the audit quadratures) first, at no cost.
        pub fn build(n: usize, pattern: &[(u32, u32)]) -> Self {
            let mut rows: Vec<BTreeSet<usize>> = (0..n).map(|i| BTreeSet::from([i])).collect();
            let mut cols: Vec<BTreeSet<usize>> = (0..n).map(|j| BTreeSet::from([j])).collect();
            let mut jac_entries: BTreeSet<(usize, usize)> = BTreeSet::new();
            for &(i, j) in pattern {
                let (i, j) = (i as usize, j as usize);
                if i < n && j < n {
                    rows[i].insert(j);
                    cols[j].insert(i);
                    jac_entries.insert((i, j));
                }
            }
            // The symbolic elimination: `rows`/`cols` hold the active
            // submatrix; the factors' pattern accumulates in `lu`.
            let mut lu: BTreeSet<(usize, usize)> = (0..n).map(|i| (i, i)).collect();
            lu.extend(jac_entries.iter().copied());
            let mut done = alloc::vec![false; n];
            let mut order = Vec::with_capacity(n);
            let mut steps: Vec<(Vec<usize>, Vec<usize>)> = Vec::with_capacity(n);
            for _ in 0..n {
                let k = (0..n)
                    .filter(|&k| !done[k])
                    .min_by_key(|&k| {
                        let (r, c) = (rows[k].len(), cols[k].len());
                        ((r - 1) * (c - 1), r + c, k)
                    })
                    .expect("one pivot left per remaining step");
                done[k] = true;
                order.push(k);
                let below: Vec<usize> = cols[k].iter().copied().filter(|&i| i != k).collect();
                let right: Vec<usize> = rows[k].iter().copied().filter(|&j| j != k).collect();
                for &i in &below {
                    for &j in &right {
                        lu.insert((i, j));
                        rows[i].insert(j);
                        cols[j].insert(i);
                    }
                }
                for &i in &below {
                    rows[i].remove(&k);
                }
                for &j in &right {
                    cols[j].remove(&k);
                }
                rows[k].clear();
                cols[k].clear();
                steps.push((below, right));
            }
            // Slots in row-major order of the factors' pattern.
            let index: alloc::collections::BTreeMap<(usize, usize), u32> = lu
                .iter()
                .enumerate()
                .map(|(s, &ij)| (ij, s as u32))
                .collect();
            let at = |i: usize, j: usize| index[&(i, j)];
            let entries = jac_entries
                .iter()
                .map(|&(i, j)| ((i * n + j) as u32, at(i, j)))
                .collect();
            let diag = (0..n).map(|i| at(i, i)).collect();
            let mut lower_start = alloc::vec![0u32];
            let mut upper_start = alloc::vec![0u32];
            let (mut lower, mut upper, mut updates) = (Vec::new(), Vec::new(), Vec::new());
            for (&k, (below, right)) in order.iter().zip(&steps) {
                for &i in below {
                    lower.push((i as u32, at(i, k)));
                    for &j in right {
                        updates.push(at(i, j));
                    }
                }
                for &j in right {
                    upper.push((j as u32, at(k, j)));
                }
                lower_start.push(lower.len() as u32);
                upper_start.push(upper.len() as u32);
            }
            OwnedLuPlan {
                n,
                slots: lu.len(),
                entries,
                diag,
                order: order.iter().map(|&k| k as u32).collect(),
                lower_start,
                lower,
                upper_start,
                upper,
                updates,
            }
        }

        /// The plan as borrowed slices.
        pub fn as_plan(&self) -> LuPlan<'_> {
            LuPlan {
                n: self.n,
                slots: self.slots,
                entries: &self.entries,
                diag: &self.diag,
                order: &self.order,
                lower_start: &self.lower_start,
                lower: &self.lower,
                upper_start: &self.upper_start,
                upper: &self.upper,
                updates: &self.updates,
                compiled: None,
            }
        }
    }
}

#[cfg(all(test, feature = "alloc"))]
mod tests {
    use super::*;
    use alloc::vec;
    use alloc::vec::Vec;

    /// An arrow matrix (dense last row and column, diagonal otherwise)
    /// ordered badly by index: eliminating row 0 first fills everything.
    /// Markowitz leaves the hub to the end, so no fill at all.
    #[test]
    fn markowitz_avoids_the_fill_of_an_arrow_matrix() {
        let n = 6;
        let mut pattern = Vec::new();
        for i in 0..n as u32 {
            pattern.push((0, i));
            pattern.push((i, 0));
        }
        let plan = OwnedLuPlan::build(n, &pattern);
        // The hub goes when only one other row is left (a 2 × 2 block).
        assert!(plan.order[n - 2..].contains(&0), "{:?}", plan.order);
        // Structural non-zeros: the diagonal plus the arrow's 2(n − 1).
        assert_eq!(plan.slots, n + 2 * (n - 1));
        assert!(plan.as_plan().is_consistent(n));
        assert!(!plan.as_plan().is_consistent(n + 1));
    }

    #[test]
    fn factors_and_solves_a_small_unsymmetric_system() {
        // J with entries on a random-looking pattern; M = 3·I − J.
        let n = 4;
        let jac = [
            1.0, 0.0, 2.0, 0.0, //
            0.0, -1.0, 0.0, 0.5, //
            -2.0, 0.0, 0.0, 1.0, //
            0.0, 3.0, -1.0, 0.0,
        ];
        let pattern: Vec<(u32, u32)> = (0..n * n)
            .filter(|&k| jac[k] != 0.0)
            .map(|k| ((k / n) as u32, (k % n) as u32))
            .collect();
        let plan = OwnedLuPlan::build(n, &pattern);
        let plan = plan.as_plan();
        let mut vals = vec![0.0; plan.slots];
        let mut values = vec![0.0; plan.entries.len()];
        gather(&plan, &jac, &mut values);
        let mut inplace = jac.to_vec();
        gather_in_place(&plan, &mut inplace);
        assert_eq!(&inplace[..values.len()], &values[..]);
        let mut m = vec![1.0; n * n];
        iteration_matrix(&plan, &values, 3.0, &mut m);
        for i in 0..n {
            for j in 0..n {
                let want = if i == j { 3.0 } else { 0.0 } - jac[i * n + j];
                assert_eq!(m[i * n + j], want, "({i}, {j})");
            }
        }
        factor(&plan, &values, 3.0, &mut vals).unwrap();
        let x_true = [1.0, -2.0, 0.5, 4.0];
        let mut b = [0.0; 4];
        for i in 0..n {
            for j in 0..n {
                let m = if i == j { 3.0 } else { 0.0 } - jac[i * n + j];
                b[i] += m * x_true[j];
            }
        }
        let b0 = b;
        solve(&plan, &vals, &mut b);
        assert!(backward_error(&plan, &values, 3.0, &b0, &b) < 1e-15);
        for i in 0..n {
            assert!((b[i] - x_true[i]).abs() < 1e-14, "{b:?}");
        }
    }

    #[test]
    fn a_zero_or_non_finite_pivot_is_rejected() {
        let plan = OwnedLuPlan::build(1, &[(0, 0)]);
        let mut vals = [0.0];
        assert_eq!(
            factor(&plan.as_plan(), &[2.0], 2.0, &mut vals),
            Err(PivotRejected(0))
        );
        assert_eq!(
            factor(&plan.as_plan(), &[f64::NAN], 2.0, &mut vals),
            Err(PivotRejected(0))
        );
        assert_eq!(factor(&plan.as_plan(), &[1.0], 2.0, &mut vals), Ok(()));
        assert_eq!(vals[0], 1.0);
    }
}
