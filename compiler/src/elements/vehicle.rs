//! The vehicle body: velocity state, air drag k·v·|v|, and longitudinal load
//! transfer between the axles solved in closed form, which sets the wheels'
//! normal loads, tire forces and rolling resistance; the wheel balances
//! J_w·ω̇_w = Σu0·T_shaft − (F_x + F_roll)·r close the load side.
//!
//! The kind's whole life is here, in pipeline order: the resolved data it
//! leaves in the [`crate::topology::Topology`], the keys and parser of its
//! declaration, its checks, its equations and handles, and (where it
//! constrains motion) its rigid rows. [`super`] is the list of kinds.

use super::wheel::WheelHandles;
use crate::ast::{self, ident_name};
use crate::check::{Checker, NameKind};
use crate::equations::{AuditChannel, Builder, Equations, OutputKind, Section, StateKind};
use crate::parse::{Key, ModelParser, ValueKind, kw, parse_name, req};
use crate::symbolic::{Expr, Symbol};
use crate::topology::*;
use proc_macro2::Span;
use std::collections::HashSet;
use syn::parse::ParseStream;

// ---------------------------------------------------------------------------
// The resolved element (part of the [`crate::topology::Topology`])

/// The vehicle body.
#[derive(Clone, Debug)]
pub struct VehicleData {
    /// Name.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Wheelbase L, m.
    pub wheelbase: f64,
    /// CG behind the front axle a, m.
    pub cg_to_front: f64,
    /// CG height h, m.
    pub cg_height: f64,
    /// ½·ρ·c_w·A, kg/m.
    pub drag: f64,
    /// Front wheel index.
    pub front: usize,
    /// Rear wheel index.
    pub rear: usize,
}

// ---------------------------------------------------------------------------
// Syntax: the keys of its body and its parser

pub(crate) const VEHICLE_KEYS: &[Key] = &[
    req("mass", ValueKind::Number),
    req("wheelbase", ValueKind::Number),
    req("cg_to_front", ValueKind::Number),
    req("cg_height", ValueKind::Number),
    req("drag", ValueKind::Number),
    req("front", ValueKind::Name),
    req("rear", ValueKind::Name),
];

impl ModelParser {
    /// `vehicle NAME { mass, wheelbase, cg_to_front, cg_height, drag, front, rear }`
    pub(crate) fn vehicle(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        input.parse::<kw::vehicle>()?;
        let name = parse_name(input)?;
        let owner = format!("vehicle `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, VEHICLE_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::Vehicle {
                docs,
                name,
                mass: f.number("mass")?,
                wheelbase: f.number("wheelbase")?,
                cg_to_front: f.number("cg_to_front")?,
                cg_height: f.number("cg_height")?,
                drag: f.number("drag")?,
                front: f.name("front")?,
                rear: f.name("rear")?,
                span,
            })
        })();
        self.vehicles.extend(built);
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Checks: names resolved, values validated, defaults filled in

