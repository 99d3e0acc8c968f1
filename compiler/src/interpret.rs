//! The interpreted model: a compiled declaration evaluated without
//! generating Rust, for `.gear` files the command line reads at run time.
//!
//! [`InterpretedModel`] implements [`orrery_runtime::Model`] over the same
//! DAG the generated code is emitted from, with one flat [`Tape`] per
//! function: the right-hand side and the outputs over the named locals (as
//! the generated `rhs` and `outputs` compute them), the Jacobian and ∂f/∂t
//! over the expanded equations (as the generated `jacobian` and `dfdt`).
//! Each tape performs the generated code's operations in the generated
//! code's order with the same [`orrery_runtime::math`] functions, so the two
//! models agree to the last bit or nearly (tested to 1e-12).
//!
//! Its description is the one the generated `DESCRIPTION` is written from
//! ([`crate::describe`]), with `String` text.
//!
//! Evaluation does not allocate: each tape has its register file (constants
//! and parameters in place, and the values of the parameters alone — the
//! tape's prelude, recomputed by `set_param`) in a `RefCell`, so the
//! trait's `&self` methods copy x, u, du/dt and t in and run the rest. The model is therefore `Send` but not
//! `Sync`; clone it for each thread.

use crate::Compiled;
use crate::describe::OwnedDescription;
use crate::symbolic::{Expr, Layout, Tape};
use orrery_runtime::Model;
use orrery_runtime::model::{Description, ParamId};
use std::cell::RefCell;

/// One function: its tape and its register file.
#[derive(Clone, Debug)]
struct Function {
    tape: Tape,
    registers: RefCell<Vec<f64>>,
}

impl Function {
    fn new(tape: Tape, params: &[f64]) -> Self {
        let mut registers = tape.registers();
        let l = tape.layout();
        registers[l.param(0)..l.param(params.len())].copy_from_slice(params);
        tape.run_prelude(&mut registers);
        Function {
            tape,
            registers: RefCell::new(registers),
        }
    }

    /// Sets parameter `i` and recomputes what depends on the parameters
    /// alone (the tape's prelude: reciprocals, `k + 1`, …), which the
    /// register file keeps across calls.
    fn set_param(&mut self, i: usize, value: f64) {
        let r = self.tape.layout().param(i);
        let registers = self.registers.get_mut();
        registers[r] = value;
        self.tape.run_prelude(registers);
    }

    /// Runs the tape at (t, x, u, du) and hands the registers to `read`.
    fn eval<R>(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        du: &[f64],
        read: impl FnOnce(&Tape, &[f64]) -> R,
    ) -> R {
        let l = self.tape.layout();
        let m = l.inputs / 2;
        check_len("x", x.len(), l.states);
        check_len("u", u.len(), m);
        check_len("du", du.len(), m);
        let mut r = self.registers.borrow_mut();
        r[..l.states].copy_from_slice(x);
        r[l.input(0)..l.input(m)].copy_from_slice(u);
        r[l.input(m)..l.input(2 * m)].copy_from_slice(du);
        r[l.time()] = t;
        self.tape.run_varying(&mut r);
        read(&self.tape, &r)
    }
}

/// The slice-length contract of [`Model`]: another length is a programming
/// error of the caller, reported as such.
fn check_len(what: &str, got: usize, want: usize) {
    assert!(
        got == want,
        "`{what}` has length {got} where the model needs {want}"
    );
}

/// A compiled declaration as a run-time [`Model`] (see the module docs).
/// Built by [`Compiled::model`]; owns everything (no lifetime), `Clone` and
/// `Send`.
#[derive(Clone, Debug)]
pub struct InterpretedModel {
    description: OwnedDescription,
    params: Vec<f64>,
    /// (row, column) of each Jacobian root, row-major.
    pattern: Vec<(usize, usize)>,
    rhs: Function,
    jacobian: Function,
    /// One tape per row of the Jacobian (its pattern entries only) and the
    /// columns of those entries, for [`Model::jacobian_row`]. Built with the
    /// others, so evaluation still never allocates.
    rows: Vec<(Vec<usize>, Function)>,
    dfdt: Function,
    outputs: Function,
}

