//! The builder the element kinds write their quantities into: states,
//! parameters, inputs and locals get their index here, in the order the
//! kinds are asked ([`crate::elements::EQUATION_ORDER`]), and the torque
//! terms each member's balance will sum.

use super::*;

pub(crate) struct Builder {
    pub(crate) g: ExprGraph,
    pub(crate) states: Vec<StateVar>,
    pub(crate) params: Vec<ParamVar>,
    pub(crate) inputs: Vec<InputVar>,
    pub(crate) locals: Vec<Local>,
    pub(crate) derivatives: Vec<Option<Expr>>,
    /// Local index of every local's symbol expression.
    pub(crate) local_of: std::collections::HashMap<Expr, usize>,
    /// Torque locals that deliver power T·ω to a member (not shift elements).
    pub(crate) powered: Vec<(usize, MemberId)>,
    /// Speed state of each member.
    pub(crate) omega: Vec<Expr>,
    /// Inertia parameter of each member.
    pub(crate) inertia: Vec<Expr>,
    /// Signed torque terms (sign, local) acting on each member, collected in
    /// the paper's order.
    pub(crate) terms: Vec<Vec<(f64, usize)>>,
    /// Indices recorded for the model description.
    pub(crate) h: Handles,
}

impl Builder {
    pub(crate) fn state(
        &mut self,
        name: String,
        display: String,
        kind: StateKind,
        unit: &'static str,
        doc: String,
    ) -> (usize, Expr) {
        let i = self.states.len();
        self.states.push(StateVar {
            name,
            display,
            kind,
            unit,
            doc,
        });
        self.derivatives.push(None);
        (i, self.g.symbol(Symbol::State(i)))
    }

    pub(crate) fn param(
        &mut self,
        name: String,
        default: f64,
        unit: &'static str,
        doc: String,
    ) -> Expr {
        let i = self.params.len();
        self.params.push(ParamVar {
            name,
            default,
            unit,
            doc,
        });
        self.g.symbol(Symbol::Param(i))
    }

    pub(crate) fn input(&mut self, name: String, unit: &'static str, doc: String) -> usize {
        let i = self.inputs.len();
        self.inputs.push(InputVar { name, unit, doc });
        i
    }

    pub(crate) fn local(
        &mut self,
        name: String,
        expr: Expr,
        unit: &'static str,
        doc: String,
        section: Section,
    ) -> Expr {
        let i = self.locals.len();
        self.locals.push(Local {
            name,
            expr,
            unit,
            doc,
            section,
            kind: default_output_kind(unit),
        });
        let e = self.g.symbol(Symbol::Local(i));
        self.local_of.insert(e, i);
        e
    }

    pub(crate) fn index_of(&self, local: Expr) -> usize {
        self.local_of[&local]
    }

    /// Index of the parameter a `Symbol::Param` expression stands for.
    pub(crate) fn param_index(&self, p: Expr) -> usize {
        match self.g.as_symbol(p) {
            Some(Symbol::Param(i)) => i,
            _ => unreachable!("param_index of a non-parameter expression"),
        }
    }

    pub(crate) fn c(&mut self, v: f64) -> Expr {
        self.g.constant(v)
    }
}