impl Checker<'_> {
    /// At most one vehicle; it carries every wheel, and wheels need it.
    pub(crate) fn check_vehicles(&mut self) -> Option<VehicleData> {
        let m = self.model;
        let mut result = None;
        for (i, v) in m.vehicles.iter().enumerate() {
            let name = ident_name(&v.name);
            if i > 0 {
                self.error(
                    v.name.span(),
                    format!("second vehicle `{name}`: a model has at most one vehicle"),
                );
            }
            let what = |key: &str| format!("{key} of vehicle `{name}`");
            self.positive(v.mass, what("mass"));
            let wheelbase_ok = self.positive(v.wheelbase, what("wheelbase"));
            let (a, l) = (v.cg_to_front.value, v.wheelbase.value);
            if wheelbase_ok && !(a > 0.0 && a < l) {
                self.error(
                    v.cg_to_front.span,
                    format!("cg_to_front of vehicle `{name}` must lie strictly between 0 and the wheelbase {l} (got {a})"),
                );
            }
            self.non_negative(v.cg_height, what("cg_height"));
            self.non_negative(v.drag, what("drag"));
            let front = self.resolve(&v.front, NameKind::Wheel);
            let rear = self.resolve(&v.rear, NameKind::Wheel);
            if let (Some(f), Some(r)) = (front, rear)
                && f == r
            {
                self.error(
                    v.rear.span(),
                    format!(
                        "vehicle `{name}` uses wheel `{}` for both axles",
                        ident_name(&v.rear)
                    ),
                );
            }
            if i == 0 {
                result = front.zip(rear).map(|(front, rear)| VehicleData {
                    name,
                    mass: v.mass.value,
                    wheelbase: v.wheelbase.value,
                    cg_to_front: v.cg_to_front.value,
                    cg_height: v.cg_height.value,
                    drag: v.drag.value,
                    front,
                    rear,
                });
            }
        }
        // Wheels the vehicle does not carry.
        let carried: HashSet<String> = m
            .vehicles
            .first()
            .map(|v| [&v.front, &v.rear].map(ident_name).into_iter().collect())
            .unwrap_or_default();
        for w in &m.wheels {
            let wheel = ident_name(&w.name);
            match m.vehicles.first() {
                None => self.error(
                    w.name.span(),
                    format!("wheel `{wheel}` needs a `vehicle` (none is declared)"),
                ),
                Some(v)
                    if !carried.contains(&wheel)
                        && !self.suggested.contains(&(NameKind::Wheel, wheel.clone())) =>
                {
                    let message = format!(
                        "wheel `{wheel}` is not an axle of vehicle `{}` (its `front` or `rear`)",
                        ident_name(&v.name)
                    );
                    self.error(w.name.span(), message);
                }
                Some(_) => {}
            }
        }
        result
    }
}

// ---------------------------------------------------------------------------
// Equations: its states, parameters, locals and handles

/// The vehicle body's state and mass.
#[derive(Clone, Copy, Debug)]
pub struct VehicleHandles {
    /// State index of v.
    pub velocity: usize,
    /// Mass parameter.
    pub mass: usize,
    /// Local of the air drag force (filled in with it).
    pub air_drag: usize,
}

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.80665;

