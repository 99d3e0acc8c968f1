//! Clutches and brakes (the hydraulic shift elements): a LuGre friction link
//! fed by a booster, the paper's friction model — ż = ω_slip − σ0·|ω_slip|·z/μ_fs,
//! μ_f = σ0·z + σ1·ż, F_N = max(p·A_p − F_spr, 0), T = F_N·μ_f·R_f·n_f, the
//! pressure following its command through a first-order valve lag. Optional:
//! open-pack drag (film shear, fading above a speed) and a lumped thermal
//! model C·dT/dt = P_slip + P_drag − h·(T − T_oil) with μ(T) scaling. The same
//! equations in every clutch state: no events.
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use crate::ast::{self, ident_name};
use crate::check::{Checker, NameKind};
use crate::equations::{AuditChannel, Builder, Equations, OutputKind, Section, StateKind};
use crate::parse::{Key, ModelParser, ValueKind, kw, opt, parse_from_to, parse_name, req};
use crate::symbolic::{Expr, Symbol, Table};
use crate::topology::*;
use proc_macro2::Span;
use syn::parse::ParseStream;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// A clutch or brake's friction pack and booster (LuGre link, paper
/// eqs. (3)–(5)).
#[derive(Clone, Debug)]
pub struct Hydraulic {
    /// Index into [`Topology::frictions`].
    pub friction: usize,
    /// Friction faces n_f.
    pub plates: f64,
    /// Effective radius R_f, m.
    pub radius: f64,
    /// Piston area A_p, m².
    pub piston: f64,
    /// Return-spring force F_spr, N.
    pub spring: f64,
    /// Pressure lag time constant τ, s.
    pub valve_lag: f64,
    /// Maximum control pressure, Pa.
    pub max_pressure: f64,
    /// LuGre damping σ1, s/rad.
    pub sigma1: f64,
    /// Viscous drag while slipping, if declared.
    pub drag: Option<OpenDrag>,
    /// Lumped plate-pack temperature, if declared.
    pub thermal: Option<Thermal>,
}

/// The viscous drag of a wet clutch's oil film while it slips: the torque
/// d·ω_slip (acting like the friction torque, +T on `to`), or with a fade
/// speed ω_f, d·ω_slip / (1 + (ω_slip/ω_f)²), which peaks at ω_f and falls
/// off above it as the film breaks up. It is there in every state of the
/// element (an engaged element does not slip, so it then carries nothing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpenDrag {
    /// d, N·m·s/rad.
    pub viscous: f64,
    /// ω_f, rad/s.
    pub fade: Option<f64>,
}

/// A shift element's lumped plate-pack temperature: C·dΔT/dt = P − h·ΔT, with
/// P = T·ω_slip everything the element dissipates (friction and drag) and ΔT
/// the rise above the oil; optionally μ scaled by exp(α·ΔT).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thermal {
    /// C, J/K.
    pub capacity: f64,
    /// h, W/K.
    pub cooling: f64,
    /// T_oil, °C.
    pub oil: f64,
    /// α, 1/K (`None`: μ does not depend on temperature).
    pub mu_slope: Option<f64>,
}

/// Oil temperature of a thermal model without `oil_temperature`, °C.
pub const DEFAULT_OIL_TEMPERATURE: f64 = 80.0;

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

pub(crate) const SHIFT_KEYS: &[Key] = &[
    req("friction", ValueKind::Name),
    req("plates", ValueKind::Number),
    req("radius", ValueKind::Number),
    req("piston", ValueKind::Number),
    req("spring", ValueKind::Number),
    opt("valve_lag", ValueKind::Number),
    opt("max_pressure", ValueKind::Number),
    opt("sigma1", ValueKind::Number),
    opt("drag", ValueKind::Number),
    opt("drag_fade", ValueKind::Number),
    opt("heat_capacity", ValueKind::Number),
    opt("cooling", ValueKind::Number),
    opt("oil_temperature", ValueKind::Number),
    opt("mu_temperature", ValueKind::Number),
];

