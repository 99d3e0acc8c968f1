//! Structure-aware: an `arbitrary`-decoded gearbox rendered to `.gear` text
//! from valid building blocks (members, gear sets, frictions, clutches,
//! brakes, engine, loads, the driveline, the gears table), so most inputs
//! pass the parser and reach check, equations, the interpreted model,
//! the analyses. Mistakes still occur (a member used twice,
//! a gear of the wrong degree of freedom, a non-positive value); they must
//! be diagnostics, and a model that compiles must evaluate and be
//! analysable without a panic. Codegen is left out: generating and
//! formatting the Rust module takes ~0.8 s a model under the address
//! sanitizer, 20 times everything else (the build compiles the generated code of
//! every shipped model and of the bench fixtures; snapshots pin it).
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use orrery_compiler::analysis::{kinematics, powerflow, statics};
use orrery_fuzz::{evaluate_once, print_inputs};
use std::fmt::Write;

const MAX_MEMBERS: usize = 8;
const MAX_SETS: usize = 5;
const MAX_ELEMENTS: usize = 7;
const MAX_GEARS: usize = 8;

/// A number: a plausible positive value (most of the time, so that a
/// model with dozens of numbers still has a fair chance to be valid), a
/// product of two (a constant expression), the constant `K`, or, for one
/// tag in 256, anything finite (zero, negative, tiny, huge).
#[derive(Arbitrary, Debug, Clone, Copy)]
struct Num {
    tag: u8,
    any: f64,
}

const NICE: [f64; 16] = [
    0.005, 0.01, 0.02, 0.05, 0.08, 0.1, 0.5, 1.0, 2.0, 3.0, 6.0, 10.0, 30.0, 70.0, 1000.0, 3000.0,
];

impl Num {
    fn render(self) -> String {
        let nice = |i: u8| lit(NICE[i as usize % NICE.len()]);
        match self.tag {
            0..=199 => nice(self.tag),
            200..=229 => format!("{} * {}", nice(self.tag), nice(self.tag / 3)),
            230..=254 => "K".into(),
            255 => lit(self.any),
        }
    }
}

/// A finite value as a literal the DSL reads (`-x` for negatives).
fn lit(v: f64) -> String {
    let v = if v.is_finite() { v } else { 1.0 };
    if v < 0.0 {
        format!("-{:?}", -v)
    } else {
        format!("{v:?}")
    }
}

#[derive(Arbitrary, Debug)]
struct MemberDecl {
    output: bool,
    /// A fixed member (only between the input and the last member).
    fixed: bool,
    inertia: Num,
    bearing: Option<Num>,
}

#[derive(Arbitrary, Debug)]
struct GearSetDecl {
    double_pinion: bool,
    sun: u8,
    carrier: u8,
    ring: u8,
    teeth_sun: u8,
    teeth_ring: u8,
    stiffness: Option<Num>,
    damping: Option<Num>,
    efficiency: Option<Num>,
    loss_band: Option<Num>,
}

#[derive(Arbitrary, Debug)]
struct FrictionDecl {
    /// (slip speed step, μ) pairs; speeds are cumulative, so increasing
    /// unless a step is zero.
    curve: Vec<(u8, u8)>,
    sigma0: Num,
}

#[derive(Arbitrary, Debug)]
enum Ends {
    Clutch(u8, u8),
    Brake(u8),
}

#[derive(Arbitrary, Debug)]
struct ElementDecl {
    ends: Ends,
    friction: u8,
    plates: Num,
    radius: Num,
    piston: Num,
    spring: Num,
    valve_lag: Option<Num>,
    max_pressure: Option<Num>,
    sigma1: Option<Num>,
    drag: Option<Num>,
    drag_fade: Option<Num>,
    heat_capacity: Option<Num>,
    cooling: Option<Num>,
    oil_temperature: Option<Num>,
    mu_temperature: Option<Num>,
    /// Rendered as a freewheel instead (capacity from `radius`, drag from
    /// `drag`, stiffness from `sigma1`, locking forward when `valve_lag` is
    /// given).
    freewheel: bool,
}

#[derive(Arbitrary, Debug)]
struct Driveline {
    from: u8,
    stiffness: Num,
    damping: Num,
    ratio: Option<Num>,
    wheel_inertia: Num,
    radius: Num,
    rolling: Num,
    tire: [Num; 5],
    mass: Num,
    wheelbase: Num,
    cg_to_front: Num,
    cg_height: Num,
    drag: Num,
}

