//! Scenarios as data: what the driver does (throttle, commanded pressures, a
//! shift schedule) and how the run is integrated. Shipped scenarios live in
//! `scenarios/*.toml` and are embedded, so `--scenario take-off` works from
//! any directory; a user's own file is read the same way.
//!
//! A scenario names the model's shift elements, gears and inputs; it is
//! checked against a model when it is run (`orrery::sim::simulate`), and
//! every name that does not fit is an error listing the model's names. The
//! `run-up` scenario is generated for any model from its gears table
//! ([`Scenario::run_up`]).

use super::metrics::MetricOptions;
use super::plan::{self, GearTable, RPM};
use orrery_compiler::topology::Topology;
use serde::Deserialize;
use std::collections::BTreeMap;

/// The scenarios shipped with orrery: (name, TOML text). The first three are
/// the nine-speed vehicle's; `simpson-1-2-3` is the Simpson rig's.
pub const BUILT_IN: [(&str, &str); 4] = [
    ("take-off", include_str!("../../scenarios/take-off.toml")),
    ("shift-4-5", include_str!("../../scenarios/shift-4-5.toml")),
    (
        "full-throttle",
        include_str!("../../scenarios/full-throttle.toml"),
    ),
    (
        "simpson-1-2-3",
        include_str!("../../scenarios/simpson-1-2-3.toml"),
    ),
];

/// The name of the scenario generated for any model ([`Scenario::run_up`]).
pub const RUN_UP: &str = "run-up";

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
    /// Profiles of any model input by its name (`throttle`, `p_cmd_C1`, …):
    /// [time s, value in the input's SI unit]. Overrides `throttle` and
    /// `pressure` for the inputs it names.
    #[serde(default)]
    pub inputs: BTreeMap<String, Vec<[f64; 2]>>,
    /// An automatic shift controller (optional).
    pub controller: Option<Controller>,
    /// Settings of the shift-quality metrics (`[metrics]`: the
    /// synchronisation threshold and the elements' friction areas); see
    /// [`super::metrics`].
    #[serde(default)]
    pub metrics: MetricOptions,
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

/// The initial state: the member speeds that the engaged elements and the
/// gear sets allow, fixed by an input speed and/or an output (or vehicle)
/// speed; the output (vehicle) is at rest unless one of them says otherwise.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Shift elements engaged (locked at their initial pressure) at t = 0;
    /// default: the elements of `gear`.
    pub engaged: Option<Vec<String>>,
    /// Initial pressure of the engaged elements, bar.
    #[serde(default = "default_engaged_pressure")]
    pub engaged_pressure_bar: f64,
    /// Input (engine) speed, rpm. `engine_rpm` is the same key.
    #[serde(alias = "engine_rpm")]
    pub input_rpm: Option<f64>,
    /// Speed of the (first) output member, rpm.
    pub output_rpm: Option<f64>,
    /// Vehicle speed, km/h (models with a vehicle).
    pub vehicle_kmh: Option<f64>,
    /// The gear of the table the gearbox is in (`1`, `4`, …): the engaged
    /// elements when `engaged` is not given, and where a controller starts.
    pub gear: Option<String>,
}

fn default_engaged_pressure() -> f64 {
    20.0
}

