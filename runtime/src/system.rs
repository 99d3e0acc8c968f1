//! The interface between a model and an integrator.

use crate::sparse::LuPlan;

/// A first-order ODE system x' = f(t, x) of fixed dimension `N`.
///
/// Generated models implement it; so can hand-written systems (the stiff test
/// problems are written this way). All buffers are caller-owned fixed-size
/// arrays, so nothing here allocates.
pub trait System<const N: usize> {
    /// Writes f(t, x) into `dx`.
    fn rhs(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]);

    /// Writes the Jacobian ∂f/∂x into `jac`, dense and row-major:
    /// `jac[i][j] = ∂f_i/∂x_j`. Every entry must be written (zeros included).
    fn jacobian(&self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]);

    /// Writes only the Jacobian's structural non-zeros: `values[k]` =
    /// ∂f_i/∂x_j for the k-th entry (i·N + j) of [`lu_plan`](Self::lu_plan)'s
    /// `entries` (row-major). Returns whether it did; the default does not
    /// (`false`, `values` untouched), and the integrator then calls
    /// [`jacobian`](Self::jacobian) and picks the values out of the dense
    /// matrix.
    ///
    /// Why: with a sparse plan the integrator needs only these values, and
    /// a dense Jacobian costs zeroing all N² entries to write a few (the
    /// paper's model: 841 for 120). Generated models write them directly.
    /// `values` is exactly `entries.len()` long when the integrator calls.
    fn jacobian_values(&self, t: f64, x: &[f64; N], values: &mut [f64]) -> bool {
        let _ = (t, x, values);
        false
    }

    /// Writes the explicit time derivative ∂f/∂t into `ft`.
    ///
    /// Rosenbrock methods need it for non-autonomous systems (pressure ramps);
    /// the default is an autonomous system, ∂f/∂t = 0.
    fn dfdt(&self, t: f64, x: &[f64; N], ft: &mut [f64; N]) {
        let _ = (t, x);
        *ft = [0.0; N];
    }

    /// f(t, x) into `dx`, the Jacobian's values (as
    /// [`jacobian_values`](Self::jacobian_values)) into `values` and ∂f/∂t
    /// into `ft`, in one evaluation; returns whether it did. The default
    /// does not (`false`, nothing written), and the integrator calls the
    /// three functions instead.
    ///
    /// Why: a Rosenbrock step needs all three at the same point, and they
    /// share most of their subexpressions (the friction laws, the clamp
    /// forces); generated models compute them once for all three. The
    /// results must be those of the separate functions, bit for bit.
    fn rhs_jacobian_dfdt(
        &self,
        t: f64,
        x: &[f64; N],
        dx: &mut [f64; N],
        values: &mut [f64],
        ft: &mut [f64; N],
    ) -> bool {
        let _ = (t, x, dx, values, ft);
        false
    }

    /// Times in the future at which f has a kink (for example a corner of a
    /// piecewise-linear pressure command): the first such time strictly after
    /// `t`, if any. Integrators end a step exactly there instead of stepping
    /// across it.
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let _ = t;
        None
    }

    /// The sparse LU plan of the iteration matrix 1/(hγ)·I − J, from the
    /// Jacobian's structural pattern (see [`crate::sparse`]). With one the
    /// integrator factors along it, falling back to the dense pivoted LU
    /// when the static pivots give an inaccurate solve; without one (the
    /// default) it always uses the dense LU. Generated models return the plan the
    /// compiler built for them.
    ///
    /// The plan must list every entry the Jacobian can make non-zero: an
    /// entry outside it is ignored by the factorization.
    fn lu_plan(&self) -> Option<LuPlan<'_>> {
        None
    }
}

/// A first-order ODE system x' = f(t, x) whose dimension is known only at
/// run time (a model interpreted from a `.gear` file, say).
///
/// The slice counterpart of [`System`], integrated by
/// `DynIntegrator` (feature `alloc`). The trait
/// itself needs no allocator: the buffers are the integrator's. Both kinds
/// of system go through the same Rosenbrock core, so a `DynSystem` and a
/// `System<N>` with the same f give bit-for-bit the same trajectory.
///
/// Every slice passed in has length [`dim`](Self::dim) (the Jacobian
/// `dim()²`).
pub trait DynSystem {
    /// The dimension n. It must not change during an integration (the
    /// integrator reports [`Error::DimensionMismatch`](crate::Error) if a
    /// control callback changes it).
    fn dim(&self) -> usize;

    /// Writes f(t, x) into `dx`.
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]);

    /// Writes the Jacobian ∂f/∂x into `jac`, dense and row-major:
    /// `jac[i * n + j] = ∂f_i/∂x_j`. Every entry must be written (zeros
    /// included).
    fn jacobian(&self, t: f64, x: &[f64], jac: &mut [f64]);

    /// Writes only the Jacobian's values at the plan's entries, if the
    /// system can (see [`System::jacobian_values`]); the default cannot and
    /// returns `false`.
    fn jacobian_values(&self, t: f64, x: &[f64], values: &mut [f64]) -> bool {
        let _ = (t, x, values);
        false
    }

    /// Writes the explicit time derivative ∂f/∂t into `ft`; the default is
    /// an autonomous system, ∂f/∂t = 0.
    fn dfdt(&self, t: f64, x: &[f64], ft: &mut [f64]) {
        let _ = (t, x);
        ft.fill(0.0);
    }

    /// f, the Jacobian's values and ∂f/∂t in one evaluation, if the system
    /// can (see [`System::rhs_jacobian_dfdt`]); the default cannot and
    /// returns `false`.
    fn rhs_jacobian_dfdt(
        &self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        values: &mut [f64],
        ft: &mut [f64],
    ) -> bool {
        let _ = (t, x, dx, values, ft);
        false
    }

    /// The first time strictly after `t` at which f has a kink, if any
    /// (see [`System::next_breakpoint`]).
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let _ = t;
        None
    }

    /// The sparse LU plan of the iteration matrix, if any (see
    /// [`System::lu_plan`]).
    fn lu_plan(&self) -> Option<LuPlan<'_>> {
        None
    }
}

/// `M` input signals u(t) of a model, with their time derivatives.
///
/// Generated models are generic over their inputs, so a test can pass
/// constants, a scenario a set of piecewise-linear profiles, and a controller
/// anything that it updates between control periods.
pub trait InputSignals<const M: usize> {
    /// Writes u(t) into `u` and du/dt (right derivative at a kink) into `du_dt`.
    fn eval(&self, t: f64, u: &mut [f64; M], du_dt: &mut [f64; M]);

    /// The first kink of any signal strictly after `t`, if any.
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let _ = t;
        None
    }
}

/// Constant inputs: u(t) = the array, du/dt = 0.
impl<const M: usize> InputSignals<M> for [f64; M] {
    fn eval(&self, _t: f64, u: &mut [f64; M], du_dt: &mut [f64; M]) {
        *u = *self;
        *du_dt = [0.0; M];
    }
}
