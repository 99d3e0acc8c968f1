//! One FMU instance as safe Rust: the FMI 2.0 state machine, the variable
//! access by value reference, Model Exchange's continuous-time interface,
//! Co-Simulation steps with orrery's Rosenbrock integrator, directional
//! derivatives from the analytic Jacobian and FMU state snapshots.
//!
//! Every method checks its call against the FMI 2.0 state machine and its
//! arguments (value references, lengths, finiteness) and answers with an
//! [`FmiError`] saying what was wrong; the C layer ([`crate::ffi`]) only
//! converts pointers to slices and hands the message to the host's logger.

use crate::structure::{Known, Structure, Unknown, Var};
use orrery_compiler::Compiled;
use orrery_compiler::interpret::InterpretedModel;
use orrery_compiler::symbolic::{Layout as TapeLayout, Tape};
use orrery_runtime::model::{InputId, ParamId};
use orrery_runtime::sparse::OwnedLuPlan;
use orrery_runtime::{DynIntegrator, DynOptions, DynSystem, LuPlan, MIN_TOLERANCE, Method, Model};
use std::cell::RefCell;
use std::fmt;

/// Model Exchange or Co-Simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The host integrates ẋ = f(t, x, u).
    ModelExchange,
    /// The FMU integrates between communication points.
    CoSimulation,
}

/// Where an instance is in the FMI 2.0 state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// After `fmi2Instantiate` (or `fmi2Reset`).
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// ME: event mode (after initialization or `fmi2EnterEventMode`).
    Event,
    /// ME: continuous-time mode.
    ContinuousTime,
    /// CS: at a communication point.
    StepComplete,
    /// After `fmi2Terminate`.
    Terminated,
    /// After an error that leaves the instance unusable (only reset or free).
    Error,
}

/// The FMI status of a failed call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// The call was wrong or failed; the instance can go on (or be reset).
    Error,
    /// The instance is unusable.
    Fatal,
}

/// A failed call: its status and a message for the host's logger.
#[derive(Clone, Debug, PartialEq)]
pub struct FmiError {
    /// fmi2Error or fmi2Fatal.
    pub status: Status,
    /// What went wrong, naming the function and the offending argument.
    pub message: String,
}

impl FmiError {
    /// An fmi2Error.
    pub fn error(message: impl Into<String>) -> Self {
        FmiError {
            status: Status::Error,
            message: message.into(),
        }
    }
}

impl fmt::Display for FmiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for FmiError {}

/// The result of an instance method.
pub type FmiResult<T> = Result<T, FmiError>;

/// The evaluator of the sensitivity entries of a [`Structure`].
#[derive(Clone, Debug)]
struct Sensitivities {
    tape: Tape,
    registers: RefCell<Vec<f64>>,
}

impl Sensitivities {
    fn new(s: &Structure, params: &[f64]) -> Self {
        let layout = TapeLayout {
            states: s.layout.n,
            inputs: 2 * s.layout.m,
            params: s.layout.params,
            locals: 0,
        };
        let roots: Vec<_> = s.entries.iter().map(|e| e.2).collect();
        let tape = s.graph.tape_in(layout, &[], &roots);
        let mut registers = tape.registers();
        registers[layout.param(0)..layout.param(params.len())].copy_from_slice(params);
        Sensitivities {
            tape,
            registers: RefCell::new(registers),
        }
    }

    fn set_param(&mut self, i: usize, value: f64) {
        let r = self.tape.layout().param(i);
        self.registers.get_mut()[r] = value;
    }

    /// Every entry's value at (t, x, u, du).
    fn eval(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], out: &mut Vec<f64>) {
        let l = self.tape.layout();
        let m = u.len();
        let mut r = self.registers.borrow_mut();
        r[..l.states].copy_from_slice(x);
        r[l.input(0)..l.input(m)].copy_from_slice(u);
        r[l.input(m)..l.input(2 * m)].copy_from_slice(du);
        r[l.time()] = t;
        self.tape.run(&mut r);
        out.clear();
        out.extend((0..self.tape.outputs()).map(|i| r[self.tape.root_register(i)]));
    }
}

/// The model driven by inputs that are linear in time over one
/// communication step: u(τ) = u₀ + u̇·(τ − t₀) (u̇ from
/// `fmi2SetRealInputDerivatives`, zero unless set).
struct Driven<'a> {
    model: &'a InterpretedModel,
    n: usize,
    t0: f64,
    u0: &'a [f64],
    du: &'a [f64],
    u: RefCell<Vec<f64>>,
    /// The sparse LU plan of the model's Jacobian pattern.
    lu_plan: &'a OwnedLuPlan,
}