impl ModelParser {
    /// `brake NAME on MEMBER { … }` or `clutch NAME from MEMBER to MEMBER { … }`
    pub(crate) fn shift_element(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        let (name, kind, noun) = if input.peek(kw::brake) {
            input.parse::<kw::brake>()?;
            let name = parse_name(input)?;
            input.parse::<kw::on>()?;
            let on = parse_name(input)?;
            (name, ast::ShiftKind::Brake { on }, "brake")
        } else {
            input.parse::<kw::clutch>()?;
            let name = parse_name(input)?;
            let (from, to) = parse_from_to(input)?;
            (name, ast::ShiftKind::Clutch { from, to }, "clutch")
        };
        let owner = format!("{noun} `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, SHIFT_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::ShiftElement {
                docs,
                name,
                kind,
                friction: f.name("friction")?,
                plates: f.number("plates")?,
                radius: f.number("radius")?,
                piston: f.number("piston")?,
                spring: f.number("spring")?,
                valve_lag: f.number("valve_lag"),
                max_pressure: f.number("max_pressure"),
                sigma1: f.number("sigma1"),
                drag: f.number("drag"),
                drag_fade: f.number("drag_fade"),
                heat_capacity: f.number("heat_capacity"),
                cooling: f.number("cooling"),
                oil_temperature: f.number("oil_temperature"),
                mu_temperature: f.number("mu_temperature"),
                span,
            })
        })();
        self.shift_elements.extend(built);
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

/// Default first-order lag of a shift element's pressure, s.
pub const DEFAULT_VALVE_LAG: f64 = 0.02;

/// Default maximum control pressure of a shift element, Pa (20 bar).
pub const DEFAULT_MAX_PRESSURE: f64 = 20e5;

impl Checker<'_> {
    pub(crate) fn check_shift(
        &mut self,
        s: &ast::ShiftElement,
        members: &[MemberData],
        frictions: &[FrictionData],
    ) -> Option<ShiftData> {
        let name = ident_name(&s.name);
        let noun = match s.kind {
            ast::ShiftKind::Clutch { .. } => "clutch",
            ast::ShiftKind::Brake { .. } => "brake",
        };
        let ends = self.shift_ends(noun, &name, &s.kind);
        let friction = self.resolve(&s.friction, NameKind::Friction);
        let what = |key: &str| format!("{key} of {noun} `{name}`");
        let plates_ok = self.positive_integer(s.plates, what("plates"));
        let radius_ok = self.positive(s.radius, what("radius"));
        let piston_ok = self.positive(s.piston, what("piston area"));
        let spring_ok = self.non_negative(s.spring, what("spring force"));
        let valve_lag = match s.valve_lag {
            Some(v) => {
                self.positive(v, what("valve_lag"));
                v.value
            }
            None => DEFAULT_VALVE_LAG,
        };
        let max_pressure = match s.max_pressure {
            Some(p) => self.positive(p, what("max_pressure")).then_some(p.value),
            None => Some(DEFAULT_MAX_PRESSURE),
        };
        if let Some(sigma1) = s.sigma1 {
            self.non_negative(sigma1, what("sigma1"));
        }
        if let Some(d) = s.drag {
            self.non_negative(d, what("drag"));
        }
        if let Some(f) = s.drag_fade {
            self.positive(f, what("drag_fade"));
            if s.drag.is_none() {
                self.error(
                    f.span,
                    format!("{noun} `{name}` has a drag_fade but no drag"),
                );
            }
        }
        if let Some(c) = s.heat_capacity {
            self.positive(c, what("heat_capacity"));
        }
        if let Some(h) = s.cooling {
            self.non_negative(h, what("cooling"));
        }
        for (key, n) in [
            ("cooling", s.cooling),
            ("oil_temperature", s.oil_temperature),
            ("mu_temperature", s.mu_temperature),
        ] {
            if let (Some(n), None) = (n, s.heat_capacity) {
                self.error(
                    n.span,
                    format!(
                        "{noun} `{name}` has a {key} but no heat_capacity (the thermal model's)"
                    ),
                );
            }
        }
        let drag = s.drag.map(|d| crate::topology::OpenDrag {
            viscous: d.value,
            fade: s.drag_fade.map(|f| f.value),
        });
        let thermal = s.heat_capacity.map(|c| crate::topology::Thermal {
            capacity: c.value,
            cooling: s.cooling.map_or(0.0, |h| h.value),
            oil: s
                .oil_temperature
                .map_or(crate::topology::DEFAULT_OIL_TEMPERATURE, |t| t.value),
            mu_slope: s.mu_temperature.map(|a| a.value),
        });
        // Maximum clamp force; a spring stronger than the piston at full
        // pressure means the element can never engage.
        let clamp = match (max_pressure, piston_ok && spring_ok) {
            (Some(p), true) => {
                let f_max = p * s.piston.value - s.spring.value;
                if f_max <= 0.0 {
                    self.error(
                        s.spring.span,
                        format!(
                            "spring force exceeds the maximum clamp force of {noun} `{name}` ({} N ≥ max_pressure · piston = {} N)",
                            s.spring.value,
                            p * s.piston.value
                        ),
                    );
                    None
                } else {
                    Some(f_max)
                }
            }
            _ => None,
        };
        let (from, to) = ends?;
        let friction = friction?;
        let sigma1 = match s.sigma1 {
            Some(v) => v.value,
            None => {
                let j_min = match from {
                    Some(f) => members[f].inertia.min(members[to].inertia),
                    None => members[to].inertia,
                };
                match clamp {
                    Some(f_n) if plates_ok && radius_ok => {
                        let sigma0 = frictions[friction].sigma0;
                        2.0 * (sigma0 * j_min / (f_n * s.radius.value * s.plates.value)).sqrt()
                    }
                    _ => 0.0,
                }
            }
        };
        Some(ShiftData {
            name,
            from,
            to,
            actuation: Actuation::Hydraulic(Hydraulic {
                friction,
                plates: s.plates.value,
                radius: s.radius.value,
                piston: s.piston.value,
                spring: s.spring.value,
                valve_lag,
                max_pressure: max_pressure.unwrap_or(DEFAULT_MAX_PRESSURE),
                sigma1,
                drag,
                thermal,
            }),
            docs: s.docs.clone(),
            span: s.span,
        })
    }
}

