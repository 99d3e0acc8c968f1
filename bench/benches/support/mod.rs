//! What the nine-speed benchmarks share with their correctness test
//! (`bench/tests/bench_support.rs`): the take-off launch (inputs and the initial
//! state), a finite-difference Jacobian wrapper, a call-counting wrapper, and
//! a copy of a plain dense LU on `[[f64; N]; N]` to time from outside the
//! runtime.
// Matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop, dead_code)]

use std::cell::Cell;
use std::rc::Rc;

use orrery::models::nine_speed::{self, M, N, NineSpeed, input, state};
use orrery::runtime::{InputSignals, System};

/// Simulated duration of the launch (s).
pub const LAUNCH_END: f64 = 3.0;

/// Engine speed at the start of the launch: 1000 rpm in rad/s.
pub const OMEGA_IN_0: f64 = 104.72;

/// Full clamp pressure of the applied brakes FC2 and FC4 (Pa).
pub const P_FULL: f64 = 20e5;

/// FC1's pressure command (Pa) as (t, p) corners: 1.5 bar at 0 s, 15 bar at
/// 1 s, 20 bar from 1.5 s on.
pub const FC1_CORNERS: [(f64, f64); 3] = [(0.0, 1.5e5), (1.0, 15e5), (1.5, 20e5)];

/// The take-off inputs: full throttle, FC2 and FC4 commanded to 20 bar, FC1
/// ramping through [`FC1_CORNERS`], everything else 0.
#[derive(Clone, Copy, Debug, Default)]
pub struct LaunchInputs;

impl LaunchInputs {
    /// FC1's command and its right derivative at t.
    pub fn fc1(t: f64) -> (f64, f64) {
        let c = &FC1_CORNERS;
        if t < c[0].0 {
            return (c[0].1, 0.0);
        }
        for w in c.windows(2) {
            let ((t0, p0), (t1, p1)) = (w[0], w[1]);
            if t < t1 {
                let slope = (p1 - p0) / (t1 - t0);
                return (p0 + slope * (t - t0), slope);
            }
        }
        (c[c.len() - 1].1, 0.0)
    }
}

impl InputSignals<M> for LaunchInputs {
    fn eval(&self, t: f64, u: &mut [f64; M], du_dt: &mut [f64; M]) {
        *u = [0.0; M];
        *du_dt = [0.0; M];
        u[input::throttle] = 1.0;
        u[input::p_cmd_FC2] = P_FULL;
        u[input::p_cmd_FC4] = P_FULL;
        let (p, dp) = Self::fc1(t);
        u[input::p_cmd_FC1] = p;
        du_dt[input::p_cmd_FC1] = dp;
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        FC1_CORNERS.iter().map(|c| c.0).find(|&tc| tc > t)
    }
}

/// The bristle states of the clutches the launch leaves open (FC3, FC5,
/// FC6: no pressure command, no initial pressure, so no clamp force): their
/// z acts on no other state, so errors in them are left out of the accuracy
/// figures.
pub const OPEN_CLUTCH_BRISTLES: [usize; 3] = [state::z_FC3, state::z_FC5, state::z_FC6];

/// The launch model: the generated nine-speed model with [`LaunchInputs`].
pub fn launch_model() -> NineSpeed<LaunchInputs> {
    NineSpeed::new(LaunchInputs)
}

/// Tooth ratios k = z_ring / z_sun of EG1 … EG4.
pub const K: [f64; 4] = [86.0 / 46.0, 122.0 / 42.0, 139.0 / 47.0, 91.0 / 45.0];

/// The initial state of the launch: engine at 1000 rpm, 1st gear's FC2 and
/// FC4 applied (a1 and b3c4 held), the output c3b4 at rest, member speeds
/// from the four Willis relations ω_a + k·ω_c = (k+1)·ω_b, pressures
/// p_FC2 = p_FC4 = 20 bar and p_FC1 = 1.5 bar, everything else 0.
pub fn launch_initial_state() -> [f64; N] {
    let [k1, k2, k3, k4] = K;
    let w_in = OMEGA_IN_0;
    let w_a1 = 0.0;
    let w_b3c4 = 0.0;
    let w_c3b4 = 0.0;
    // EG3 (c1a3, b3c4, c3b4): ω_c1a3 = (k3+1)·ω_b3c4 − k3·ω_c3b4.
    let w_c1a3 = (k3 + 1.0) * w_b3c4 - k3 * w_c3b4;
    // EG1 (a1, b1c2, c1a3): ω_b1c2 = (ω_a1 + k1·ω_c1a3)/(k1+1).
    let w_b1c2 = (w_a1 + k1 * w_c1a3) / (k1 + 1.0);
    // EG2 (in, b2, b1c2): ω_b2 = (ω_in + k2·ω_b1c2)/(k2+1) = ω_in/(1+k2).
    let w_b2 = (w_in + k2 * w_b1c2) / (k2 + 1.0);
    // EG4 (a4, c3b4, b3c4): ω_a4 = (k4+1)·ω_c3b4 − k4·ω_b3c4.
    let w_a4 = (k4 + 1.0) * w_c3b4 - k4 * w_b3c4;
    let mut x = [0.0; N];
    x[state::omega_in] = w_in;
    x[state::omega_b2] = w_b2;
    x[state::omega_b1c2] = w_b1c2;
    x[state::omega_a1] = w_a1;
    x[state::omega_c1a3] = w_c1a3;
    x[state::omega_b3c4] = w_b3c4;
    x[state::omega_a4] = w_a4;
    x[state::omega_c3b4] = w_c3b4;
    x[state::p_FC1] = FC1_CORNERS[0].1;
    x[state::p_FC2] = P_FULL;
    x[state::p_FC4] = P_FULL;
    x
}