#[derive(Arbitrary, Debug)]
struct Gearbox {
    konst: Num,
    members: Vec<MemberDecl>,
    sets: Vec<GearSetDecl>,
    frictions: Vec<FrictionDecl>,
    elements: Vec<ElementDecl>,
    engine: Option<(u8, Vec<(u8, u8)>)>,
    loads: Vec<(u8, Num)>,
    driveline: Option<Driveline>,
    gears: Vec<Vec<u8>>,
    /// A torque converter: pump, turbine, and the interior points of its
    /// tables (speed ratio, K*·1e3, torque ratio), bytes scaled.
    converter: Option<(u8, u8, Vec<(u8, u8, u8)>)>,
    /// Evaluate the model at this state and these inputs as well.
    x: Vec<f64>,
    u: Vec<f64>,
}

impl Gearbox {
    fn render(&self) -> String {
        let mut s = String::from("/// Fuzzed.\npub model Fuzzed;\n\n");
        let k = Num {
            tag: self.konst.tag % 230,
            ..self.konst
        };
        let _ = writeln!(s, "const K = {};", k.render());
        // At least three members (the input, an output and one more, so a
        // gear set can have three different ones).
        let nm = self.members.len().clamp(3, MAX_MEMBERS);
        let member = |i: u8| format!("m{}", i as usize % nm);
        for i in 0..nm {
            let (output, fixed, inertia, bearing) = match self.members.get(i) {
                Some(m) => (
                    m.output,
                    m.fixed,
                    m.inertia.render(),
                    m.bearing.map_or(String::new(), |d| format!(", bearing: {}", d.render())),
                ),
                None => (false, false, "0.1".into(), String::new()),
            };
            if fixed && i > 0 && i < nm - 1 && !output {
                let _ = writeln!(s, "fixed member m{i};");
                continue;
            }
            let role = if i == 0 {
                "input "
            } else if output || i == nm - 1 {
                "output "
            } else {
                ""
            };
            let _ = writeln!(s, "{role}member m{i} {{ inertia: {inertia}{bearing} }}");
        }
        for (i, g) in self.sets.iter().take(MAX_SETS).enumerate() {
            let kind = if g.double_pinion {
                "double_pinion"
            } else {
                "simple"
            };
            // Mostly a valid tooth pair (ring > sun > 0); raw bytes when the
            // sun byte is 255 or 0.
            let (zs, zr) = match g.teeth_sun {
                0 | 255 => (u32::from(g.teeth_sun), u32::from(g.teeth_ring)),
                z => (
                    10 + u32::from(z) % 50,
                    11 + u32::from(z) % 50 + u32::from(g.teeth_ring) % 80,
                ),
            };
            let _ = write!(
                s,
                "gearset G{i}: {kind} {{ sun: {}, carrier: {}, ring: {}, teeth: {zs} / {zr}",
                set_members(g, nm)[0],
                set_members(g, nm)[1],
                set_members(g, nm)[2],
            );
            if let Some(k) = g.stiffness {
                let _ = write!(s, ", stiffness: {}", k.render());
            }
            if let Some(d) = g.damping {
                let _ = write!(s, ", damping: {}", d.render());
            }
            if let Some(e) = g.efficiency {
                let _ = write!(s, ", efficiency: {}", e.render());
            }
            if let Some(b) = g.loss_band {
                let _ = write!(s, ", loss_band: {}", b.render());
            }
            s.push_str(" }\n");
        }
        let nf = self.frictions.len().clamp(1, 3);
        for i in 0..nf {
            let (curve, sigma0) = match self.frictions.get(i) {
                // An empty curve is a mistake; a rare one here.
                Some(f) if f.curve.is_empty() && f.sigma0.tag != 255 => {
                    ("[0 => 0.1]".into(), f.sigma0.render())
                }
                Some(f) => (curve(&f.curve, 0.5, 0.002), f.sigma0.render()),
                None => ("[0 => 0.1, 2 => 0.12]".into(), "3000".into()),
            };
            let _ = writeln!(s, "friction f{i} {{ curve: {curve}, sigma0: {sigma0} }}");
        }
        let ne = self.elements.len().min(MAX_ELEMENTS);
        for (i, e) in self.elements.iter().take(ne).enumerate() {
            if e.freewheel {
                let head = match e.ends {
                    Ends::Clutch(a, b) => {
                        format!("freewheel E{i} from {} to {}", member(a), member(b))
                    }
                    Ends::Brake(a) => format!("freewheel E{i} on {}", member(a)),
                };
                let _ = write!(s, "{head} {{ capacity: {}", e.radius.render());
                if let Some(d) = e.drag {
                    let _ = write!(s, ", drag: {}", d.render());
                }
                if let Some(c) = e.sigma1 {
                    let _ = write!(s, ", stiffness: {}", c.render());
                }
                if e.valve_lag.is_some() {
                    s.push_str(", locks: forward");
                }
                s.push_str(" }\n");
                continue;
            }
            let head = match e.ends {
                Ends::Clutch(a, b) => format!("clutch E{i} from {} to {}", member(a), member(b)),
                Ends::Brake(a) => format!("brake E{i} on {}", member(a)),
            };
            let _ = write!(
                s,
                "{head} {{ friction: f{}, plates: {}, radius: {}, piston: {}, spring: {}",
                e.friction as usize % nf,
                match e.plates.tag {
                    255 => e.plates.render(),
                    t => (1 + t % 10).to_string(),
                },
                e.radius.render(),
                e.piston.render(),
                e.spring.render()
            );
            for (key, v) in [
                ("valve_lag", e.valve_lag),
                ("max_pressure", e.max_pressure),
                ("sigma1", e.sigma1),
                ("drag", e.drag),
                ("drag_fade", e.drag_fade),
                ("heat_capacity", e.heat_capacity),
                ("cooling", e.cooling),
                ("oil_temperature", e.oil_temperature),
                ("mu_temperature", e.mu_temperature),
            ] {
                if let Some(v) = v {
                    let _ = write!(s, ", {key}: {}", v.render());
                }
            }
            s.push_str(" }\n");
        }
        if let Some((pump, turbine, points)) = &self.converter {
            // Mostly valid tables: SR from 0 to 1, K* falling to 0, TR·SR ≤ 1;
            // the raw bytes decide the interior points (and may break them).
            let inner = |f: &dyn Fn(&(u8, u8, u8)) -> String| -> String {
                points.iter().take(4).map(|p| format!("{}, ", f(p))).collect()
            };
            let factor = inner(&|p| format!("{} => {}e-3", f64::from(p.0) / 255.0, p.1));
            let ratio = inner(&|p| format!("{} => {}", f64::from(p.0) / 255.0, f64::from(p.2) / 64.0));
            let _ = writeln!(
                s,
                "torque_converter TC from {} to {} {{ torque_factor: [0 => 4e-3, {factor}1 => 0], \
                 torque_ratio: [0 => 2, {ratio}1 => 1] }}",
                member(*pump),
                member(*turbine)
            );
        }
        if let Some((on, points)) = &self.engine {
            // On the input member, unless the byte says otherwise (a mistake).
            let valid = *on < 240;
            let on = if valid { "m0".to_string() } else { member(*on) };
            let torque = if points.is_empty() && valid {
                "[0 => 100]".to_string()
            } else {
                curve(points, 100.0, 2.0)
            };
            let _ = writeln!(s, "engine on {on} {{ torque: {torque} }}");
        }
        for (i, (on, d)) in self.loads.iter().take(2).enumerate() {
            let _ = writeln!(
                s,
                "load L{i} on {} {{ viscous: {} }}",
                member(*on),
                d.render()
            );
        }
        if let Some(d) = &self.driveline {
            let ratio = d
                .ratio
                .map_or(String::new(), |r| format!(", ratio: {}", r.render()));
            for (shaft, wheel) in [("S0", "front"), ("S1", "rear")] {
                let _ = writeln!(
                    s,
                    "shaft {shaft} from {} to {wheel} {{ stiffness: {}, damping: {}{ratio} }}",
                    member(d.from),
                    d.stiffness.render(),
                    d.damping.render()
                );
                let [b, c, dd, e, v] = d.tire.map(Num::render);
                let _ = writeln!(
                    s,
                    "wheel {wheel} {{ inertia: {}, radius: {}, rolling: {}, \
                     tire: {{ b: {b}, c: {c}, d: {dd}, e: {e}, v_min: {v} }} }}",
                    d.wheel_inertia.render(),
                    d.radius.render(),
                    d.rolling.render()
                );
            }
            let _ = writeln!(
                s,
                "vehicle car {{ mass: {}, wheelbase: {}, cg_to_front: {}, cg_height: {}, \
                 drag: {}, front: front, rear: rear }}",
                d.mass.render(),
                d.wheelbase.render(),
                d.cg_to_front.render(),
                d.cg_height.render(),
                d.drag.render()
            );
        }
        if ne > 0 && !self.gears.is_empty() {
            s.push_str("gears {\n");
            for (i, g) in self.gears.iter().take(MAX_GEARS).enumerate() {
                let name = if i == 0 {
                    "R".to_string()
                } else {
                    i.to_string()
                };
                let elems: Vec<String> = g
                    .iter()
                    .take(4)
                    .map(|&e| format!("E{}", e as usize % ne))
                    .collect();
                let _ = writeln!(s, "    {name}: {},", elems.join(" "));
            }
            s.push_str("}\n");
        }
        s
    }
}