/// Shift controller derived from the model's gears table: called every
/// `period`, it changes gear along `order` by a speed schedule (upshifts
/// when the input or output speed passes `upshift_rpm` /
/// `upshift_output_rpm`, downshifts when it falls below `downshift_rpm` /
/// `downshift_output_rpm`), or at the times of `command`. Each change
/// releases the off-going and applies the on-coming elements the table
/// implies (a change that swaps several elements goes through intermediate
/// gears). Upshifts overlap the two (torque phase) and then raise the
/// on-coming one to full pressure (inertia phase); downshifts (coast or
/// kick-down) use the downshift ramps.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// Control period, s.
    #[serde(default = "default_period")]
    pub period: f64,
    /// Run up through every forward gear: `order` defaults to the table's
    /// forward gears by ratio, `top_gear` to the last of them, and the
    /// upshift speeds to defaults from the model's ratios and engine
    /// (`orrery::sim::plan::default_upshift_speeds`).
    #[serde(default)]
    pub run_up: bool,
    /// Input speed that triggers an upshift, rpm: one number for every
    /// gear pair, or one per pair (`order[i]` → `order[i+1]`).
    pub upshift_rpm: Option<UpshiftRpm>,
    /// Output speed that triggers an upshift, rpm (instead of
    /// `upshift_rpm`).
    pub upshift_output_rpm: Option<UpshiftRpm>,
    /// Input speed below which the controller shifts down from `order[i+1]`
    /// to `order[i]`, rpm (coast or kick-down).
    pub downshift_rpm: Option<UpshiftRpm>,
    /// Output speed below which the controller shifts down, rpm.
    pub downshift_output_rpm: Option<UpshiftRpm>,
    /// Highest gear to shift into (default: the last of `order`).
    pub top_gear: Option<String>,
    /// Gear order, lowest first (default: the table's forward gears by
    /// ratio).
    pub order: Option<Vec<String>>,
    /// Off-going pressure ramp of an upshift, relative to its start: [s, bar].
    #[serde(default = "default_off_going")]
    pub off_going: Vec<[f64; 2]>,
    /// On-coming pressure ramp of an upshift, relative to its start: [s, bar].
    #[serde(default = "default_on_coming")]
    pub on_coming: Vec<[f64; 2]>,
    /// Off-going ramp of a downshift: released first, so the input can speed
    /// up towards the lower gear.
    #[serde(default = "default_down_off_going")]
    pub down_off_going: Vec<[f64; 2]>,
    /// On-coming ramp of a downshift.
    #[serde(default = "default_down_on_coming")]
    pub down_on_coming: Vec<[f64; 2]>,
    /// No scheduled shift within this time after the previous one ended, s.
    #[serde(default = "default_settle")]
    pub settle: f64,
    /// Gear commands at given times (instead of a speed schedule): the
    /// controller changes to `gear` at `t`, through intermediate gears if
    /// the table needs them.
    #[serde(default, rename = "command")]
    pub commands: Vec<GearCommand>,
}

/// A gear command of a [`Controller`]: `[[controller.command]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearCommand {
    /// Time, s.
    pub t: f64,
    /// The gear to change to.
    pub gear: String,
}

/// The speeds of a [`Controller`]'s schedule.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum UpshiftRpm {
    /// The same speed for every gear pair.
    One(f64),
    /// One speed per gear pair.
    PerGear(Vec<f64>),
}

impl UpshiftRpm {
    /// The speed of gear pair `i` (`order[i]` → `order[i+1]`).
    pub fn at(&self, i: usize) -> f64 {
        match self {
            UpshiftRpm::One(v) => *v,
            UpshiftRpm::PerGear(v) => v.get(i).copied().unwrap_or(f64::INFINITY),
        }
    }

    fn values(&self) -> Vec<f64> {
        match self {
            UpshiftRpm::One(v) => vec![*v],
            UpshiftRpm::PerGear(v) => v.clone(),
        }
    }
}

fn default_off_going() -> Vec<[f64; 2]> {
    vec![[0.0, 20.0], [0.1, 6.0], [0.4, 0.0]]
}

fn default_on_coming() -> Vec<[f64; 2]> {
    vec![[0.05, 0.0], [0.1, 2.0], [0.4, 10.0], [0.9, 20.0]]
}

fn default_down_off_going() -> Vec<[f64; 2]> {
    vec![[0.0, 20.0], [0.05, 4.0], [0.25, 0.0]]
}

