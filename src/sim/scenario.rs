//! Scenarios as data: what the driver does (throttle, commanded pressures, a
//! shift schedule) and how the run is integrated. Shipped scenarios live in
//! `scenarios/*.toml` and are embedded, so `--scenario take-off` works from
//! any directory; a user's own file is read the same way.

use serde::Deserialize;
use std::collections::BTreeMap;

/// The scenarios shipped with orrery: (name, TOML text).
pub const BUILT_IN: [(&str, &str); 3] = [
    ("take-off", include_str!("../../scenarios/take-off.toml")),
    ("shift-4-5", include_str!("../../scenarios/shift-4-5.toml")),
    (
        "full-throttle",
        include_str!("../../scenarios/full-throttle.toml"),
    ),
];

/// A scenario file that could not be used: which file, which key, what was
/// expected.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct ScenarioError {
    /// The file (or built-in scenario name).
    pub file: String,
    /// What is wrong, naming the key (and line, for syntax errors).
    pub message: String,
}

/// A whole scenario, as written in its TOML file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (`take-off`).
    pub name: String,
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Simulated time, s.
    pub duration: f64,
    /// Interval of the result samples (dense output), s.
    #[serde(default = "default_sample_interval")]
    pub sample_interval: f64,
    /// Integrator settings.
    #[serde(default)]
    pub solver: Solver,
    /// Initial state.
    pub initial: Initial,
    /// Throttle profile: [time s, throttle 0..1] points.
    #[serde(default)]
    pub throttle: Vec<[f64; 2]>,
    /// Commanded pressure profiles per shift element: [time s, pressure bar].
    /// Elements not named here are commanded 0 bar, except those engaged
    /// initially, which hold their initial pressure unless named.
    #[serde(default)]
    pub pressure: BTreeMap<String, Vec<[f64; 2]>>,
    /// An automatic shift controller (optional).
    pub controller: Option<Controller>,
}

fn default_sample_interval() -> f64 {
    1e-3
}

/// Integrator settings.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    /// `rodas4`, `rodas5p` or `ros34pw2`.
    #[serde(default = "default_method")]
    pub method: String,
    /// Relative tolerance.
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Absolute tolerance (scaled per state kind by the simulator).
    #[serde(default = "default_rtol")]
    pub atol: f64,
}

impl Default for Solver {
    fn default() -> Self {
        Solver {
            method: default_method(),
            rtol: default_rtol(),
            atol: default_rtol(),
        }
    }
}

fn default_method() -> String {
    "rodas4".into()
}

fn default_rtol() -> f64 {
    1e-6
}

/// The initial state: a gear's kinematics at an engine speed, or with the
/// vehicle rolling at a speed.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Shift elements engaged (locked at their initial pressure) at t = 0.
    pub engaged: Vec<String>,
    /// Initial pressure of the engaged elements, bar.
    #[serde(default = "default_engaged_pressure")]
    pub engaged_pressure_bar: f64,
    /// Engine speed, rpm (used when the engaged elements leave the input free
    /// relative to the output, as at take-off).
    pub engine_rpm: Option<f64>,
    /// Vehicle speed, km/h.
    #[serde(default)]
    pub vehicle_kmh: f64,
    /// Gear the controller starts in (`1`, `4`, …), if a controller runs.
    pub gear: Option<String>,
}

fn default_engaged_pressure() -> f64 {
    20.0
}

/// Upshift controller: called every `period`, it shifts up one gear when the
/// engine passes `upshift_rpm`, overlapping the off-going and on-coming
/// elements (torque phase) and then raising the on-coming one to full
/// pressure (inertia phase).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// Control period, s.
    #[serde(default = "default_period")]
    pub period: f64,
    /// Engine speed that triggers an upshift, rpm: one number for every
    /// gear, or one per upshift (`order[i]` → `order[i+1]`).
    pub upshift_rpm: UpshiftRpm,
    /// Highest gear to shift into.
    pub top_gear: String,
    /// Gear order, lowest first (the shift matrix's forward gears).
    pub order: Vec<String>,
    /// Off-going pressure ramp relative to the shift start: [s, bar].
    pub off_going: Vec<[f64; 2]>,
    /// On-coming pressure ramp relative to the shift start: [s, bar].
    pub on_coming: Vec<[f64; 2]>,
    /// No upshift within this time after the previous one ended, s.
    #[serde(default = "default_settle")]
    pub settle: f64,
}

/// The upshift speeds of a [`Controller`].
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum UpshiftRpm {
    /// The same engine speed for every upshift.
    One(f64),
    /// One engine speed per upshift.
    PerGear(Vec<f64>),
}

impl UpshiftRpm {
    /// The engine speed that triggers the upshift out of `order[i]`.
    pub fn at(&self, i: usize) -> f64 {
        match self {
            UpshiftRpm::One(v) => *v,
            UpshiftRpm::PerGear(v) => v.get(i).copied().unwrap_or(f64::INFINITY),
        }
    }
}

fn default_period() -> f64 {
    0.01
}

fn default_settle() -> f64 {
    0.5
}