/// Sun, carrier and ring of `g` among `nm` ≥ 3 members: three different
/// ones, unless the sun byte is 255 (then as the bytes say, which may repeat
/// a member: a mistake).
fn set_members(g: &GearSetDecl, nm: usize) -> [String; 3] {
    let [a, b, c] = [g.sun, g.carrier, g.ring].map(usize::from);
    let (a, b, c) = if g.sun == 255 {
        (a % nm, b % nm, c % nm)
    } else {
        let a = a % nm;
        let b = (a + 1 + b % (nm - 1)) % nm;
        let mut c = c % nm;
        while c == a || c == b {
            c = (c + 1) % nm;
        }
        (a, b, c)
    };
    [a, b, c].map(|i| format!("m{i}"))
}

/// A curve `[x0 => y0, …]`: x from 0 in steps of (1 + byte) · `step`
/// (increasing, except that a step byte of 255 repeats the abscissa),
/// y = byte · `scale`.
fn curve(points: &[(u8, u8)], step: f64, scale: f64) -> String {
    let mut x = 0.0;
    let items: Vec<String> = points
        .iter()
        .take(6)
        .map(|&(dx, y)| {
            let item = format!("{} => {}", lit(x), lit(f64::from(y) * scale));
            if dx != 255 {
                x += (1.0 + f64::from(dx)) * step;
            }
            item
        })
        .collect();
    format!("[{}]", items.join(", "))
}

