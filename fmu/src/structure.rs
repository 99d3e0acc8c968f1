//! The FMI view of a compiled model: which value reference is which
//! quantity, what each variable declares (causality, variability, start,
//! nominal, tunability), and the symbolic sparsity of the derivatives and
//! outputs over the states and inputs.
//!
//! Both the exporter (writing `modelDescription.xml`) and the FMU binary
//! (answering `fmi2GetReal` and `fmi2GetDirectionalDerivative`) build this
//! from the same `.gear` text with the same compiler, so the value
//! references and dependencies the XML announces are the ones the binary
//! serves, by construction.

use orrery_compiler::Compiled;
use orrery_compiler::symbolic::{Expr, ExprGraph, Symbol};
use orrery_runtime::model::{ParamId, StateKind};
use std::collections::BTreeSet;

/// One FMI variable, by what it is in the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Var {
    /// State x_i.
    State(usize),
    /// Its derivative ẋ_i.
    Derivative(usize),
    /// Input u_k.
    Input(usize),
    /// Named output y_j.
    Output(usize),
    /// Parameter p_i.
    Param(usize),
}

/// Value references, in this order (also the order of the
/// `ScalarVariable`s, so the 1-based XML index is vr + 1): states,
/// derivatives, inputs, outputs, parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Number of states.
    pub n: usize,
    /// Number of inputs.
    pub m: usize,
    /// Number of named outputs.
    pub outputs: usize,
    /// Number of parameters.
    pub params: usize,
}

impl Layout {
    /// Total number of variables.
    pub fn len(&self) -> usize {
        2 * self.n + self.m + self.outputs + self.params
    }

    /// Whether the model has no variable at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The variable of value reference `vr`, if there is one.
    pub fn var(&self, vr: u32) -> Option<Var> {
        let mut i = vr as usize;
        for (len, f) in [
            (self.n, Var::State as fn(usize) -> Var),
            (self.n, Var::Derivative),
            (self.m, Var::Input),
            (self.outputs, Var::Output),
            (self.params, Var::Param),
        ] {
            if i < len {
                return Some(f(i));
            }
            i -= len;
        }
        None
    }

    /// The value reference of `v`.
    pub fn vr(&self, v: Var) -> u32 {
        let i = match v {
            Var::State(i) => i,
            Var::Derivative(i) => self.n + i,
            Var::Input(k) => 2 * self.n + k,
            Var::Output(j) => 2 * self.n + self.m + j,
            Var::Param(p) => 2 * self.n + self.m + self.outputs + p,
        };
        i as u32
    }
}

/// A column of the sensitivity matrix: a known quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Known {
    /// State x_j.
    State(usize),
    /// Input u_k.
    Input(usize),
}

/// A row of the sensitivity matrix: an unknown quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Unknown {
    /// ẋ_i.
    Derivative(usize),
    /// y_j.
    Output(usize),
}

/// The FMI structure of a compiled model (see the module docs).
#[derive(Clone, Debug)]
pub struct Structure {
    /// Value-reference layout.
    pub layout: Layout,
    /// Structural non-zeros of ∂(ẋ, y)/∂(x, u) with their symbolic
    /// derivative, rows in order ẋ_0…ẋ_{n−1}, y_0…, columns states then
    /// inputs: `ModelStructure` dependencies and the directional
    /// derivatives both come from this one list.
    pub entries: Vec<(Unknown, Known, Expr)>,
    /// The graph the entries' expressions live in (the model's, extended
    /// by the derivatives of the outputs).
    pub graph: ExprGraph,
    /// Parameters each output depends on (for `InitialUnknowns`).
    pub output_params: Vec<BTreeSet<usize>>,
    /// Parameters each derivative depends on (for `InitialUnknowns`).
    pub derivative_params: Vec<BTreeSet<usize>>,
    /// Which parameters may change after initialization.
    pub tunable: Vec<bool>,
    /// Nominal value of each state (FMPy's CVode scales its absolute
    /// tolerance by them; CS scales orrery's the same way).
    pub nominals: Vec<f64>,
    /// Whether some derivative reads an input rate du/dt (then Model
    /// Exchange, which has no input rates, would be wrong).
    pub rhs_reads_input_rates: bool,
}