impl Scenario {
    /// Parses and validates a scenario; `file` names it in errors.
    pub fn from_toml(file: &str, text: &str) -> Result<Scenario, ScenarioError> {
        let err = |message: String| ScenarioError {
            file: file.to_string(),
            message,
        };
        let scenario: Scenario =
            toml::from_str(text).map_err(|e| err(describe_toml_error(text, &e)))?;
        scenario.validate().map_err(err)?;
        Ok(scenario)
    }

    /// A built-in scenario by name.
    pub fn built_in(name: &str) -> Result<Scenario, ScenarioError> {
        match BUILT_IN.iter().find(|(n, _)| *n == name) {
            Some((n, text)) => Scenario::from_toml(&format!("scenario `{n}`"), text),
            None => Err(ScenarioError {
                file: format!("scenario `{name}`"),
                message: format!(
                    "no such built-in scenario; expected one of {}",
                    BUILT_IN
                        .iter()
                        .map(|(n, _)| format!("`{n}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            }),
        }
    }

    fn validate(&self) -> Result<(), String> {
        positive("duration", self.duration)?;
        positive("sample_interval", self.sample_interval)?;
        positive("solver.rtol", self.solver.rtol)?;
        positive("solver.atol", self.solver.atol)?;
        if !["rodas4", "rodas5p", "ros34pw2"].contains(&self.solver.method.as_str()) {
            return Err(format!(
                "key `solver.method`: expected \"rodas4\", \"rodas5p\" or \"ros34pw2\", found \"{}\"",
                self.solver.method
            ));
        }
        if let Some(rpm) = self.initial.engine_rpm {
            positive("initial.engine_rpm", rpm)?;
        }
        if !(self.initial.vehicle_kmh >= 0.0 && self.initial.vehicle_kmh.is_finite()) {
            return Err("key `initial.vehicle_kmh`: expected a speed ≥ 0".into());
        }
        profile_points("throttle", &self.throttle, 0.0, 1.0)?;
        for (name, points) in &self.pressure {
            profile_points(&format!("pressure.{name}"), points, 0.0, 1000.0)?;
        }
        if let Some(c) = &self.controller {
            positive("controller.period", c.period)?;
            match &c.upshift_rpm {
                UpshiftRpm::One(v) => positive("controller.upshift_rpm", *v)?,
                UpshiftRpm::PerGear(v) => {
                    if v.len() + 1 != c.order.len() {
                        return Err(format!(
                            "key `controller.upshift_rpm`: expected one speed per upshift ({}), found {}",
                            c.order.len().saturating_sub(1),
                            v.len()
                        ));
                    }
                    for &r in v {
                        positive("controller.upshift_rpm", r)?;
                    }
                }
            }
            profile_points("controller.off_going", &c.off_going, 0.0, 1000.0)?;
            profile_points("controller.on_coming", &c.on_coming, 0.0, 1000.0)?;
            if !c.order.contains(&c.top_gear) {
                return Err(format!(
                    "key `controller.top_gear`: \"{}\" is not in `controller.order`",
                    c.top_gear
                ));
            }
            if self.initial.gear.is_none() {
                return Err("key `initial.gear`: a controller needs the gear it starts in".into());
            }
        }
        Ok(())
    }
}

fn positive(key: &str, v: f64) -> Result<(), String> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "key `{key}`: expected a positive number, found {v}"
        ))
    }
}

fn profile_points(key: &str, points: &[[f64; 2]], lo: f64, hi: f64) -> Result<(), String> {
    for (i, p) in points.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(format!("key `{key}`: point {} is not finite", i + 1));
        }
        if p[1] < lo || p[1] > hi {
            return Err(format!(
                "key `{key}`: point {} has value {}, expected {lo} to {hi}",
                i + 1,
                p[1]
            ));
        }
        if i > 0 && p[0] < points[i - 1][0] {
            return Err(format!(
                "key `{key}`: times must not decrease (point {} at {} s)",
                i + 1,
                p[0]
            ));
        }
    }
    Ok(())
}

/// `line L, column C: message` for a TOML error (toml reports the key).
fn describe_toml_error(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim().to_string();
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            format!("line {line}, column {col}: {msg}")
        }
        None => msg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_scenarios_parse() {
        for (name, _) in BUILT_IN {
            Scenario::built_in(name).unwrap_or_else(|e| panic!("{e}"));
        }
    }

    #[test]
    fn unknown_key_names_file_line_and_key() {
        let e = Scenario::from_toml(
            "s.toml",
            "name = \"x\"\nduration = 1\nspeed = 3\n[initial]\nengaged = []\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("s.toml: line 3"), "{e}");
        assert!(e.contains("speed"), "{e}");
    }

    #[test]
    fn wrong_type_is_reported_with_the_key() {
        let e = Scenario::from_toml(
            "s.toml",
            "name = \"x\"\nduration = \"long\"\n[initial]\nengaged = []\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 2"), "{e}");
    }

    #[test]
    fn negative_duration_is_rejected() {
        let e = Scenario::from_toml(
            "s.toml",
            "name = \"x\"\nduration = -1\n[initial]\nengaged = []\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("`duration`") && e.contains("positive"), "{e}");
    }
}