impl Driven<'_> {
    fn with_u<R>(&self, t: f64, f: impl FnOnce(&[f64]) -> R) -> R {
        let mut u = self.u.borrow_mut();
        for ((u, u0), du) in u.iter_mut().zip(self.u0).zip(self.du) {
            *u = u0 + du * (t - self.t0);
        }
        f(&u)
    }
}

impl DynSystem for Driven<'_> {
    fn dim(&self) -> usize {
        self.n
    }

    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.with_u(t, |u| self.model.rhs(t, x, u, self.du, dx));
    }

    fn jacobian(&self, t: f64, x: &[f64], jac: &mut [f64]) {
        self.with_u(t, |u| self.model.jacobian(t, x, u, self.du, jac));
    }

    fn dfdt(&self, t: f64, x: &[f64], ft: &mut [f64]) {
        self.with_u(t, |u| self.model.dfdt(t, x, u, self.du, ft));
    }

    fn lu_plan(&self) -> Option<LuPlan<'_>> {
        Some(self.lu_plan.as_plan())
    }
}

/// A snapshot of everything that evolves (`fmi2GetFMUstate`).
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    phase: Phase,
    t: f64,
    x: Vec<f64>,
    u: Vec<f64>,
    du: Vec<f64>,
    params: Vec<f64>,
    h_next: Option<f64>,
}

/// One FMU instance (see the module docs).
#[derive(Debug)]
pub struct Instance {
    name: String,
    kind: Kind,
    phase: Phase,
    structure: Structure,
    model: InterpretedModel,
    /// The sparse LU plan of the model's Jacobian (for the CS steps).
    lu_plan: OwnedLuPlan,
    sens: Sensitivities,
    t: f64,
    x: Vec<f64>,
    u: Vec<f64>,
    /// CS input rates (fmi2SetRealInputDerivatives).
    du: Vec<f64>,
    /// ME has no input rates: ẋ is evaluated with du/dt = 0.
    zeros: Vec<f64>,
    tolerance: f64,
    stop_time: Option<f64>,
    /// The step size the integrator proposed at the end of the last
    /// communication step (the next one starts with it).
    h_next: Option<f64>,
    scratch: Vec<f64>,
}

fn finite(what: &str, v: f64) -> FmiResult<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(FmiError::error(format!(
            "{what}: {v} is not a finite number"
        )))
    }
}

impl Instance {
    /// A new instance of the model declared by `source` (the text of
    /// `resources/model.gear`), named `name` for messages.
    pub fn new(name: &str, kind: Kind, source: &str) -> FmiResult<Instance> {
        let compiled = orrery_compiler::compile_str(source).map_err(|d| FmiError {
            status: Status::Fatal,
            message: format!(
                "fmi2Instantiate: the model declaration does not compile:\n{}",
                d.render("resources/model.gear", source)
            ),
        })?;
        Ok(Instance::from_compiled(name, kind, &compiled))
    }

    /// A new instance of a compiled model.
    pub fn from_compiled(name: &str, kind: Kind, compiled: &Compiled) -> Instance {
        let structure = Structure::new(compiled);
        let model = compiled.model();
        let params = compiled.equations.default_params();
        let sens = Sensitivities::new(&structure, &params);
        let l = structure.layout;
        let lu_plan = OwnedLuPlan::build(l.n, model.description().jacobian_pattern);
        Instance {
            name: name.to_string(),
            kind,
            phase: Phase::Instantiated,
            model,
            lu_plan,
            sens,
            t: 0.0,
            x: vec![0.0; l.n],
            u: vec![0.0; l.m],
            du: vec![0.0; l.m],
            zeros: vec![0.0; l.m],
            tolerance: 1e-6,
            stop_time: None,
            h_next: None,
            scratch: Vec::new(),
            structure,
        }
    }

    /// The instance name given at instantiation.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Model Exchange or Co-Simulation.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// Where the instance is in the state machine.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The FMI structure (value references, sparsity).
    pub fn structure(&self) -> &Structure {
        &self.structure
    }

    /// The current time.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Marks the instance unusable (after a fatal error).
    pub fn poison(&mut self) {
        self.phase = Phase::Error;
    }