/// A typical magnitude of every state (by its unit): finite-difference steps
/// are taken relative to max(|x_j|, typical_j), not to x_j alone (which is
/// often 0).
pub fn typical_scales() -> [f64; N] {
    let mut s = [0.0; N];
    for (j, sj) in s.iter_mut().enumerate() {
        let name = nine_speed::STATE_NAMES[j];
        *sj = if name.starts_with("omega_") {
            100.0
        } else if name.starts_with("theta_") {
            1e-3
        } else if name.starts_with("z_") {
            1e-5
        } else if name.starts_with("p_") {
            1e6
        } else if name.starts_with("phi_") {
            0.1
        } else {
            // v_vehicle
            20.0
        };
    }
    s
}

/// A finite-difference Jacobian in place of the generated one: `rhs`,
/// `dfdt` and `next_breakpoint` are the wrapped system's, `jacobian` is
/// forward differences of its `rhs` (N + 1 evaluations of f, the step
/// δ_j = √ε·max(|x_j|, typical_j)) or central differences (2N evaluations,
/// δ_j = ε^(1/3)·max(|x_j|, typical_j)).
pub struct FdJacobian<S> {
    /// The wrapped system.
    pub inner: S,
    /// Typical magnitude of each state.
    pub scale: [f64; N],
    /// Central instead of forward differences.
    pub central: bool,
}

impl<S: System<N>> FdJacobian<S> {
    /// Forward differences of `inner`.
    pub fn forward(inner: S) -> Self {
        FdJacobian {
            inner,
            scale: typical_scales(),
            central: false,
        }
    }

    /// Central differences of `inner`.
    pub fn central(inner: S) -> Self {
        FdJacobian {
            inner,
            scale: typical_scales(),
            central: true,
        }
    }
}

impl<S: System<N>> System<N> for FdJacobian<S> {
    fn rhs(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        self.inner.rhs(t, x, dx);
    }

    fn jacobian(&self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) {
        let mut xp = *x;
        let mut fp = [0.0; N];
        if self.central {
            let mut fm = [0.0; N];
            let rel = f64::EPSILON.cbrt();
            for j in 0..N {
                let d = rel * x[j].abs().max(self.scale[j]);
                xp[j] = x[j] + d;
                self.inner.rhs(t, &xp, &mut fp);
                xp[j] = x[j] - d;
                self.inner.rhs(t, &xp, &mut fm);
                xp[j] = x[j];
                let inv = 1.0 / (2.0 * d);
                for i in 0..N {
                    jac[i][j] = (fp[i] - fm[i]) * inv;
                }
            }
        } else {
            let mut f0 = [0.0; N];
            self.inner.rhs(t, x, &mut f0);
            let rel = f64::EPSILON.sqrt();
            for j in 0..N {
                let xj = x[j];
                // The step as actually represented in floating point.
                let d = (xj + rel * xj.abs().max(self.scale[j])) - xj;
                xp[j] = xj + d;
                self.inner.rhs(t, &xp, &mut fp);
                xp[j] = xj;
                let inv = 1.0 / d;
                for i in 0..N {
                    jac[i][j] = (fp[i] - f0[i]) * inv;
                }
            }
        }
    }

    fn dfdt(&self, t: f64, x: &[f64; N], ft: &mut [f64; N]) {
        self.inner.dfdt(t, x, ft);
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.inner.next_breakpoint(t)
    }
}

/// Call counters shared between a [`Counting`] wrapper and its owner.
#[derive(Debug, Default)]
pub struct CallCounts {
    /// Calls of `rhs`.
    pub rhs: Cell<u64>,
    /// Calls of `jacobian`.
    pub jacobian: Cell<u64>,
    /// Calls of `dfdt`.
    pub dfdt: Cell<u64>,
}

