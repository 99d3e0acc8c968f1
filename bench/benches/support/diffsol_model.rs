//! The generated nine-speed model as a diffsol problem: diffsol's
//! `OdeEquations` implemented directly (not through its closure builder), so
//! that its BDF and SDIRK solvers call the generated `rhs` once per f
//! evaluation and the generated `jacobian` once per Jacobian matrix (the
//! closure builder would assemble the matrix from N Jacobian-vector
//! products).
#![allow(clippy::needless_range_loop)]

use diffsol::{
    ConstantOp, Matrix, NalgebraContext, NalgebraMat, NalgebraVec, NonLinearOp,
    NonLinearOpJacobian, OdeEquations, OdeEquationsRef, Op, ParameterisedOp, UnitCallable, Vector,
    VectorCommon,
};
use orrery::models::nine_speed::N;
use orrery::runtime::System;

type Mat = NalgebraMat<f64>;
type Vec64 = NalgebraVec<f64>;

/// A [`System`] and its initial state as diffsol equations (one batch, no
/// parameters, no mass matrix). diffsol's `for<'a> OdeEquationsRef<'a>`
/// bound makes the system `'static`.
pub struct DiffsolModel<S> {
    /// The system.
    pub sys: S,
    /// Initial state.
    pub y0: [f64; N],
    p: Vec64,
    ctx: NalgebraContext,
}

impl<S: System<N> + 'static> DiffsolModel<S> {
    /// Wraps `sys` with initial state `y0`.
    pub fn new(sys: S, y0: [f64; N]) -> Self {
        let ctx = NalgebraContext::default();
        DiffsolModel {
            sys,
            y0,
            p: Vec64::zeros(0, ctx),
            ctx,
        }
    }
}

fn state(v: &Vec64) -> &[f64; N] {
    v.inner()
        .as_slice()
        .try_into()
        .expect("a state vector of length N")
}

fn state_mut(v: &mut Vec64) -> &mut [f64; N] {
    v.inner_mut()
        .as_mut_slice()
        .try_into()
        .expect("a state vector of length N")
}

/// The right-hand side operator.
pub struct Rhs<'a, S> {
    eqn: &'a DiffsolModel<S>,
}

/// The initial-state operator.
pub struct Init<'a, S> {
    eqn: &'a DiffsolModel<S>,
}

macro_rules! op {
    ($($name:ident)*) => {$(
        impl<S: System<N> + 'static> Op for $name<'_, S> {
            type T = f64;
            type V = Vec64;
            type M = Mat;
            type C = NalgebraContext;
            fn context(&self) -> &NalgebraContext {
                &self.eqn.ctx
            }
            fn nstates(&self) -> usize {
                N
            }
            fn nout(&self) -> usize {
                N
            }
            fn nparams(&self) -> usize {
                0
            }
        }
    )*};
}
op!(Rhs Init);

impl<S: System<N> + 'static> NonLinearOp for Rhs<'_, S> {
    fn call_inplace(&self, x: &Vec64, t: f64, y: &mut Vec64) {
        self.eqn.sys.rhs(t, state(x), state_mut(y));
    }
}

impl<S: System<N> + 'static> NonLinearOpJacobian for Rhs<'_, S> {
    fn jac_mul_inplace(&self, x: &Vec64, t: f64, v: &Vec64, y: &mut Vec64) {
        let mut jac = [[0.0; N]; N];
        self.eqn.sys.jacobian(t, state(x), &mut jac);
        let v = state(v);
        let y = state_mut(y);
        for i in 0..N {
            y[i] = (0..N).map(|j| jac[i][j] * v[j]).sum();
        }
    }

    fn jacobian_inplace(&self, x: &Vec64, t: f64, y: &mut Mat) {
        let mut jac = [[0.0; N]; N];
        self.eqn.sys.jacobian(t, state(x), &mut jac);
        let m = y.inner_mut();
        for j in 0..N {
            for i in 0..N {
                m[(i, j)] = jac[i][j];
            }
        }
    }
}

impl<S: System<N> + 'static> ConstantOp for Init<'_, S> {
    fn call_inplace(&self, _t: f64, y: &mut Vec64) {
        *state_mut(y) = self.eqn.y0;
    }
}

impl<S: System<N> + 'static> Op for DiffsolModel<S> {
    type T = f64;
    type V = Vec64;
    type M = Mat;
    type C = NalgebraContext;
    fn context(&self) -> &NalgebraContext {
        &self.ctx
    }
    fn nstates(&self) -> usize {
        N
    }
    fn nout(&self) -> usize {
        N
    }
    fn nparams(&self) -> usize {
        0
    }
}

impl<'a, S: System<N> + 'static> OdeEquationsRef<'a> for DiffsolModel<S> {
    type Mass = ParameterisedOp<'a, UnitCallable<Mat>>;
    type Rhs = Rhs<'a, S>;
    type Root = ParameterisedOp<'a, UnitCallable<Mat>>;
    type Init = Init<'a, S>;
    type Out = ParameterisedOp<'a, UnitCallable<Mat>>;
    type Reset = ParameterisedOp<'a, UnitCallable<Mat>>;
}

impl<S: System<N> + 'static> OdeEquations for DiffsolModel<S> {
    fn rhs(&self) -> Rhs<'_, S> {
        Rhs { eqn: self }
    }
    fn mass(&self) -> Option<<Self as OdeEquationsRef<'_>>::Mass> {
        None
    }
    fn init(&self) -> Init<'_, S> {
        Init { eqn: self }
    }
    fn set_params(&mut self, p: &Vec64) {
        self.p.copy_from(p);
    }
    fn get_params(&self, p: &mut Vec64) {
        p.copy_from(&self.p);
    }
}