fuzz_target!(|g: Gearbox| {
    let text = g.render();
    let clock = std::time::Instant::now();
    let lap = |what: &str| {
        if print_inputs() {
            eprintln!("{what}: {:.1} ms", clock.elapsed().as_secs_f64() * 1e3);
        }
    };
    let result = orrery_compiler::compile_str(&text);
    lap("compile");
    if print_inputs() {
        let verdict = match &result {
            Ok(_) => "compiles".to_string(),
            Err(d) => d.render("fuzz.gear", &text),
        };
        eprintln!("{text}-- {verdict}");
    }
    match result {
        Ok(compiled) => {
            let model = compiled.model();
            evaluate_once(&model, &[], &[]);
            let x: Vec<f64> = g.x.iter().take(64).copied().collect();
            let u: Vec<f64> = g.u.iter().take(64).copied().collect();
            evaluate_once(&model, &x, &u);
            lap("interpret");
            let _ = compiled.listing();
            lap("listing");
            let audited = compiled.audited();
            evaluate_once(&audited.model(), &[], &[]);
            lap("audited");
            let topo = &compiled.topology;
            let _ = kinematics::ratio_table(topo, false);
            let _ = kinematics::gear_diagnostics(topo);
            for gear in topo.gears.iter().take(3) {
                let _ = kinematics::kinematics(topo, &gear.elements);
                if let Some(st) = statics::statics(topo, &gear.elements) {
                    let ports = powerflow::static_port_powers(topo, &st);
                    let _ = powerflow::power_flow(topo, &ports, 1e-9);
                }
            }
            lap("analysis");
        }
        Err(diags) => {
            assert!(!diags.is_empty(), "an error without a diagnostic");
            let _ = diags.render("fuzz.gear", &text);
        }
    }
});