impl InterpretedModel {
    /// The interpreted model of `c`, with the declaration's parameters.
    pub fn new(c: &Compiled) -> Self {
        let eq = &c.equations;
        let ex = &c.expanded;
        let g = &eq.graph;
        let n = eq.states.len();
        let layout = Layout {
            states: n,
            inputs: 2 * eq.inputs.len(),
            params: eq.params.len(),
            locals: 0,
        };
        let params = eq.default_params();
        let locals: Vec<Expr> = eq.locals.iter().map(|l| l.expr).collect();
        let jac_roots: Vec<Expr> = ex.jacobian.iter().map(|&(_, _, e)| e).collect();
        let function = |tape: Tape| Function::new(tape, &params);
        // The pattern is row-major, so each row's entries are contiguous.
        let rows = (0..n)
            .map(|i| {
                let entries: Vec<_> = ex.jacobian.iter().filter(|e| e.0 == i).collect();
                let cols = entries.iter().map(|e| e.1).collect();
                let roots: Vec<Expr> = entries.iter().map(|e| e.2).collect();
                (cols, function(g.tape_in(layout, &[], &roots)))
            })
            .collect();
        InterpretedModel {
            rows,
            description: c.description(),
            pattern: ex.jacobian.iter().map(|&(i, j, _)| (i, j)).collect(),
            rhs: function(g.tape_in(layout, &locals, &eq.derivatives)),
            jacobian: function(g.tape_in(layout, &[], &jac_roots)),
            dfdt: function(g.tape_in(layout, &[], &ex.dfdt)),
            // A local's definition is its value: the roots are the definitions.
            outputs: function(g.tape_in(layout, &locals, &locals)),
            params,
        }
    }

    /// The owned description.
    pub fn owned_description(&self) -> &OwnedDescription {
        &self.description
    }

    /// Number of tape instructions of (rhs, Jacobian, ∂f/∂t, outputs).
    pub fn tape_lengths(&self) -> [usize; 4] {
        [
            self.rhs.tape.len(),
            self.jacobian.tape.len(),
            self.dfdt.tape.len(),
            self.outputs.tape.len(),
        ]
    }
}

impl Model for InterpretedModel {
    type Text = String;

    fn description(&self) -> Description<'_, String> {
        self.description.borrow()
    }

    /// NaN for an id out of range, as the generated `Params::get`.
    fn param(&self, p: ParamId) -> f64 {
        self.params.get(p.index()).copied().unwrap_or(f64::NAN)
    }

    /// An id out of range changes nothing, as the generated `Params::set`.
    fn set_param(&mut self, p: ParamId, value: f64) {
        let i = p.index();
        if i < self.params.len() {
            self.params[i] = value;
            for f in [
                &mut self.rhs,
                &mut self.jacobian,
                &mut self.dfdt,
                &mut self.outputs,
            ] {
                f.set_param(i, value);
            }
            for (_, f) in &mut self.rows {
                f.set_param(i, value);
            }
        }
    }

    fn rhs(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], dx: &mut [f64]) {
        check_len("dx", dx.len(), x.len());
        self.rhs.eval(t, x, u, du, |tape, r| {
            for (i, d) in dx.iter_mut().enumerate() {
                *d = r[tape.root_register(i)];
            }
        });
    }

    fn jacobian(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], jac: &mut [f64]) {
        let n = x.len();
        check_len("jac", jac.len(), n * n);
        self.jacobian.eval(t, x, u, du, |tape, r| {
            jac.fill(0.0);
            for (k, &(i, j)) in self.pattern.iter().enumerate() {
                jac[i * n + j] = r[tape.root_register(k)];
            }
        });
    }

    /// The row's own tape; its entries are the same DAG nodes as the whole
    /// Jacobian's, evaluated with the same decisions, so the same bits.
    fn jacobian_row(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        du: &[f64],
        i: usize,
        row: &mut [f64],
    ) -> bool {
        check_len("row", row.len(), x.len());
        let Some((cols, f)) = self.rows.get(i) else {
            return false;
        };
        f.eval(t, x, u, du, |tape, r| {
            row.fill(0.0);
            for (k, &j) in cols.iter().enumerate() {
                row[j] = r[tape.root_register(k)];
            }
        });
        true
    }

    /// The Jacobian tape's roots are the pattern's entries in order.
    fn jacobian_values(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        du: &[f64],
        values: &mut [f64],
    ) -> bool {
        check_len("values", values.len(), self.pattern.len());
        self.jacobian.eval(t, x, u, du, |tape, r| {
            for (k, v) in values.iter_mut().enumerate() {
                *v = r[tape.root_register(k)];
            }
        });
        true
    }

    fn dfdt(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], ft: &mut [f64]) {
        check_len("ft", ft.len(), x.len());
        self.dfdt.eval(t, x, u, du, |tape, r| {
            for (i, f) in ft.iter_mut().enumerate() {
                *f = r[tape.root_register(i)];
            }
        });
    }

    fn outputs(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], out: &mut [f64]) {
        check_len("out", out.len(), self.outputs.tape.outputs());
        self.outputs.eval(t, x, u, du, |tape, r| {
            for (i, o) in out.iter_mut().enumerate() {
                *o = r[tape.root_register(i)];
            }
        });
    }
}