/// The vehicle body with longitudinal load transfer, and the wheels it
/// carries (tires, rolling resistance, wheel balances).
pub(crate) fn equations(
    b: &mut Builder,
    topo: &Topology,
    wheels: &[(usize, Expr)],
    wheel_drive: &[Vec<(Expr, Expr)>],
) {
    if let Some(veh) = &topo.vehicle {
        let (v_i, v) = b.state(
            format!("v_{}", veh.name),
            format!("v_{}", veh.name),
            StateKind::VehicleSpeed,
            "m/s",
            "vehicle velocity".into(),
        );
        let m = b.param(
            format!("m_{}", veh.name),
            veh.mass,
            "kg",
            "vehicle mass".into(),
        );
        b.h.vehicle = Some(VehicleHandles {
            velocity: v_i,
            mass: b.param_index(m),
            air_drag: usize::MAX,
        });
        let l = b.param(
            format!("L_{}", veh.name),
            veh.wheelbase,
            "m",
            "wheelbase".into(),
        );
        let a = b.param(
            format!("a_{}", veh.name),
            veh.cg_to_front,
            "m",
            "centre of gravity behind the front axle".into(),
        );
        let h = b.param(
            format!("h_{}", veh.name),
            veh.cg_height,
            "m",
            "height of the centre of gravity".into(),
        );
        let drag = b.param(
            format!("k_drag_{}", veh.name),
            veh.drag,
            "kg/m",
            "air drag factor ½·ρ·c_w·A".into(),
        );
        // Tire adhesion per axle (magic formula of the longitudinal slip).
        let mut mu_tire = Vec::new();
        let mut radius = Vec::new();
        let mut rolling = Vec::new();
        for (wi, wheel) in topo.wheels.iter().enumerate() {
            let r = b.param(
                format!("r_{}", wheel.name),
                wheel.radius,
                "m",
                format!("rolling radius of `{}`", wheel.name),
            );
            let f = b.param(
                format!("f_roll_{}", wheel.name),
                wheel.rolling,
                "1",
                format!("rolling-resistance coefficient of `{}`", wheel.name),
            );
            let [tb, tc, td, te, tv] = wheel.tire;
            let pb = b.param(
                format!("B_{}", wheel.name),
                tb,
                "1",
                format!("tire stiffness factor of `{}`", wheel.name),
            );
            let pc = b.param(
                format!("C_{}", wheel.name),
                tc,
                "1",
                format!("tire shape factor of `{}`", wheel.name),
            );
            let pd = b.param(
                format!("D_{}", wheel.name),
                td,
                "1",
                format!("tire peak adhesion of `{}`", wheel.name),
            );
            let pe = b.param(
                format!("E_{}", wheel.name),
                te,
                "1",
                format!("tire curvature factor of `{}`", wheel.name),
            );
            let pv = b.param(
                format!("v_min_{}", wheel.name),
                tv,
                "m/s",
                format!("slip regularisation speed of `{}`", wheel.name),
            );
            let wr = b.g.mul(wheels[wi].1, r);
            let num = b.g.sub(wr, v);
            let av = b.g.abs(v);
            let den = b.g.max(av, pv);
            let s = b.g.div(num, den);
            let s = b.local(
                format!("s_{}", wheel.name),
                s,
                "1",
                format!("longitudinal tire slip of `{}`", wheel.name),
                Section::LoadSide,
            );
            let bs = b.g.mul(pb, s);
            let at = b.g.atan(bs);
            let inner = b.g.sub(bs, at);
            let ei = b.g.mul(pe, inner);
            let arg = b.g.sub(bs, ei);
            let at2 = b.g.atan(arg);
            let cat = b.g.mul(pc, at2);
            let sn = b.g.sin(cat);
            let mu = b.g.mul(pd, sn);
            let mu = b.local(
                format!("mu_tire_{}", wheel.name),
                mu,
                "1",
                format!("tire adhesion coefficient of `{}`", wheel.name),
                Section::LoadSide,
            );
            let mu_i = b.index_of(mu);
            b.locals[mu_i].kind = OutputKind::FrictionCoefficient;
            mu_tire.push(mu);
            radius.push(r);
            rolling.push((f, pv));
        }
        let (fi, ri) = (veh.front, veh.rear);
        let g0 = b.c(GRAVITY);
        // Drag F_w = k·v·|v|.
        let av = b.g.abs(v);
        let fw = b.g.product(&[drag, v, av]);
        let fw = b.local(
            format!("F_w_{}", veh.name),
            fw,
            "N",
            "air drag force".into(),
            Section::LoadSide,
        );
        let fw_i = b.index_of(fw);
        if let Some(vh) = b.h.vehicle.as_mut() {
            vh.air_drag = fw_i;
        }
        // Closed-form solution of the load-transfer loop:
        // v̇ = [g·(b·μ1 + a·μ2)/L − F_w/m] / (1 + h·(μ1 − μ2)/L), b = L − a.
        let bb = b.g.sub(l, a);
        let t1 = b.g.mul(bb, mu_tire[fi]);
        let t2 = b.g.mul(a, mu_tire[ri]);
        let s12 = b.g.add(t1, t2);
        let gs = b.g.mul(g0, s12);
        let gsl = b.g.div(gs, l);
        let fwm = b.g.div(fw, m);
        let num = b.g.sub(gsl, fwm);
        let dmu = b.g.sub(mu_tire[fi], mu_tire[ri]);
        let hd = b.g.mul(h, dmu);
        let hdl = b.g.div(hd, l);
        let one = b.c(1.0);
        let den = b.g.add(one, hdl);
        let acc = b.g.div(num, den);
        let acc = b.local(
            format!("a_x_{}", veh.name),
            acc,
            "m/s²",
            "vehicle acceleration".into(),
            Section::LoadSide,
        );
        b.derivatives[v_i] = Some(acc);
        // Normal loads R_z1 = m·(g·b − a_x·h)/L, R_z2 = m·(g·a + a_x·h)/L.
        let gb = b.g.mul(g0, bb);
        let ah = b.g.mul(acc, h);
        let n1 = b.g.sub(gb, ah);
        let ga = b.g.mul(g0, a);
        let n2 = b.g.add(ga, ah);
        let n1 = b.g.mul(m, n1);
        let n2 = b.g.mul(m, n2);
        let rz1 = b.g.div(n1, l);
        let rz2 = b.g.div(n2, l);
        let mut rz = vec![rz1; topo.wheels.len()];
        rz[fi] = b.local(
            format!("R_z_{}", topo.wheels[fi].name),
            rz1,
            "N",
            "normal load of the front axle".into(),
            Section::LoadSide,
        );
        rz[ri] = b.local(
            format!("R_z_{}", topo.wheels[ri].name),
            rz2,
            "N",
            "normal load of the rear axle".into(),
            Section::LoadSide,
        );
        // Wheels: J_w·ω̇_w = Σ u0·T_shaft − (R_z·μ_tire + R_z·f_roll·tanh(ω·r/v_min))·r.
        for (wi, wheel) in topo.wheels.iter().enumerate() {
            let jw = b.param(
                format!("J_{}", wheel.name),
                wheel.inertia,
                "kg·m²",
                format!("inertia of wheel `{}`", wheel.name),
            );
            b.h.wheels.push(WheelHandles {
                speed: wheels[wi].0,
                inertia: b.param_index(jw),
                radius: b.param_index(radius[wi]),
                forces: (usize::MAX, usize::MAX),
            });
            let fx = b.g.mul(rz[wi], mu_tire[wi]);
            let fx = b.local(
                format!("F_x_{}", wheel.name),
                fx,
                "N",
                format!("tire force of `{}`", wheel.name),
                Section::LoadSide,
            );
            let (f, pv) = rolling[wi];
            let wr = b.g.mul(wheels[wi].1, radius[wi]);
            let q = b.g.div(wr, pv);
            let th = b.g.tanh(q);
            let froll = b.g.product(&[rz[wi], f, th]);
            let froll = b.local(
                format!("F_roll_{}", wheel.name),
                froll,
                "N",
                format!(
                    "rolling resistance of `{}` (regularised at standstill)",
                    wheel.name
                ),
                Section::LoadSide,
            );
            let forces = (b.index_of(fx), b.index_of(froll));
            if let Some(w) = b.h.wheels.last_mut() {
                w.forces = forces;
            }
            let mut drive = Vec::new();
            for &(u0, t) in &wheel_drive[wi] {
                drive.push(b.g.mul(u0, t));
            }
            let drive = b.g.sum(&drive);
            let fsum = b.g.add(fx, froll);
            let resist = b.g.mul(fsum, radius[wi]);
            let net = b.g.sub(drive, resist);
            let dw = b.g.div(net, jw);
            b.derivatives[wheels[wi].0] = Some(dw);
        }
    }
}

