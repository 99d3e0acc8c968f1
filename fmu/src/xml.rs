//! `modelDescription.xml` (FMI 2.0) of a compiled model.
//!
//! Variables in value-reference order ([`crate::structure::Layout`]):
//! states (`local`, `continuous`, `initial="exact"`, start 0, nominal by
//! kind), their derivatives `der(x)` (with the `derivative` link to the
//! state's index), inputs (`input`, start 0), every named output
//! (`output`, `initial="calculated"`), parameters (`parameter`, start = the
//! declaration's value, `tunable` or `fixed`, see
//! [`crate::structure::tunable_params`]). `ModelStructure` lists the
//! dependencies the compiler proves structurally (the symbolic sparsity of
//! ∂ẋ/∂(x, u) and ∂y/∂(x, u)); `InitialUnknowns` add the parameters.

use crate::structure::{Known, Structure, Unknown, Var};
use orrery_compiler::Compiled;
use std::collections::BTreeSet;
use std::fmt::Write;

/// Which interfaces the FMU provides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interfaces {
    /// Model Exchange only.
    ModelExchange,
    /// Co-Simulation only.
    CoSimulation,
    /// Both.
    Both,
}

impl Interfaces {
    /// Whether Model Exchange is provided.
    pub fn me(self) -> bool {
        matches!(self, Interfaces::ModelExchange | Interfaces::Both)
    }

    /// Whether Co-Simulation is provided.
    pub fn cs(self) -> bool {
        matches!(self, Interfaces::CoSimulation | Interfaces::Both)
    }
}

/// The `DefaultExperiment`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Experiment {
    /// Start time, s.
    pub start: f64,
    /// Stop time, s.
    pub stop: f64,
    /// Relative tolerance.
    pub tolerance: f64,
    /// Communication step size, s.
    pub step: f64,
}

impl Default for Experiment {
    /// A 3 s run (a take-off) at rtol 1e-6 with 1 ms communication steps.
    fn default() -> Self {
        Experiment {
            start: 0.0,
            stop: 3.0,
            tolerance: 1e-6,
            step: 1e-3,
        }
    }
}

/// Escapes text for an XML attribute value.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' | '\r' | '\t' => out.push(' '),
            c if (c as u32) < 0x20 => {}
            c => out.push(c),
        }
    }
    out
}

/// A unit in the Modelica syntax importing tools parse (`N.m`, `kg.m2`,
/// `rad/s`): orrery writes `·` for products and superscript exponents.
pub fn fmi_unit(unit: &str) -> String {
    unit.chars()
        .map(|c| match c {
            '·' => '.',
            '²' => '2',
            '³' => '3',
            '⁴' => '4',
            '⁻' => '-',
            '¹' => '1',
            c => c,
        })
        .collect()
}

/// SI base-unit exponents (kg, m, s, rad) of a unit in [`fmi_unit`]
/// syntax, if every factor is known.
fn base_exponents(unit: &str) -> Option<[i32; 4]> {
    let mut e = [0i32; 4];
    let (num, den) = match unit.split_once('/') {
        Some((n, d)) => (n, Some(d)),
        None => (unit, None),
    };
    let mut add = |factor: &str, sign: i32| -> Option<()> {
        let split = factor
            .find(|c: char| c.is_ascii_digit() || c == '-')
            .unwrap_or(factor.len());
        let (sym, pow) = factor.split_at(split);
        let pow: i32 = if pow.is_empty() { 1 } else { pow.parse().ok()? };
        let base: [i32; 4] = match sym {
            "" if pow == 1 => [0, 0, 0, 0],
            "kg" => [1, 0, 0, 0],
            "m" => [0, 1, 0, 0],
            "s" => [0, 0, 1, 0],
            "rad" => [0, 0, 0, 1],
            "N" => [1, 1, -2, 0],
            "W" => [1, 2, -3, 0],
            "J" => [1, 2, -2, 0],
            "Pa" => [1, -1, -2, 0],
            _ => return None,
        };
        for (a, b) in e.iter_mut().zip(base) {
            *a += sign * pow * b;
        }
        Some(())
    };
    for f in num.split('.') {
        add(f, 1)?;
    }
    if let Some(den) = den {
        for f in den.split('.') {
            add(f, -1)?;
        }
    }
    Some(e)
}