// ---------------------------------------------------------------------------
// Equations: its states, parameters, locals and handles

/// A clutch's or brake's input, states, parameters and outputs.
#[derive(Clone, Copy, Debug)]
pub struct ClutchHandles {
    /// Local of the drag torque, for an element with drag.
    pub drag: Option<usize>,
    /// State of the temperature rise and local of the pack temperature, for
    /// an element with a thermal model.
    pub temperature: Option<(usize, usize)>,
    /// Parameters of the drag and its fade speed, where declared.
    pub drag_params: (Option<usize>, Option<usize>),
    /// Parameters C and h of the thermal model, where declared.
    pub thermal_params: Option<(usize, usize)>,
    /// Input index of the pressure command.
    pub command: usize,
    /// State index of the booster pressure.
    pub pressure: usize,
    /// State index of the bristle state z.
    pub bristle: usize,
    /// Local of the slip speed.
    pub slip: usize,
    /// Local of the clamp force.
    pub clamp_force: usize,
    /// Local of μ_f.
    pub friction_coefficient: usize,
    /// Local of the friction torque.
    pub torque: usize,
    /// Local of the dissipated power.
    pub power: usize,
    /// Piston-area parameter.
    pub piston: usize,
    /// Return-spring parameter.
    pub spring: usize,
    /// Friction-radius parameter.
    pub radius: usize,
    /// Friction-faces parameter.
    pub faces: usize,
    /// σ0 parameter.
    pub sigma0: usize,
}

/// One commanded pressure per clutch or brake (inputs after the throttle, in
/// topology order). Returns their indices.
pub(crate) fn pressure_commands(b: &mut Builder, topo: &Topology) -> Vec<usize> {
    topo.shift_elements
        .iter()
        .filter(|s| s.hydraulic().is_some())
        .map(|s| {
            b.input(
                format!("p_cmd_{}", s.name),
                "Pa",
                format!("commanded booster pressure of `{}`", s.name),
            )
        })
        .collect()
}