// ---------------------------------------------------------------------------
// Energy audit

/// The vehicle's terms of the energy audit, with its wheels': per wheel the
/// tire's slip loss F_x·(ω·r − v) and the rolling resistance F_roll·ω·r,
/// and the body's air drag F_w·v. Without a vehicle the wheels have no
/// road to lose power to.
pub(crate) fn audit_terms(eq: &mut Equations) -> Vec<(AuditChannel, Expr)> {
    let Some(veh) = eq.handles.vehicle else {
        return Vec::new();
    };
    let wheels = eq.handles.wheels.clone();
    let g = &mut eq.graph;
    let v = g.symbol(Symbol::State(veh.velocity));
    let mut out = Vec::new();
    for wheel in &wheels {
        let w = g.symbol(Symbol::State(wheel.speed));
        let r = g.symbol(Symbol::Param(wheel.radius));
        let fx = g.symbol(Symbol::Local(wheel.forces.0));
        let fr = g.symbol(Symbol::Local(wheel.forces.1));
        let wr = g.mul(w, r);
        let slip = g.sub(wr, v);
        out.push((AuditChannel::TireSlip, g.mul(fx, slip)));
        out.push((AuditChannel::Rolling, g.mul(fr, wr)));
    }
    let fw = g.symbol(Symbol::Local(veh.air_drag));
    out.push((AuditChannel::Drag, g.mul(fw, v)));
    out
}