fn default_down_on_coming() -> Vec<[f64; 2]> {
    vec![[0.1, 0.0], [0.15, 2.0], [0.4, 10.0], [0.8, 20.0]]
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

    /// Checks what does not depend on the model: every number finite and in
    /// range (durations and tolerances > 0, throttle in [0, 1], pressures
    /// 0…1000 bar, speeds, times), the keys that exclude each other. Returns
    /// the message naming the key. [`Scenario::from_toml`] calls it, and so
    /// does `orrery::sim::simulate`, so a scenario built or changed in code
    /// (its fields are public) is checked like a file.
    pub fn validate(&self) -> Result<(), String> {
        positive("duration", self.duration)?;
        positive("sample_interval", self.sample_interval)?;
        at_most_per_run(
            "sample_interval",
            self.duration,
            self.sample_interval,
            MAX_SAMPLES,
            "samples",
        )?;
        positive(
            "metrics.sync_threshold_rpm",
            self.metrics.sync_threshold_rpm,
        )?;
        for (name, &area) in &self.metrics.friction_area_m2 {
            positive(&format!("metrics.friction_area_m2.{name}"), area)?;
        }
        tolerance("solver.rtol", self.solver.rtol)?;
        tolerance("solver.atol", self.solver.atol)?;
        if !["rodas4", "rodas5p", "ros34pw2"].contains(&self.solver.method.as_str()) {
            return Err(format!(
                "key `solver.method`: expected \"rodas4\", \"rodas5p\" or \"ros34pw2\", found \"{}\"",
                self.solver.method
            ));
        }
        if let Some(rpm) = self.initial.input_rpm {
            non_negative("initial.input_rpm", rpm)?;
        }
        if let Some(rpm) = self.initial.output_rpm
            && !rpm.is_finite()
        {
            return Err(format!(
                "key `initial.output_rpm`: expected a finite speed, found {rpm}"
            ));
        }
        if let Some(v) = self.initial.vehicle_kmh
            && !(v >= 0.0 && v.is_finite())
        {
            return Err("key `initial.vehicle_kmh`: expected a speed ≥ 0".into());
        }
        if self.initial.output_rpm.is_some() && self.initial.vehicle_kmh.is_some() {
            return Err(
                "keys `initial.output_rpm` and `initial.vehicle_kmh`: give one of them (both fix the output speed)"
                    .into(),
            );
        }
        if self.initial.engaged.is_none() && self.initial.gear.is_none() {
            return Err(
                "key `initial.engaged`: expected the engaged shift elements, or `initial.gear`"
                    .into(),
            );
        }
        non_negative(
            "initial.engaged_pressure_bar",
            self.initial.engaged_pressure_bar,
        )?;
        profile_points("throttle", &self.throttle, 0.0, 1.0)?;
        for (name, points) in &self.pressure {
            profile_points(&format!("pressure.{name}"), points, 0.0, 1000.0)?;
        }
        for (name, points) in &self.inputs {
            profile_points(&format!("inputs.{name}"), points, f64::MIN, f64::MAX)?;
        }
        if let Some(c) = &self.controller {
            positive("controller.period", c.period)?;
            at_most_per_run(
                "controller.period",
                self.duration,
                c.period,
                MAX_CONTROL_PERIODS,
                "control periods",
            )?;
            non_negative("controller.settle", c.settle)?;
            let pairs = c.order.as_ref().map(|o| o.len().saturating_sub(1));
            for (key, speeds) in [
                ("upshift_rpm", &c.upshift_rpm),
                ("upshift_output_rpm", &c.upshift_output_rpm),
                ("downshift_rpm", &c.downshift_rpm),
                ("downshift_output_rpm", &c.downshift_output_rpm),
            ] {
                let Some(speeds) = speeds else { continue };
                let key = format!("controller.{key}");
                if let (UpshiftRpm::PerGear(v), Some(pairs)) = (speeds, pairs)
                    && v.len() != pairs
                {
                    return Err(format!(
                        "key `{key}`: expected one speed per gear pair of `controller.order` ({pairs}), found {}",
                        v.len()
                    ));
                }
                for r in speeds.values() {
                    positive(&key, r)?;
                }
            }
            if c.upshift_rpm.is_some() && c.upshift_output_rpm.is_some() {
                return Err("keys `controller.upshift_rpm` and `controller.upshift_output_rpm`: give one schedule".into());
            }
            if c.downshift_rpm.is_some() && c.downshift_output_rpm.is_some() {
                return Err("keys `controller.downshift_rpm` and `controller.downshift_output_rpm`: give one schedule".into());
            }
            let scheduled = c.upshift_rpm.is_some()
                || c.upshift_output_rpm.is_some()
                || c.downshift_rpm.is_some()
                || c.downshift_output_rpm.is_some();
            if !c.commands.is_empty() && (scheduled || c.run_up) {
                return Err("key `controller.command`: gear commands replace the speed schedule; leave out the `*shift_rpm` keys and `run_up`".into());
            }
            for (i, cmd) in c.commands.iter().enumerate() {
                if !(cmd.t >= 0.0 && cmd.t.is_finite()) {
                    return Err(format!(
                        "key `controller.command`: command {} has time {}, expected a time ≥ 0",
                        i + 1,
                        cmd.t
                    ));
                }
                if i > 0 && cmd.t < c.commands[i - 1].t {
                    return Err(format!(
                        "key `controller.command`: times must not decrease (command {} at {} s)",
                        i + 1,
                        cmd.t
                    ));
                }
            }
            for (key, ramp) in [
                ("off_going", &c.off_going),
                ("on_coming", &c.on_coming),
                ("down_off_going", &c.down_off_going),
                ("down_on_coming", &c.down_on_coming),
            ] {
                let key = format!("controller.{key}");
                if ramp.is_empty() {
                    return Err(format!("key `{key}`: expected at least one [s, bar] point"));
                }
                profile_points(&key, ramp, 0.0, 1000.0)?;
            }
            if let (Some(top), Some(order)) = (&c.top_gear, &c.order)
                && !order.contains(top)
            {
                return Err(format!(
                    "key `controller.top_gear`: \"{top}\" is not in `controller.order`"
                ));
            }
            if self.initial.gear.is_none() {
                return Err("key `initial.gear`: a controller needs the gear it starts in".into());
            }
        }
        Ok(())
    }

    /// The scenario that runs any model up through every forward gear of its
    /// table at full throttle: it starts locked in the lowest forward gear at
    /// [`plan::launch_speed`] and upshifts at the default speeds of
    /// [`plan::default_upshift_speeds`] (the engine's power peak, or below
    /// what the load lets a gear reach), then holds the top gear for two
    /// seconds. Its duration is the rigid-gear estimate of
    /// [`plan::run_up_time`] with a margin.
    pub fn run_up(topo: &Topology) -> Result<Scenario, ScenarioError> {
        let err = |message: String| ScenarioError {
            file: format!("scenario `{RUN_UP}` for model `{}`", topo.name),
            message,
        };
        let table = GearTable::new(topo);
        let order = table.forward();
        if order.is_empty() {
            return Err(err(format!(
                "the gears table of `{}` has no forward gear (gears: {})",
                topo.name,
                table.list()
            )));
        }
        let start = plan::launch_speed(topo).ok_or_else(|| {
            err(format!(
                "model `{}` has no engine with a full-load curve to run up with",
                topo.name
            ))
        })?;
        let ups = plan::default_upshift_speeds(topo, &table, &order).map_err(err)?;
        let controller = Controller {
            period: default_period(),
            run_up: true,
            off_going: default_off_going(),
            on_coming: default_on_coming(),
            down_off_going: default_down_off_going(),
            down_on_coming: default_down_on_coming(),
            settle: 0.3,
            ..Controller::default()
        };
        let per_shift = controller.on_coming.last().map_or(0.0, |p| p[0]) + controller.settle;
        let hold = 2.0;
        let run =
            plan::run_up_time(topo, &table, &order, &ups, start, per_shift).ok_or_else(|| {
                err(format!(
                    "model `{}`: a forward gear cannot reach its upshift speed at full throttle",
                    topo.name
                ))
            })?;
        let duration = (1.3 * run + hold).ceil();
        let sample_interval = (duration / 5000.0).clamp(1e-3, 1e-2);
        let first = table.names[order[0]].clone();
        Ok(Scenario {
            name: RUN_UP.into(),
            description: format!(
                "Full throttle from {:.0} rpm in gear {first}, upshifts through every forward gear ({}) at the default speeds",
                start / RPM,
                order
                    .iter()
                    .map(|&g| table.names[g].as_str())
                    .collect::<Vec<_>>()
                    .join(" → ")
            ),
            duration,
            sample_interval,
            solver: Solver::default(),
            initial: Initial {
                engaged: None,
                engaged_pressure_bar: default_engaged_pressure(),
                input_rpm: Some(start / RPM),
                output_rpm: None,
                vehicle_kmh: None,
                gear: Some(first),
            },
            throttle: vec![[0.0, 1.0]],
            pressure: BTreeMap::new(),
            inputs: BTreeMap::new(),
            controller: Some(controller),
            metrics: MetricOptions::default(),
        })
    }
}

