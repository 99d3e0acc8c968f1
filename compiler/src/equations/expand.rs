//! Expansion: the locals inlined and differentiated, giving the analytic
//! Jacobian and ∂f/∂t that code generation and the interpreter work on; and
//! lookups on the finished system.

use super::*;

/// The equations with every local inlined, differentiated: what the
/// Jacobian, ∂f/∂t and the interpreter work on.
#[derive(Debug, Clone)]
pub struct Expanded {
    /// ẋ_i in terms of states, parameters, inputs and time only.
    pub rhs: Vec<Expr>,
    /// Each local, inlined.
    pub locals: Vec<Expr>,
    /// Structural non-zeros (i, j, ∂f_i/∂x_j), row-major order.
    pub jacobian: Vec<(usize, usize, Expr)>,
    /// ∂f_i/∂t = Σ_k ∂f_i/∂u_k · du_k/dt (the inputs carry all explicit time
    /// dependence).
    pub dfdt: Vec<Expr>,
}

impl Equations {
    /// Inlines the locals and differentiates: the analytic Jacobian and ∂f/∂t.
    pub fn expand(&mut self) -> Expanded {
        let mut inlined: Vec<Expr> = Vec::with_capacity(self.locals.len());
        for local in &self.locals {
            let e = self.graph.substitute(local.expr, &mut |s| match s {
                Symbol::Local(i) => Some(inlined[i]),
                _ => None,
            });
            inlined.push(e);
        }
        let rhs: Vec<Expr> = self
            .derivatives
            .iter()
            .map(|&d| {
                self.graph.substitute(d, &mut |s| match s {
                    Symbol::Local(i) => Some(inlined[i]),
                    _ => None,
                })
            })
            .collect();
        let n = self.states.len();
        let mut jacobian = Vec::new();
        for (i, &f) in rhs.iter().enumerate() {
            for j in 0..n {
                if !self.graph.depends_on(f, Symbol::State(j)) {
                    continue;
                }
                let d = self.graph.diff(f, Symbol::State(j));
                if !self.graph.is_zero(d) {
                    jacobian.push((i, j, d));
                }
            }
        }
        let m = self.inputs.len();
        let mut dfdt = Vec::with_capacity(n);
        for &f in &rhs {
            let mut terms = Vec::new();
            for k in 0..m {
                if !self.graph.depends_on(f, Symbol::Input(k)) {
                    continue;
                }
                let d = self.graph.diff(f, Symbol::Input(k));
                let rate = self.graph.symbol(Symbol::Input(m + k));
                terms.push(self.graph.mul(d, rate));
            }
            dfdt.push(self.graph.sum(&terms));
        }
        Expanded {
            rhs,
            locals: inlined,
            jacobian,
            dfdt,
        }
    }

    /// Default parameter values, in parameter order.
    pub fn default_params(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.default).collect()
    }

    /// Index of the state called `name`.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// Index of the input called `name`.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|s| s.name == name)
    }

    /// Index of the local (named output) called `name`.
    pub fn local_index(&self, name: &str) -> Option<usize> {
        self.locals.iter().position(|s| s.name == name)
    }
}