/// Counts the calls an integrator makes into the wrapped system (owning it,
/// so that the wrapper is `'static` when the system is, as diffsol needs).
pub struct Counting<S> {
    /// The wrapped system.
    pub inner: S,
    /// The counters.
    pub counts: Rc<CallCounts>,
}

impl<S> Counting<S> {
    /// Wraps `inner`; the counters are shared with the caller.
    pub fn new(inner: S, counts: Rc<CallCounts>) -> Self {
        Counting { inner, counts }
    }
}

fn bump(c: &Cell<u64>) {
    c.set(c.get() + 1);
}

impl<S: System<N>> System<N> for Counting<S> {
    fn rhs(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        bump(&self.counts.rhs);
        self.inner.rhs(t, x, dx);
    }

    fn jacobian(&self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) {
        bump(&self.counts.jacobian);
        self.inner.jacobian(t, x, jac);
    }

    fn dfdt(&self, t: f64, x: &[f64; N], ft: &mut [f64; N]) {
        bump(&self.counts.dfdt);
        self.inner.dfdt(t, x, ft);
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.inner.next_breakpoint(t)
    }
}

/// Writes the Rosenbrock iteration matrix 1/(hγ)·I − J into `a`, as the
/// runtime forms it (any dimension D: the scale benchmark runs every model).
pub fn form_iteration_matrix<const D: usize>(
    jac: &[[f64; D]; D],
    h: f64,
    gamma: f64,
    a: &mut [[f64; D]; D],
) {
    let fac = 1.0 / (h * gamma);
    for i in 0..D {
        for j in 0..D {
            a[i][j] = -jac[i][j];
        }
        a[i][i] += fac;
    }
}

/// The Rosenbrock iteration matrix 1/(hγ)·I − J.
pub fn iteration_matrix<const D: usize>(jac: &[[f64; D]; D], h: f64, gamma: f64) -> [[f64; D]; D] {
    let mut a = [[0.0; D]; D];
    form_iteration_matrix(jac, h, gamma, &mut a);
    a
}

/// A straightforward dense LU with partial pivoting on `[[f64; D]; D]`
/// (row swaps, row-major elimination, zero multipliers skipped): the same
/// algorithm as the runtime's private `linalg::lu_factor`, copied here so
/// that its cost can be timed from outside.
pub fn lu_factor<const D: usize>(a: &mut [[f64; D]; D], piv: &mut [usize; D]) -> Result<(), usize> {
    for k in 0..D {
        let mut p = k;
        let mut big = a[k][k].abs();
        for i in k + 1..D {
            let v = a[i][k].abs();
            if v > big {
                big = v;
                p = i;
            }
        }
        piv[k] = p;
        if !(big > 0.0 && big.is_finite()) {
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
                for j in k + 1..D {
                    row[j] -= l * row_k[j];
                }
            }
        }
    }
    Ok(())
}