    fn expect(&self, function: &str, allowed: &[Phase]) -> FmiResult<()> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            Err(FmiError::error(format!(
                "{function}: not allowed in state {:?} of a {:?} instance (allowed in {:?})",
                self.phase, self.kind, allowed
            )))
        }
    }

    fn expect_kind(&self, function: &str, kind: Kind) -> FmiResult<()> {
        if self.kind == kind {
            Ok(())
        } else {
            Err(FmiError::error(format!(
                "{function}: only for a {kind:?} instance; this one is {:?}",
                self.kind
            )))
        }
    }

    /// Input rates the derivatives are evaluated with.
    fn rates(&self) -> &[f64] {
        match self.kind {
            Kind::ModelExchange => &self.zeros,
            Kind::CoSimulation => &self.du,
        }
    }

    /// `fmi2SetupExperiment`. The tolerance is the Co-Simulation step's
    /// rtol and atol scale, so it gets the floor scenario files get
    /// ([`MIN_TOLERANCE`]): below it round-off exceeds the error bound and
    /// the step size collapses instead of the step finishing.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> FmiResult<()> {
        const F: &str = "fmi2SetupExperiment";
        self.expect(F, &[Phase::Instantiated])?;
        finite(&format!("{F}: startTime"), start)?;
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && (MIN_TOLERANCE..1.0).contains(&tol)) {
                return Err(FmiError::error(format!(
                    "{F}: tolerance {tol} must be finite and in [{MIN_TOLERANCE:e}, 1)"
                )));
            }
        }
        if let Some(stop) = stop {
            if !(stop.is_finite() && stop >= start) {
                return Err(FmiError::error(format!(
                    "{F}: stopTime {stop} must be finite and not before startTime {start}"
                )));
            }
        }
        if let Some(tol) = tolerance {
            self.tolerance = tol;
        }
        self.t = start;
        self.stop_time = stop;
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> FmiResult<()> {
        self.expect("fmi2EnterInitializationMode", &[Phase::Instantiated])?;
        self.phase = Phase::Initialization;
        Ok(())
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> FmiResult<()> {
        self.expect("fmi2ExitInitializationMode", &[Phase::Initialization])?;
        self.phase = match self.kind {
            Kind::ModelExchange => Phase::Event,
            Kind::CoSimulation => Phase::StepComplete,
        };
        Ok(())
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> FmiResult<()> {
        self.expect(
            "fmi2Terminate",
            &[Phase::Event, Phase::ContinuousTime, Phase::StepComplete],
        )?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// `fmi2Reset`: back to the state after instantiation, with the
    /// declaration's parameters.
    pub fn reset(&mut self) {
        let l = self.structure.layout;
        let defaults: Vec<f64> = self
            .model
            .description()
            .params
            .iter()
            .map(|p| p.default)
            .collect();
        for (i, v) in defaults.into_iter().enumerate() {
            self.apply_param(i, v);
        }
        self.phase = Phase::Instantiated;
        self.t = 0.0;
        self.x = vec![0.0; l.n];
        self.u = vec![0.0; l.m];
        self.du = vec![0.0; l.m];
        self.tolerance = 1e-6;
        self.stop_time = None;
        self.h_next = None;
    }

    fn apply_param(&mut self, i: usize, value: f64) {
        self.model.set_param(ParamId(i as u32), value);
        self.sens.set_param(i, value);
    }

    fn var(&self, function: &str, vr: u32) -> FmiResult<Var> {
        self.structure.layout.var(vr).ok_or_else(|| {
            FmiError::error(format!(
                "{function}: unknown value reference {vr} (the model has {} Real variables, 0…{})",
                self.structure.layout.len(),
                self.structure.layout.len().saturating_sub(1)
            ))
        })
    }

    /// `fmi2GetReal`: the values of `vrs` into `values` (same length).
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> FmiResult<()> {
        const F: &str = "fmi2GetReal";
        self.expect(
            F,
            &[
                Phase::Instantiated,
                Phase::Initialization,
                Phase::Event,
                Phase::ContinuousTime,
                Phase::StepComplete,
                Phase::Terminated,
            ],
        )?;
        let vars = vrs
            .iter()
            .map(|&vr| self.var(F, vr))
            .collect::<FmiResult<Vec<_>>>()?;
        let need_dx = vars.iter().any(|v| matches!(v, Var::Derivative(_)));
        let need_y = vars.iter().any(|v| matches!(v, Var::Output(_)));
        let l = self.structure.layout;
        let mut dx = vec![0.0; if need_dx { l.n } else { 0 }];
        let mut y = vec![0.0; if need_y { l.outputs } else { 0 }];
        if need_dx {
            self.model
                .rhs(self.t, &self.x, &self.u, self.rates(), &mut dx);
        }
        if need_y {
            self.model
                .outputs(self.t, &self.x, &self.u, self.rates(), &mut y);
        }
        for (v, out) in vars.iter().zip(values.iter_mut()) {
            *out = match *v {
                Var::State(i) => self.x[i],
                Var::Derivative(i) => dx[i],
                Var::Input(k) => self.u[k],
                Var::Output(j) => y[j],
                Var::Param(p) => self.model.param(ParamId(p as u32)),
            };
        }
        Ok(())
    }

    /// `fmi2SetReal`. Nothing is changed unless every reference and value
    /// is acceptable: every value finite, an input within its bound (the
    /// throttle in [0, 1], a commanded pressure ≥ 0) and a parameter within
    /// its (an inertia, stiffness, area … > 0, a damping ≥ 0), as
    /// [`Bound`](orrery_runtime::model::Bound) derives them from the
    /// model's description. The message names the variable, its value and
    /// the time.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmiResult<()> {
        const F: &str = "fmi2SetReal";
        self.expect(
            F,
            &[
                Phase::Instantiated,
                Phase::Initialization,
                Phase::Event,
                Phase::ContinuousTime,
                Phase::StepComplete,
            ],
        )?;
        let before_init = matches!(self.phase, Phase::Instantiated | Phase::Initialization);
        let mut changes = Vec::with_capacity(vrs.len());
        for (&vr, &value) in vrs.iter().zip(values) {
            let v = self.var(F, vr)?;
            let name = self.var_name(v);
            finite(
                &format!("{F}: `{name}` (value reference {vr}) at t = {}", self.t),
                value,
            )?;
            let d = self.model.description();
            let bound = match v {
                Var::Input(k) => Some(d.input_bound(InputId(k as u32))),
                Var::Param(p) => Some(d.param_bound(ParamId(p as u32))),
                _ => None,
            };
            if let Some(b) = bound.filter(|b| !b.admits(value)) {
                return Err(FmiError::error(format!(
                    "{F}: `{name}` (value reference {vr}) = {value} at t = {}: must be {}",
                    self.t,
                    b.requirement()
                )));
            }
            match v {
                Var::State(_) if !before_init => {
                    return Err(FmiError::error(format!(
                        "{F}: state `{name}` can be set only before the end of initialization \
                         (afterwards use fmi2SetContinuousStates in Model Exchange)"
                    )));
                }
                Var::Derivative(_) | Var::Output(_) => {
                    return Err(FmiError::error(format!(
                        "{F}: `{name}` (value reference {vr}) is computed by the model and cannot be set"
                    )));
                }
                Var::Param(p) if !before_init && !self.structure.tunable[p] => {
                    return Err(FmiError::error(format!(
                        "{F}: parameter `{name}` is fixed (structural) and can be set only before \
                         the end of initialization"
                    )));
                }
                Var::Param(_) if self.phase == Phase::ContinuousTime => {
                    return Err(FmiError::error(format!(
                        "{F}: tunable parameter `{name}` can change in event mode, not in \
                         continuous-time mode (call fmi2EnterEventMode first)"
                    )));
                }
                _ => {}
            }
            changes.push((v, value));
        }
        for (v, value) in changes {
            match v {
                Var::State(i) => self.x[i] = value,
                Var::Input(k) => self.u[k] = value,
                Var::Param(p) => self.apply_param(p, value),
                Var::Derivative(_) | Var::Output(_) => {}
            }
        }
        Ok(())
    }

    /// The name of a variable as in `modelDescription.xml`.
    pub fn var_name(&self, v: Var) -> String {
        let d = self.model.description();
        match v {
            Var::State(i) => d.states[i].name.clone(),
            Var::Derivative(i) => format!("der({})", d.states[i].name),
            Var::Input(k) => d.inputs[k].name.clone(),
            Var::Output(j) => d.outputs[j].name.clone(),
            Var::Param(p) => d.params[p].name.clone(),
        }
    }

    /// `fmi2SetRealInputDerivatives` (CS): first derivatives of inputs for
    /// the next communication step only: that `fmi2DoStep` integrates with
    /// u(τ) = u(tc) + u̇·(τ − tc) and ends with the inputs at u(tc + h) and
    /// their rates back to 0 (held), so a host that stops sending rates
    /// gets held inputs, not an extrapolation. Setting an input's value
    /// (before or after its rate) keeps the rate.
    pub fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> FmiResult<()> {
        const F: &str = "fmi2SetRealInputDerivatives";
        self.expect_kind(F, Kind::CoSimulation)?;
        self.expect(
            F,
            &[
                Phase::Instantiated,
                Phase::Initialization,
                Phase::StepComplete,
            ],
        )?;
        let mut changes = Vec::new();
        for ((&vr, &order), &value) in vrs.iter().zip(orders).zip(values) {
            let v = self.var(F, vr)?;
            let Var::Input(k) = v else {
                return Err(FmiError::error(format!(
                    "{F}: `{}` (value reference {vr}) is not an input",
                    self.var_name(v)
                )));
            };
            if order != 1 {
                return Err(FmiError::error(format!(
                    "{F}: derivative order {order} of `{}`: only order 1 is supported \
                     (maxOutputDerivativeOrder and input interpolation are linear)",
                    self.var_name(v)
                )));
            }
            finite(&format!("{F}: `{}`", self.var_name(v)), value)?;
            changes.push((k, value));
        }
        for (k, value) in changes {
            self.du[k] = value;
        }
        Ok(())
    }

    // ----- Model Exchange -------------------------------------------------

    /// `fmi2EnterEventMode`.
    pub fn enter_event_mode(&mut self) -> FmiResult<()> {
        const F: &str = "fmi2EnterEventMode";
        self.expect_kind(F, Kind::ModelExchange)?;
        self.expect(F, &[Phase::Event, Phase::ContinuousTime])?;
        self.phase = Phase::Event;
        Ok(())
    }

    /// `fmi2NewDiscreteStates`: the model has no discrete states and no
    /// time events, so one call always converges.
    pub fn new_discrete_states(&mut self) -> FmiResult<()> {
        const F: &str = "fmi2NewDiscreteStates";
        self.expect_kind(F, Kind::ModelExchange)?;
        self.expect(F, &[Phase::Event])
    }

    /// `fmi2EnterContinuousTimeMode`.
    pub fn enter_continuous_time_mode(&mut self) -> FmiResult<()> {
        const F: &str = "fmi2EnterContinuousTimeMode";
        self.expect_kind(F, Kind::ModelExchange)?;
        self.expect(F, &[Phase::Event])?;
        self.phase = Phase::ContinuousTime;
        Ok(())
    }

    /// `fmi2CompletedIntegratorStep`: never an event, never terminate.
    pub fn completed_integrator_step(&mut self) -> FmiResult<()> {
        const F: &str = "fmi2CompletedIntegratorStep";
        self.expect_kind(F, Kind::ModelExchange)?;
        self.expect(F, &[Phase::ContinuousTime])
    }

    /// `fmi2SetTime`.
    pub fn set_time(&mut self, t: f64) -> FmiResult<()> {
        const F: &str = "fmi2SetTime";
        self.expect_kind(F, Kind::ModelExchange)?;
        self.expect(F, &[Phase::Event, Phase::ContinuousTime])?;
        finite(&format!("{F}: time"), t)?;
        self.t = t;
        Ok(())
    }

    fn check_n(&self, function: &str, what: &str, len: usize) -> FmiResult<()> {
        let n = self.structure.layout.n;
        if len == n {
            Ok(())
        } else {
            Err(FmiError::error(format!(
                "{function}: {what} = {len}, but the model has {n} continuous states"
            )))
        }
    }

    /// `fmi2SetContinuousStates`.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> FmiResult<()> {
        const F: &str = "fmi2SetContinuousStates";
        self.expect_kind(F, Kind::ModelExchange)?;
        self.expect(F, &[Phase::ContinuousTime])?;
        self.check_n(F, "nx", x.len())?;
        for (i, &v) in x.iter().enumerate() {
            let name = self.var_name(Var::State(i));
            finite(&format!("{F}: state `{name}`"), v)?;
        }
        self.x.copy_from_slice(x);
        Ok(())
    }

    /// `fmi2GetContinuousStates`.
    pub fn get_continuous_states(&self, x: &mut [f64]) -> FmiResult<()> {
        const F: &str = "fmi2GetContinuousStates";
        self.expect_kind(F, Kind::ModelExchange)?;
        self.expect(
            F,
            &[
                Phase::Initialization,
                Phase::Event,
                Phase::ContinuousTime,
                Phase::Terminated,
            ],
        )?;
        self.check_n(F, "nx", x.len())?;
        x.copy_from_slice(&self.x);
        Ok(())
    }

    /// `fmi2GetDerivatives`.
    pub fn get_derivatives(&self, dx: &mut [f64]) -> FmiResult<()> {
        const F: &str = "fmi2GetDerivatives";
        self.expect_kind(F, Kind::ModelExchange)?;
        self.expect(
            F,
            &[
                Phase::Initialization,
                Phase::Event,
                Phase::ContinuousTime,
                Phase::Terminated,
            ],
        )?;
        self.check_n(F, "nx", dx.len())?;
        self.model.rhs(self.t, &self.x, &self.u, &self.zeros, dx);
        if let Some(i) = dx.iter().position(|v| !v.is_finite()) {
            return Err(FmiError::error(format!(
                "{F}: the derivative of `{}` is {} at t = {}",
                self.var_name(Var::State(i)),
                dx[i],
                self.t
            )));
        }
        Ok(())
    }

    /// `fmi2GetNominalsOfContinuousStates`.
    pub fn get_nominals(&self, out: &mut [f64]) -> FmiResult<()> {
        const F: &str = "fmi2GetNominalsOfContinuousStates";
        self.expect_kind(F, Kind::ModelExchange)?;
        self.expect(
            F,
            &[
                Phase::Instantiated,
                Phase::Initialization,
                Phase::Event,
                Phase::ContinuousTime,
                Phase::Terminated,
            ],
        )?;
        self.check_n(F, "nx", out.len())?;
        out.copy_from_slice(&self.structure.nominals);
        Ok(())
    }

    /// `fmi2GetEventIndicators`: the model has none (nz = 0).
    pub fn get_event_indicators(&self, len: usize) -> FmiResult<()> {
        const F: &str = "fmi2GetEventIndicators";
        self.expect_kind(F, Kind::ModelExchange)?;
        if len != 0 {
            return Err(FmiError::error(format!(
                "{F}: ni = {len}, but the model has no event indicators"
            )));
        }
        Ok(())
    }

    // ----- Directional derivatives -----------------------------------------

    /// `fmi2GetDirectionalDerivative`: Δunknowns = ∂(unknowns)/∂(knowns) ·
    /// Δknowns, from the analytic derivatives of the compiler (unknowns:
    /// state derivatives and outputs; knowns: states and inputs).
    pub fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> FmiResult<()> {
        const F: &str = "fmi2GetDirectionalDerivative";
        self.expect(
            F,
            &[
                Phase::Initialization,
                Phase::Event,
                Phase::ContinuousTime,
                Phase::StepComplete,
                Phase::Terminated,
            ],
        )?;
        let l = self.structure.layout;
        let mut seed_x = vec![0.0; l.n];
        let mut seed_u = vec![0.0; l.m];
        for (&vr, &dv) in knowns.iter().zip(dv_known) {
            let v = self.var(F, vr)?;
            finite(&format!("{F}: seed of `{}`", self.var_name(v)), dv)?;
            match v {
                Var::State(j) => seed_x[j] += dv,
                Var::Input(k) => seed_u[k] += dv,
                _ => {
                    return Err(FmiError::error(format!(
                        "{F}: known `{}` (value reference {vr}) is neither a state nor an input",
                        self.var_name(v)
                    )));
                }
            }
        }
        let rows = unknowns
            .iter()
            .map(|&vr| {
                let v = self.var(F, vr)?;
                match v {
                    Var::Derivative(i) => Ok(Unknown::Derivative(i)),
                    Var::Output(j) => Ok(Unknown::Output(j)),
                    _ => Err(FmiError::error(format!(
                        "{F}: unknown `{}` (value reference {vr}) is neither a state derivative \
                         nor an output",
                        self.var_name(v)
                    ))),
                }
            })
            .collect::<FmiResult<Vec<_>>>()?;
        let mut values = std::mem::take(&mut self.scratch);
        let du = self.rates().to_vec();
        self.sens.eval(self.t, &self.x, &self.u, &du, &mut values);
        let mut dx = vec![0.0; l.n];
        let mut dy = vec![0.0; l.outputs];
        for (&(row, col, _), &d) in self.structure.entries.iter().zip(&values) {
            let s = match col {
                Known::State(j) => seed_x[j],
                Known::Input(k) => seed_u[k],
            };
            if s != 0.0 {
                match row {
                    Unknown::Derivative(i) => dx[i] += d * s,
                    Unknown::Output(j) => dy[j] += d * s,
                }
            }
        }
        self.scratch = values;
        for (row, out) in rows.iter().zip(dv_unknown.iter_mut()) {
            *out = match *row {
                Unknown::Derivative(i) => dx[i],
                Unknown::Output(j) => dy[j],
            };
        }
        Ok(())
    }

    // ----- Co-Simulation ----------------------------------------------------

    /// `fmi2DoStep`: integrates from the current communication point
    /// `tc` (which must be the instance's time) to tc + h with Rodas4,
    /// adaptive inside the step, rtol = the experiment's tolerance and
    /// atol = rtol × each state's nominal. On failure the instance stays at
    /// tc (the host may retry with a shorter step).
    pub fn do_step(&mut self, tc: f64, h: f64) -> FmiResult<()> {
        const F: &str = "fmi2DoStep";
        self.expect_kind(F, Kind::CoSimulation)?;
        self.expect(F, &[Phase::StepComplete])?;
        finite(&format!("{F}: currentCommunicationPoint"), tc)?;
        if !(h.is_finite() && h > 0.0) {
            return Err(FmiError::error(format!(
                "{F}: communicationStepSize {h} must be finite and > 0"
            )));
        }
        let slack = 1e-9 * self.t.abs().max(h).max(1.0);
        if (tc - self.t).abs() > slack {
            return Err(FmiError::error(format!(
                "{F}: currentCommunicationPoint {tc} is not the instance's time {}",
                self.t
            )));
        }
        let rtol = self.tolerance;
        let atol: Vec<f64> = self.structure.nominals.iter().map(|n| rtol * n).collect();
        let mut opts = DynOptions::new(Method::Rodas4)
            .with_tol_per_component(vec![rtol; atol.len()], atol)
            .with_max_steps(1_000_000);
        if let Some(h0) = self.h_next {
            opts = opts.with_h0(h0.min(h));
        }
        // The inputs follow their rates over the step: each must stay
        // finite up to its end (a huge rate overflows).
        for (k, (u, du)) in self.u.iter().zip(&self.du).enumerate() {
            let end = u + du * h;
            if !end.is_finite() {
                return Err(FmiError::error(format!(
                    "{F}: input `{}` would be {end} at t = {} (value {u}, rate {du} over {h} s)",
                    self.var_name(Var::Input(k)),
                    tc + h
                )));
            }
        }
        let mut integ = DynIntegrator::new(opts)
            .map_err(|e| FmiError::error(format!("{F}: integrator options: {e}")))?;
        let sys = Driven {
            model: &self.model,
            n: self.x.len(),
            t0: tc,
            u0: &self.u,
            du: &self.du,
            u: RefCell::new(vec![0.0; self.u.len()]),
            lu_plan: &self.lu_plan,
        };
        let mut x = self.x.clone();
        let mut sys = sys;
        match integ.integrate(&mut sys, tc, &mut x, tc + h, &mut ()) {
            Ok(_) => {
                self.x = x;
                // Inputs follow their rates to the new communication point.
                for (u, du) in self.u.iter_mut().zip(self.du.iter_mut()) {
                    *u += *du * h;
                    *du = 0.0;
                }
                self.t = tc + h;
                self.h_next = integ.next_step_size();
                Ok(())
            }
            Err(e) => {
                let state = e
                    .index()
                    .filter(|&i| i < self.x.len())
                    .map(|i| format!(" (state `{}`)", self.var_name(Var::State(i))))
                    .unwrap_or_default();
                Err(FmiError::error(format!(
                    "{F}: integration from t = {tc} over {h} s failed: {e}{state}"
                )))
            }
        }
    }

    // ----- FMU state -------------------------------------------------------

    /// `fmi2GetFMUstate`.
    pub fn snapshot(&self) -> FmiResult<Snapshot> {
        self.expect(
            "fmi2GetFMUstate",
            &[
                Phase::Instantiated,
                Phase::Initialization,
                Phase::Event,
                Phase::ContinuousTime,
                Phase::StepComplete,
                Phase::Terminated,
            ],
        )?;
        Ok(Snapshot {
            phase: self.phase,
            t: self.t,
            x: self.x.clone(),
            u: self.u.clone(),
            du: self.du.clone(),
            params: (0..self.structure.layout.params)
                .map(|p| self.model.param(ParamId(p as u32)))
                .collect(),
            h_next: self.h_next,
        })
    }

    /// `fmi2SetFMUstate`.
    pub fn restore(&mut self, s: &Snapshot) -> FmiResult<()> {
        const F: &str = "fmi2SetFMUstate";
        self.expect(
            F,
            &[
                Phase::Instantiated,
                Phase::Initialization,
                Phase::Event,
                Phase::ContinuousTime,
                Phase::StepComplete,
                Phase::Terminated,
            ],
        )?;
        if s.x.len() != self.x.len()
            || s.u.len() != self.u.len()
            || s.params.len() != self.structure.layout.params
        {
            return Err(FmiError::error(format!(
                "{F}: the state was taken from an instance of another model"
            )));
        }
        self.phase = s.phase;
        self.t = s.t;
        self.x.clone_from(&s.x);
        self.u.clone_from(&s.u);
        self.du.clone_from(&s.du);
        self.h_next = s.h_next;
        for (p, &v) in s.params.iter().enumerate() {
            self.apply_param(p, v);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tolerance_below_the_round_off_floor_is_refused() {
        let mut inst = instance(Kind::CoSimulation);
        refused(
            inst.setup_experiment(Some(1e-300), 0.0, None),
            &["fmi2SetupExperiment", "tolerance", "1e-14"],
        );
        inst.setup_experiment(Some(1e-14), 0.0, None)
            .expect("the floor itself is accepted");
    }

    const SIMPSON: &str = include_str!("../../models/simpson.gear");

    fn instance(kind: Kind) -> Instance {
        Instance::new("t", kind, SIMPSON).expect("the Simpson declaration compiles")
    }

    fn vr_of(inst: &Instance, name: &str) -> u32 {
        let l = inst.structure().layout;
        (0..l.len() as u32)
            .find(|&vr| inst.var_name(l.var(vr).unwrap()) == name)
            .unwrap_or_else(|| panic!("no variable `{name}`"))
    }

    fn get(inst: &mut Instance, vr: u32) -> f64 {
        let mut v = [0.0];
        inst.get_real(&[vr], &mut v).unwrap();
        v[0]
    }

    /// Expects an fmi2Error whose message has every needle.
    fn refused(r: FmiResult<()>, needles: &[&str]) {
        let e = r.expect_err("the call is refused");
        assert_eq!(e.status, Status::Error, "{e}");
        for n in needles {
            assert!(e.message.contains(n), "`{n}` not in: {e}");
        }
    }

    #[test]
    fn inputs_outside_their_bounds_are_refused_by_name() {
        let mut inst = instance(Kind::ModelExchange);
        let thr = vr_of(&inst, "throttle");
        let p = vr_of(&inst, "p_cmd_C1");
        inst.set_real(&[thr, p], &[0.5, 2e5]).unwrap();
        refused(
            inst.set_real(&[thr], &[f64::NAN]),
            &["fmi2SetReal", "`throttle`", "not a finite", "t = 0"],
        );
        refused(
            inst.set_real(&[thr], &[1.5]),
            &["`throttle`", "= 1.5", "in [0, 1]"],
        );
        refused(
            inst.set_real(&[p], &[-1e5]),
            &["`p_cmd_C1`", "= -100000", "t = 0", ">= 0"],
        );
        // Nothing is changed by a refused call, not even its valid values.
        refused(inst.set_real(&[thr, p], &[0.25, -1.0]), &["`p_cmd_C1`"]);
        assert_eq!(get(&mut inst, thr), 0.5);
        assert_eq!(get(&mut inst, p), 2e5);
    }

    #[test]
    fn parameters_outside_their_bounds_are_refused_by_name() {
        let mut inst = instance(Kind::CoSimulation);
        let d = inst.model.description();
        let inertia = d.params[d.members[0].inertia.index()].name.clone();
        let damping = d.params[d.gear_sets[0].damping.index()].name.clone();
        let j = vr_of(&inst, &inertia);
        let c = vr_of(&inst, &damping);
        let j0 = get(&mut inst, j);
        for bad in [0.0, -0.05, f64::NAN, f64::INFINITY] {
            refused(inst.set_real(&[j], &[bad]), &[&format!("`{inertia}`")]);
        }
        refused(inst.set_real(&[j], &[0.0]), &["> 0"]);
        refused(
            inst.set_real(&[c], &[-1.0]),
            &[&format!("`{damping}`"), ">= 0"],
        );
        assert_eq!(get(&mut inst, j), j0, "unchanged");
        inst.set_real(&[j, c], &[2.0 * j0, 0.0]).unwrap();
        assert_eq!(get(&mut inst, j), 2.0 * j0);
    }

    #[test]
    fn a_step_whose_input_would_overflow_is_refused() {
        let mut inst = instance(Kind::CoSimulation);
        let p = vr_of(&inst, "p_cmd_B1");
        inst.enter_initialization_mode().unwrap();
        inst.exit_initialization_mode().unwrap();
        inst.set_real_input_derivatives(&[p], &[1], &[1e308])
            .unwrap();
        refused(
            inst.do_step(0.0, 10.0),
            &["fmi2DoStep", "`p_cmd_B1`", "inf"],
        );
        assert_eq!(
            inst.time(),
            0.0,
            "the instance stays at the communication point"
        );
    }
}