fn non_negative(key: &str, v: f64) -> Result<(), String> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(format!("key `{key}`: expected a number ≥ 0, found {v}"))
    }
}

/// The most result samples one run may record (duration / sample_interval):
/// a million samples of a model's ~100 columns are already about 1 GB. A
/// tiny interval (the fuzzer's `sample_interval = 1e-12`) otherwise sampled
/// until memory ran out instead of being refused.
const MAX_SAMPLES: f64 = 1e6;

/// The most controller periods one run may have (duration / period): each
/// ends an integration step, so a tiny period (`period = 1e-12`) made a
/// 2 ms run take hours instead of being refused.
const MAX_CONTROL_PERIODS: f64 = 1e6;

/// `duration / step` within `max` (`what`: the things counted, for the message).
fn at_most_per_run(
    key: &str,
    duration: f64,
    step: f64,
    max: f64,
    what: &str,
) -> Result<(), String> {
    let count = duration / step;
    if count <= max {
        Ok(())
    } else {
        Err(format!(
            "key `{key}`: {step} s over the duration of {duration} s is {count:.3e} {what}; \
             at most {max:.0e} (a larger `{key}` or a shorter `duration`)"
        ))
    }
}

fn tolerance(key: &str, v: f64) -> Result<(), String> {
    use orrery_runtime::MIN_TOLERANCE;
    if v >= MIN_TOLERANCE && v.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "key `{key}`: expected a tolerance ≥ {MIN_TOLERANCE:e}, found {v} \
             (below it round-off exceeds the error bound and the step size collapses)"
        ))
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

    fn topo(source: &str) -> Topology {
        orrery_compiler::compile_str(source)
            .unwrap_or_else(|e| panic!("{}", e.render("model", source)))
            .topology
    }

    #[test]
    fn engine_rpm_is_input_rpm_and_gear_alone_is_an_initial_state() {
        let s = Scenario::from_toml(
            "s.toml",
            "name = \"x\"\nduration = 1\n[initial]\ngear = \"2\"\nengine_rpm = 1500\n",
        )
        .unwrap();
        assert_eq!(s.initial.input_rpm, Some(1500.0));
        assert_eq!(s.initial.engaged, None);
        let e = Scenario::from_toml("s.toml", "name = \"x\"\nduration = 1\n[initial]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`initial.engaged`") && e.contains("`initial.gear`"),
            "{e}"
        );
    }

    #[test]
    fn output_and_vehicle_speed_together_are_rejected() {
        let e = Scenario::from_toml(
            "s.toml",
            "name = \"x\"\nduration = 1\n[initial]\ngear = \"1\"\noutput_rpm = 10\nvehicle_kmh = 5\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("`initial.output_rpm`") && e.contains("`initial.vehicle_kmh`"),
            "{e}"
        );
    }

    #[test]
    fn commands_and_a_speed_schedule_exclude_each_other() {
        let head = "name = \"x\"\nduration = 1\n[initial]\ngear = \"1\"\n[controller]\n";
        let ok = format!("{head}[[controller.command]]\nt = 0.5\ngear = \"3\"\n");
        let s = Scenario::from_toml("s.toml", &ok).unwrap();
        let c = s.controller.unwrap();
        assert_eq!((c.commands[0].t, c.commands[0].gear.as_str()), (0.5, "3"));
        assert_eq!(c.off_going, default_off_going());
        let both =
            format!("{head}upshift_rpm = 3000\n[[controller.command]]\nt = 0.5\ngear = \"3\"\n");
        let e = Scenario::from_toml("s.toml", &both)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`controller.command`"), "{e}");
        let per_pair = format!("{head}order = [\"1\", \"2\", \"3\"]\nupshift_rpm = [3000]\n");
        let e = Scenario::from_toml("s.toml", &per_pair)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`controller.upshift_rpm`") && e.contains("(2)"),
            "{e}"
        );
    }

    #[test]
    fn run_up_starts_in_the_lowest_forward_gear_and_lasts_long_enough() {
        let fixture = topo(include_str!("../../tests/fixtures/lepelletier.gear"));
        let s = Scenario::run_up(&fixture).unwrap();
        assert_eq!(s.name, RUN_UP);
        assert_eq!(s.initial.gear.as_deref(), Some("1"));
        assert!(s.controller.as_ref().is_some_and(|c| c.run_up));
        assert_eq!(s.throttle, vec![[0.0, 1.0]]);
        // The upshift ramps of five shifts alone take 5 × (0.9 + 0.3) s.
        assert!(
            s.duration >= 6.0 + 2.0 && s.duration < 120.0,
            "{}",
            s.duration
        );
        s.validate().unwrap();
        let nine = Scenario::run_up(&topo(crate::models::NINE_SPEED_SOURCE)).unwrap();
        assert!(
            nine.duration > 30.0,
            "a 3.5 t vehicle through nine gears: {}",
            nine.duration
        );
    }

    #[test]
    fn run_up_needs_an_engine_and_forward_gears() {
        let source = "pub model NoEngine;
            input member inp { inertia: 0.05 }
            member sun { inertia: 0.01 }
            output member out { inertia: 0.1 }
            member ring { inertia: 0.02 }
            gearset G: simple { sun: sun, carrier: out, ring: ring, teeth: 30 / 70 }
            friction wet { curve: [0 => 0.10, 2 => 0.12], sigma0: 3000 }
            clutch C1 from inp to sun { friction: wet, plates: 6, radius: 0.08, piston: 0.01, spring: 1000 }
            brake B1 on ring { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }
            load drag on out { viscous: 0.5 }
            gears { 1: C1 B1 }";
        let e = Scenario::run_up(&topo(source)).unwrap_err().to_string();
        assert!(e.contains("NoEngine") && e.contains("no engine"), "{e}");
    }
}