/// Solves with the factors of [`lu_factor`], in place.
pub fn lu_solve<const D: usize>(lu: &[[f64; D]; D], piv: &[usize; D], b: &mut [f64; D]) {
    for k in 0..D {
        let p = piv[k];
        if p != k {
            b.swap(k, p);
        }
    }
    for i in 1..D {
        let row = &lu[i];
        let mut s = b[i];
        for j in 0..i {
            s -= row[j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..D).rev() {
        let row = &lu[i];
        let mut s = b[i];
        for j in i + 1..D {
            s -= row[j] * b[j];
        }
        b[i] = s / row[i];
    }
}

/// A sparse LU without pivoting (static diagonal pivots) in a fixed order,
/// precomputed once from a sparsity pattern: the operations a generated,
/// straight-line factorisation of that pattern would execute, kept as a tape
/// that [`SparseLu::factor`] interprets. The tape's length is the floor of a
/// sparse factorisation of the pattern; interpreting it is slower than
/// generated code would be, so its time is an upper bound of what generated
/// code would cost.
pub struct SparseLu {
    /// Elimination order: `perm[k]` is the state eliminated k-th.
    pub perm: [usize; N],
    /// Per pivot step k: the multipliers (row i, stored at (i, k)).
    pub pivots: Vec<PivotOps>,
    /// Per row i: the columns j < i of L's non-zeros.
    pub lower: Vec<Vec<usize>>,
    /// Structural non-zeros of L + U (fill-in included).
    pub nnz_lu: usize,
}

/// The work of one pivot step of [`SparseLu`] (indices in the permuted
/// order).
pub struct PivotOps {
    /// The pivot column / row k.
    pub k: usize,
    /// Rows i > k with a_ik ≠ 0.
    pub rows: Vec<usize>,
    /// Columns j > k with a_kj ≠ 0.
    pub cols: Vec<usize>,
}

impl SparseLu {
    /// The symbolic factorisation of `pattern` (plus the diagonal) in the
    /// order given by a greedy minimum-degree (Markowitz) choice, or the
    /// natural order.
    pub fn new(pattern: &[(usize, usize)], min_degree: bool) -> Self {
        let mut s = [[false; N]; N];
        for &(i, j) in pattern {
            s[i][j] = true;
        }
        for (i, row) in s.iter_mut().enumerate() {
            row[i] = true;
        }
        let mut perm = [0usize; N];
        let mut done = [false; N];
        let mut work = s;
        for step in 0..N {
            let pick = if min_degree {
                // Markowitz count (r − 1)(c − 1) on the remaining submatrix.
                (0..N)
                    .filter(|&p| !done[p])
                    .min_by_key(|&p| {
                        let r = (0..N).filter(|&j| !done[j] && work[p][j]).count();
                        let c = (0..N).filter(|&i| !done[i] && work[i][p]).count();
                        (r - 1) * (c - 1)
                    })
                    .expect("a remaining pivot")
            } else {
                step
            };
            perm[step] = pick;
            done[pick] = true;
            // Fill-in of eliminating `pick`.
            let rows: Vec<usize> = (0..N).filter(|&i| !done[i] && work[i][pick]).collect();
            let cols: Vec<usize> = (0..N).filter(|&j| !done[j] && work[pick][j]).collect();
            for &i in &rows {
                for &j in &cols {
                    work[i][j] = true;
                }
            }
        }
        // Permuted pattern with fill, and per-pivot operation lists.
        let mut inv = [0usize; N];
        for (k, &p) in perm.iter().enumerate() {
            inv[p] = k;
        }
        let mut sp = [[false; N]; N];
        for i in 0..N {
            for j in 0..N {
                sp[inv[i]][inv[j]] = work[i][j];
            }
        }
        let nnz_lu = sp.iter().flatten().filter(|&&b| b).count();
        let pivots = (0..N)
            .map(|k| PivotOps {
                k,
                rows: (k + 1..N).filter(|&i| sp[i][k]).collect(),
                cols: (k + 1..N).filter(|&j| sp[k][j]).collect(),
            })
            .collect();
        let lower = (0..N)
            .map(|i| (0..i).filter(|&j| sp[i][j]).collect())
            .collect();
        SparseLu {
            perm,
            pivots,
            lower,
            nnz_lu,
        }
    }

    /// Multiply-adds of the factorisation (divisions not counted).
    pub fn multiply_adds(&self) -> usize {
        self.pivots
            .iter()
            .map(|p| p.rows.len() * p.cols.len())
            .sum()
    }

    /// Copies `a` into the permuted order used by [`SparseLu::factor`].
    pub fn permute(&self, a: &[[f64; N]; N]) -> [[f64; N]; N] {
        let mut out = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                out[i][j] = a[self.perm[i]][self.perm[j]];
            }
        }
        out
    }

    /// Factors a permuted matrix in place (no pivoting); Err(k) on a zero
    /// pivot.
    pub fn factor(&self, a: &mut [[f64; N]; N]) -> Result<(), usize> {
        for p in &self.pivots {
            let k = p.k;
            let d = a[k][k];
            if d == 0.0 || !d.is_finite() {
                return Err(k);
            }
            let inv = 1.0 / d;
            for &i in &p.rows {
                let l = a[i][k] * inv;
                a[i][k] = l;
                for &j in &p.cols {
                    a[i][j] -= l * a[k][j];
                }
            }
        }
        Ok(())
    }
}

impl SparseLu {
    /// Solves A·x = b in place with the factors of [`SparseLu::factor`]
    /// (`b` and the result in the original order).
    pub fn solve(&self, lu: &[[f64; N]; N], b: &mut [f64; N]) {
        let mut y = [0.0; N];
        for k in 0..N {
            y[k] = b[self.perm[k]];
        }
        for i in 1..N {
            let mut s = y[i];
            for &j in &self.lower[i] {
                s -= lu[i][j] * y[j];
            }
            y[i] = s;
        }
        for i in (0..N).rev() {
            let mut s = y[i];
            for &j in &self.pivots[i].cols {
                s -= lu[i][j] * y[j];
            }
            y[i] = s / lu[i][i];
        }
        for k in 0..N {
            b[self.perm[k]] = y[k];
        }
    }
}

/// Multiply-adds of a dense LU of order N without zero skipping:
/// Σ_k (N − 1 − k)² = (N − 1)N(2N − 1)/6.
pub const fn dense_lu_multiply_adds() -> usize {
    (N - 1) * N * (2 * N - 1) / 6
}