/// The nominal magnitude of a state of this kind: the size it has in a
/// vehicle run (speeds hundreds of rad/s, pressures 1e6 Pa, LuGre bristles
/// μ/σ0 ≈ 4e-5 rad), so a relative tolerance times it is a sensible
/// absolute one.
pub fn nominal(kind: StateKind) -> f64 {
    match kind {
        StateKind::MemberSpeed => 100.0,
        StateKind::WheelSpeed => 10.0,
        StateKind::VehicleSpeed => 10.0,
        StateKind::GearSetTwist => 1e-3,
        StateKind::FrictionState => 1e-5,
        StateKind::Pressure => 1e6,
        StateKind::ShaftTwist => 1e-1,
        StateKind::Energy => 1e5,
        StateKind::Temperature => 10.0,
    }
}

/// The parameters that may change between steps: gains on dissipation and
/// resistance (dampers, LuGre σ1, rolling and air resistance, tire shape,
/// vehicle mass) and the pressure lags. A change makes no state
/// inconsistent: no state is scaled by them. Everything else is
/// structural and `fixed` (inertias and tooth ratios define what the
/// speed states mean; stiffnesses and σ0 define what the twist and bristle
/// states hold, so a change would jump every torque; clutch geometry,
/// final drives, wheel radii, vehicle geometry).
pub fn tunable_params(c: &Compiled) -> Vec<bool> {
    let d = c.description();
    let mut names: BTreeSet<String> = BTreeSet::new();
    let mut ids: BTreeSet<ParamId> = BTreeSet::new();
    for g in &d.gear_sets {
        ids.insert(g.damping);
    }
    for l in &d.rig_loads {
        ids.insert(l.viscous);
    }
    for s in &d.shift_elements {
        names.insert(format!("sigma1_{}", s.name));
        names.insert(format!("tau_{}", s.name));
    }
    if let Some(v) = &d.vehicle {
        ids.insert(v.mass);
        names.insert(format!("k_drag_{}", v.name));
        for s in &v.shafts {
            names.insert(format!("d_{}", s.name));
        }
        for w in &v.wheels {
            for p in ["f_roll", "B", "C", "D", "E"] {
                names.insert(format!("{p}_{}", w.name));
            }
        }
    }
    d.params
        .iter()
        .enumerate()
        .map(|(i, p)| ids.contains(&ParamId(i as u32)) || names.contains(&p.name))
        .collect()
}

impl Structure {
    /// The structure of `c` (differentiates every output once; takes
    /// milliseconds).
    pub fn new(c: &Compiled) -> Structure {
        let eq = &c.equations;
        let ex = &c.expanded;
        let n = eq.states.len();
        let m = eq.inputs.len();
        let mut g = eq.graph.clone();
        let mut entries = Vec::new();
        let rows = ex
            .rhs
            .iter()
            .enumerate()
            .map(|(i, &e)| (Unknown::Derivative(i), e))
            .chain(
                ex.locals
                    .iter()
                    .enumerate()
                    .map(|(j, &e)| (Unknown::Output(j), e)),
            )
            .collect::<Vec<_>>();
        for &(row, f) in &rows {
            let cols = (0..n)
                .map(|j| (Known::State(j), Symbol::State(j)))
                .chain((0..m).map(|k| (Known::Input(k), Symbol::Input(k))));
            for (col, s) in cols {
                if !g.depends_on(f, s) {
                    continue;
                }
                let d = g.diff(f, s);
                if !g.is_zero(d) {
                    entries.push((row, col, d));
                }
            }
        }
        let params_of = |e: Expr| -> BTreeSet<usize> {
            g.symbols(e)
                .into_iter()
                .filter_map(|s| match s {
                    Symbol::Param(p) => Some(p),
                    _ => None,
                })
                .collect()
        };
        let derivative_params = ex.rhs.iter().map(|&e| params_of(e)).collect();
        let output_params = ex.locals.iter().map(|&e| params_of(e)).collect();
        let rhs_reads_input_rates = ex
            .rhs
            .iter()
            .any(|&e| (m..2 * m).any(|k| g.depends_on(e, Symbol::Input(k))));
        Structure {
            layout: Layout {
                n,
                m,
                outputs: eq.locals.len(),
                params: eq.params.len(),
            },
            entries,
            graph: g,
            output_params,
            derivative_params,
            tunable: tunable_params(c),
            nominals: eq.states.iter().map(|s| nominal(s.kind)).collect(),
            rhs_reads_input_rates,
        }
    }

    /// The knowns `row` depends on, in column order.
    pub fn dependencies(&self, row: Unknown) -> Vec<Known> {
        self.entries
            .iter()
            .filter(|e| e.0 == row)
            .map(|e| e.1)
            .collect()
    }
}