/// Booster, pressure lag and LuGre link of every clutch and brake.
pub(crate) fn equations(b: &mut Builder, topo: &Topology, pressure_inputs: &[usize]) {
    let friction_tables: Vec<_> = topo
        .frictions
        .iter()
        .map(|fr| {
            let xs: Vec<f64> = fr.curve.iter().map(|q| q.0).collect();
            let ys: Vec<f64> = fr.curve.iter().map(|q| q.1).collect();
            b.g.add_table(Table::new(format!("mu_{}", fr.name), xs, ys))
        })
        .collect();
    // The hydraulic elements come first in the topology, so `ei` is also
    // the index of their pressure input.
    for (ei, se) in topo.shift_elements.iter().enumerate() {
        let Some(hy) = se.hydraulic() else {
            continue;
        };
        let fr = &topo.frictions[hy.friction];
        let (z_i, z) = b.state(
            format!("z_{}", se.name),
            format!("z_{}", se.name),
            StateKind::FrictionState,
            "rad",
            format!("LuGre bristle state of `{}`", se.name),
        );
        let (p_i, p) = b.state(
            format!("p_{}", se.name),
            format!("p_{}", se.name),
            StateKind::Pressure,
            "Pa",
            format!("booster pressure of `{}`", se.name),
        );
        let sigma0 = b.param(
            format!("sigma0_{}", se.name),
            fr.sigma0,
            "1/rad",
            format!("LuGre stiffness of `{}`", se.name),
        );
        let sigma1 = b.param(
            format!("sigma1_{}", se.name),
            hy.sigma1,
            "s/rad",
            format!("LuGre damping of `{}`", se.name),
        );
        let area = b.param(
            format!("A_{}", se.name),
            hy.piston,
            "m²",
            format!("piston area of `{}`", se.name),
        );
        let spring = b.param(
            format!("F_spr_{}", se.name),
            hy.spring,
            "N",
            format!("return-spring force of `{}`", se.name),
        );
        let radius = b.param(
            format!("R_{}", se.name),
            hy.radius,
            "m",
            format!("effective friction radius of `{}`", se.name),
        );
        let plates = b.param(
            format!("n_{}", se.name),
            hy.plates,
            "1",
            format!("friction faces of `{}`", se.name),
        );
        let tau = b.param(
            format!("tau_{}", se.name),
            hy.valve_lag,
            "s",
            format!("valve lag of `{}`", se.name),
        );
        // Pressure lag: ṗ = (p_cmd − p)/τ.
        let pcmd = b.g.symbol(Symbol::Input(pressure_inputs[ei]));
        let dp = b.g.sub(pcmd, p);
        let dp = b.g.div(dp, tau);
        b.derivatives[p_i] = Some(dp);
        // Booster: F_N = max(p·A_p − F_spr, 0).
        let pa = b.g.mul(p, area);
        let fnet = b.g.sub(pa, spring);
        let zero = b.c(0.0);
        let fn_ = b.g.max(fnet, zero);
        let fn_ = b.local(
            format!("F_N_{}", se.name),
            fn_,
            "N",
            format!("clamp force of `{}`", se.name),
            Section::Friction,
        );
        // Slip ω_from − ω_to (housing = 0).
        let w_to = b.omega[se.to];
        let slip = match se.from {
            Some(from) => b.g.sub(b.omega[from], w_to),
            None => b.g.neg(w_to),
        };
        let slip = b.local(
            format!("slip_{}", se.name),
            slip,
            "rad/s",
            format!("slip speed of `{}`", se.name),
            Section::Friction,
        );
        let table = friction_tables[hy.friction];
        let aslip = b.g.abs(slip);
        let mufs = b.g.table(table, aslip);
        // ż = ω_slip − σ0·|ω_slip|/μ_fs·z
        let s0a = b.g.mul(sigma0, aslip);
        let ratio = b.g.div(s0a, mufs);
        let rz = b.g.mul(ratio, z);
        let dz = b.g.sub(slip, rz);
        let dz = b.local(
            format!("dz_{}", se.name),
            dz,
            "rad/s",
            format!("LuGre state rate of `{}`", se.name),
            Section::Friction,
        );
        let dz_i = b.index_of(dz);
        b.locals[dz_i].kind = OutputKind::Other;
        b.derivatives[z_i] = Some(dz);
        // μ_f = σ0·z + σ1·ż
        let s0z = b.g.mul(sigma0, z);
        let s1dz = b.g.mul(sigma1, dz);
        let mu = b.g.add(s0z, s1dz);
        let mu = b.local(
            format!("mu_{}", se.name),
            mu,
            "1",
            format!("friction coefficient of `{}`", se.name),
            Section::Friction,
        );
        let mu_i = b.index_of(mu);
        b.locals[mu_i].kind = OutputKind::FrictionCoefficient;
        // T_FC = F_N·μ_f·R_f·n_f
        let mut t = b.g.product(&[fn_, mu, radius, plates]);
        // The plate pack's temperature rise ΔT (state), optionally scaling
        // the friction torque by exp(α·ΔT).
        let thermal = hy.thermal.map(|th| {
            let (rise_i, rise) = b.state(
                format!("dT_{}", se.name),
                format!("ΔT_{}", se.name),
                StateKind::Temperature,
                "K",
                format!("plate-pack temperature rise of `{}` above the oil", se.name),
            );
            let capacity = b.param(
                format!("C_th_{}", se.name),
                th.capacity,
                "J/K",
                format!("heat capacity of the plate pack of `{}`", se.name),
            );
            let cooling = b.param(
                format!("h_th_{}", se.name),
                th.cooling,
                "W/K",
                format!("heat transfer from `{}` to the oil", se.name),
            );
            let oil = b.param(
                format!("T_oil_{}", se.name),
                th.oil,
                "°C",
                format!("oil temperature around `{}`", se.name),
            );
            if let Some(alpha) = th.mu_slope {
                let alpha = b.param(
                    format!("alpha_mu_{}", se.name),
                    alpha,
                    "1/K",
                    format!("relative change of μ of `{}` per kelvin", se.name),
                );
                let x = b.g.mul(alpha, rise);
                let scale = b.g.exp(x);
                t = b.g.mul(t, scale);
            }
            (rise_i, rise, capacity, cooling, oil)
        });
        // Oil-film drag while slipping: d·ω / (1 + (ω/ω_f)²).
        let mut drag_params = (None, None);
        let drag = hy.drag.map(|drag| {
            let d = b.param(
                format!("d_drag_{}", se.name),
                drag.viscous,
                "N·m·s/rad",
                format!("viscous drag of `{}` while it slips", se.name),
            );
            drag_params.0 = Some(b.param_index(d));
            let mut td = b.g.mul(d, slip);
            if let Some(fade) = drag.fade {
                let wf = b.param(
                    format!("w_fade_{}", se.name),
                    fade,
                    "rad/s",
                    format!("slip speed above which the drag of `{}` falls", se.name),
                );
                drag_params.1 = Some(b.param_index(wf));
                let x = b.g.div(slip, wf);
                let x2 = b.g.powi(x, 2);
                let one = b.c(1.0);
                let den = b.g.add(one, x2);
                td = b.g.div(td, den);
            }
            let td = b.local(
                format!("T_drag_{}", se.name),
                td,
                "N·m",
                format!("oil-film drag torque of `{}`", se.name),
                Section::Friction,
            );
            t = b.g.add(t, td);
            b.index_of(td)
        });
        let t = b.local(
            format!("T_{}", se.name),
            t,
            "N·m",
            format!("friction torque of `{}`", se.name),
            Section::Friction,
        );
        let ti = b.index_of(t);
        // C·dΔT/dt = T·ω_slip − h·ΔT: all the element dissipates heats the
        // pack, the oil takes h·ΔT.
        let thermal_params = thermal
            .map(|(_, _, capacity, cooling, _)| (b.param_index(capacity), b.param_index(cooling)));
        let temperature = thermal.map(|(rise_i, rise, capacity, cooling, oil)| {
            let heat = b.g.mul(t, slip);
            let loss = b.g.mul(cooling, rise);
            let net = b.g.sub(heat, loss);
            b.derivatives[rise_i] = Some(b.g.div(net, capacity));
            let temp = b.g.add(oil, rise);
            let temp = b.local(
                format!("T_pack_{}", se.name),
                temp,
                "°C",
                format!("plate-pack temperature of `{}`", se.name),
                Section::Friction,
            );
            (rise_i, b.index_of(temp))
        });
        b.h.clutches.push(ClutchHandles {
            drag,
            temperature,
            drag_params,
            thermal_params,
            command: pressure_inputs[ei],
            pressure: p_i,
            bristle: z_i,
            slip: b.index_of(slip),
            clamp_force: b.index_of(fn_),
            friction_coefficient: mu_i,
            torque: ti,
            // Filled in with the element powers.
            power: usize::MAX,
            piston: b.param_index(area),
            spring: b.param_index(spring),
            radius: b.param_index(radius),
            faces: b.param_index(plates),
            sigma0: b.param_index(sigma0),
        });
        b.terms[se.to].push((1.0, ti));
        if let Some(from) = se.from {
            b.terms[from].push((-1.0, ti));
        }
    }
}

// ---------------------------------------------------------------------------
// Energy audit

/// The clutches' and brakes' terms of the energy audit: the power each
/// dissipates, −T·ω_slip plus its open drag.
pub(crate) fn audit_terms(eq: &mut Equations) -> Vec<(AuditChannel, Expr)> {
    let powers: Vec<usize> = eq.handles.clutches.iter().map(|h| h.power).collect();
    (powers.into_iter())
        .map(|p| (AuditChannel::Clutches, eq.graph.symbol(Symbol::Local(p))))
        .collect()
}