/// A float as XML text that parses back to the same value.
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// `modelDescription.xml` for `c` with the given model identifier, GUID,
/// interfaces and default experiment.
pub fn model_description(
    c: &Compiled,
    s: &Structure,
    identifier: &str,
    guid: &str,
    interfaces: Interfaces,
    experiment: &Experiment,
) -> String {
    let d = c.description();
    let l = s.layout;
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let doc = c.docs.join(" ");
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{}" description="{}" generationTool="orrery-fmu {}" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
        escape(&d.name),
        escape(guid),
        escape(doc.trim()),
        env!("CARGO_PKG_VERSION"),
    );
    let common = r#"canGetAndSetFMUstate="true" canSerializeFMUstate="false" providesDirectionalDerivative="true" canNotUseMemoryManagementFunctions="true""#;
    if interfaces.me() {
        let _ = writeln!(
            w,
            r#"  <ModelExchange modelIdentifier="{}" completedIntegratorStepNotNeeded="true" {common}/>"#,
            escape(identifier)
        );
    }
    if interfaces.cs() {
        let _ = writeln!(
            w,
            r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" maxOutputDerivativeOrder="0" {common}/>"#,
            escape(identifier)
        );
    }
    // Units.
    let mut units: BTreeSet<String> = BTreeSet::new();
    let unit_of = |v: Var| -> String {
        fmi_unit(match v {
            Var::State(i) => d.states[i].unit,
            Var::Derivative(i) => d.states[i].unit,
            Var::Input(k) => d.inputs[k].unit,
            Var::Output(j) => d.outputs[j].unit,
            Var::Param(p) => d.params[p].unit,
        })
    };
    // The unit of ẋ: the state's per second (`rad/s` ⇒ `rad/s2`).
    let derivative_unit = |i: usize| -> String {
        let u = fmi_unit(d.states[i].unit);
        match u.split_once('/') {
            None if u == "1" => "1/s".into(),
            None => format!("{u}/s"),
            Some((n, "s")) => format!("{n}/s2"),
            Some((n, den)) => format!("{n}/{den}.s"),
        }
    };
    let var_unit = |v: Var| -> String {
        match v {
            Var::Derivative(i) => derivative_unit(i),
            _ => unit_of(v),
        }
    };
    for vr in 0..l.len() as u32 {
        if let Some(v) = l.var(vr) {
            units.insert(var_unit(v));
        }
    }
    let _ = writeln!(w, "  <UnitDefinitions>");
    for u in &units {
        let base = base_exponents(u);
        let display = match u.as_str() {
            "rad/s" => Some(("rpm", 30.0 / std::f64::consts::PI)),
            "Pa" => Some(("bar", 1e-5)),
            "m/s" => Some(("km/h", 3.6)),
            _ => None,
        };
        let _ = writeln!(w, r#"    <Unit name="{}">"#, escape(u));
        if let Some([kg, m, s_, rad]) = base {
            let mut attrs = String::new();
            for (name, e) in [("kg", kg), ("m", m), ("s", s_), ("rad", rad)] {
                if e != 0 {
                    let _ = write!(attrs, r#" {name}="{e}""#);
                }
            }
            let _ = writeln!(w, "      <BaseUnit{attrs}/>");
        }
        if let Some((name, factor)) = display {
            let _ = writeln!(
                w,
                r#"      <DisplayUnit name="{name}" factor="{}"/>"#,
                num(factor)
            );
        }
        let _ = writeln!(w, "    </Unit>");
    }
    let _ = writeln!(w, "  </UnitDefinitions>");
    let _ = writeln!(
        w,
        r#"  <LogCategories>
    <Category name="logStatusError" description="Calls that failed (fmi2Error, fmi2Fatal)"/>
  </LogCategories>"#
    );
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="{}" stopTime="{}" tolerance="{}" stepSize="{}"/>"#,
        num(experiment.start),
        num(experiment.stop),
        num(experiment.tolerance),
        num(experiment.step)
    );
    let _ = writeln!(w, "  <ModelVariables>");
    for vr in 0..l.len() as u32 {
        let Some(v) = l.var(vr) else { continue };
        let index = vr + 1;
        let unit = escape(&var_unit(v));
        let (name, desc, attrs, real) = match v {
            Var::State(i) => (
                d.states[i].name.clone(),
                d.states[i].doc.clone(),
                r#"causality="local" variability="continuous" initial="exact""#.to_string(),
                format!(
                    r#"unit="{unit}" start="0.0" nominal="{}""#,
                    num(s.nominals[i])
                ),
            ),
            Var::Derivative(i) => (
                format!("der({})", d.states[i].name),
                format!(
                    "time derivative of {}: {}",
                    d.states[i].name, d.states[i].doc
                ),
                r#"causality="local" variability="continuous" initial="calculated""#.to_string(),
                format!(r#"unit="{unit}" derivative="{}""#, i + 1),
            ),
            Var::Input(k) => (
                d.inputs[k].name.clone(),
                d.inputs[k].doc.clone(),
                r#"causality="input" variability="continuous""#.to_string(),
                format!(r#"unit="{unit}" start="0.0""#),
            ),
            Var::Output(j) => (
                d.outputs[j].name.clone(),
                d.outputs[j].doc.clone(),
                r#"causality="output" variability="continuous" initial="calculated""#.to_string(),
                format!(r#"unit="{unit}""#),
            ),
            Var::Param(p) => (
                d.params[p].name.clone(),
                d.params[p].doc.clone(),
                format!(
                    r#"causality="parameter" variability="{}" initial="exact""#,
                    if s.tunable[p] { "tunable" } else { "fixed" }
                ),
                format!(r#"unit="{unit}" start="{}""#, num(d.params[p].default)),
            ),
        };
        let _ = writeln!(
            w,
            r#"    <!-- {index} --><ScalarVariable name="{}" valueReference="{vr}" description="{}" {attrs}><Real {real}/></ScalarVariable>"#,
            escape(&name),
            escape(&desc),
        );
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let idx = |v: Var| l.vr(v) + 1;
    let known_index = |k: Known| match k {
        Known::State(j) => idx(Var::State(j)),
        Known::Input(k) => idx(Var::Input(k)),
    };
    let deps = |row: Unknown, params: Option<&BTreeSet<usize>>| -> String {
        let mut ix: Vec<u32> = s.dependencies(row).into_iter().map(known_index).collect();
        if let Some(ps) = params {
            ix.extend(ps.iter().map(|&p| idx(Var::Param(p))));
        }
        ix.sort_unstable();
        ix.iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    };
    let _ = writeln!(w, "  <ModelStructure>");
    let _ = writeln!(w, "    <Outputs>");
    for j in 0..l.outputs {
        let _ = writeln!(
            w,
            r#"      <Unknown index="{}" dependencies="{}"/>"#,
            idx(Var::Output(j)),
            deps(Unknown::Output(j), None)
        );
    }
    let _ = writeln!(w, "    </Outputs>");
    let _ = writeln!(w, "    <Derivatives>");
    for i in 0..l.n {
        let _ = writeln!(
            w,
            r#"      <Unknown index="{}" dependencies="{}"/>"#,
            idx(Var::Derivative(i)),
            deps(Unknown::Derivative(i), None)
        );
    }
    let _ = writeln!(w, "    </Derivatives>");
    let _ = writeln!(w, "    <InitialUnknowns>");
    for i in 0..l.n {
        let _ = writeln!(
            w,
            r#"      <Unknown index="{}" dependencies="{}"/>"#,
            idx(Var::Derivative(i)),
            deps(Unknown::Derivative(i), Some(&s.derivative_params[i]))
        );
    }
    for j in 0..l.outputs {
        let _ = writeln!(
            w,
            r#"      <Unknown index="{}" dependencies="{}"/>"#,
            idx(Var::Output(j)),
            deps(Unknown::Output(j), Some(&s.output_params[j]))
        );
    }
    let _ = writeln!(w, "    </InitialUnknowns>");
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    x
}
