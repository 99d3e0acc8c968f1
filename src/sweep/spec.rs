//! The sweep file and its runs: loading and checking a sweep (everything
//! that can be checked before the first run is checked here, so a typo
//! costs no simulation time), the point of every run, and running a run
//! into its [`Row`].

use super::apply::Path as TreePath;
use super::row::{Column, Kind, Row, Value};
use super::sample;
use crate::catalog::{self, WithModel, with_sim_model};
use crate::runtime::model::{Bound, ParamId};
use crate::sim::metrics::{self, MetricOptions};
use crate::sim::{Results, Scenario, SimError, simulate};
use rayon::prelude::*;
use serde::Deserialize;
use std::cell::RefCell;
use std::hash::Hasher;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::rc::Rc;

/// A sweep that could not be loaded: the file, the key or line, and what
/// was expected.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct SweepError {
    /// The sweep file (or what it names: model, scenario).
    pub file: String,
    /// What is wrong.
    pub message: String,
}

/// The sweep file as written (checked further in [`Sweep::from_toml`]).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    name: String,
    #[serde(default)]
    description: String,
    model: String,
    scenario: String,
    sampling: RawSampling,
    #[serde(default)]
    metrics: RawMetrics,
    #[serde(default)]
    vary: Vec<RawVary>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSampling {
    kind: String,
    samples: Option<u64>,
    seed: Option<u64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawMetrics {
    shifts: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVary {
    name: String,
    values: Option<Vec<f64>>,
    from: Option<f64>,
    to: Option<f64>,
    steps: Option<u64>,
    min: Option<f64>,
    max: Option<f64>,
    scenario: Option<String>,
    param: Option<String>,
    offset: Option<f64>,
    scale: Option<f64>,
    set: Option<Vec<RawTarget>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTarget {
    scenario: Option<String>,
    param: Option<String>,
    offset: Option<f64>,
    scale: Option<f64>,
}

/// What a varied quantity sets: `offset + scale · x`.
#[derive(Clone, Debug)]
struct Target {
    place: Place,
    offset: f64,
    scale: f64,
}

#[derive(Clone, Debug)]
enum Place {
    Scenario(TreePath),
    Param(ParamId),
}

impl Target {
    fn value(&self, x: f64) -> f64 {
        self.offset + self.scale * x
    }
}

/// A varied quantity: its column name and what it sets.
#[derive(Clone, Debug)]
struct Varied {
    name: String,
    targets: Vec<Target>,
}

/// How the points were chosen (for `grid_shape`).
#[derive(Clone, Debug, PartialEq)]
enum Sampling {
    Grid(Vec<usize>),
    List,
    LatinHypercube,
}

/// A loaded sweep: its runs are numbered 0..len().
///
/// `Send + Sync`: runs of one sweep may run on many threads at once
/// ([`Sweep::run_many`]). A compiled [`catalog::Model`] is neither (its
/// syntax tree holds `proc_macro2` spans), so the sweep keeps the model's
/// source and each thread compiles it once ([`with_model`]).
pub struct Sweep {
    file: String,
    name: String,
    description: String,
    model: ModelSource,
    scenario_file: String,
    base: toml::Table,
    varied: Vec<Varied>,
    sampling: Sampling,
    points: Vec<Vec<f64>>,
    shifts: usize,
    metric_names: Vec<String>,
    columns: Vec<Column>,
    fingerprint: String,
}

/// Column names every sweep has besides the varied quantities and metrics.
const FIXED: [&str; 4] = ["run", "status", "error", "steps"];

/// What the loader needs to know of the model's runtime description.
struct ModelFacts {
    params: Vec<(String, ParamId, Bound)>,
    elements: Vec<String>,
}

struct Facts;

impl WithModel for Facts {
    type Output = ModelFacts;
    fn run<M: crate::runtime::Model + Clone + Send>(self, model: &M) -> ModelFacts {
        let d = model.description();
        ModelFacts {
            params: d
                .params
                .iter()
                .filter_map(|p| {
                    let name = p.name.as_ref();
                    d.param(name)
                        .map(|id| (name.to_string(), id, d.param_bound(id)))
                })
                .collect(),
            elements: d
                .shift_elements
                .iter()
                .map(|e| e.name.as_ref().to_string())
                .collect(),
        }
    }
}

/// One run's simulation: its own copy of the model with the run's
/// parameters set.
struct RunJob<'a> {
    scenario: &'a Scenario,
    params: &'a [(ParamId, f64)],
}

impl WithModel for RunJob<'_> {
    type Output = Result<Results, SimError>;
    fn run<M: crate::runtime::Model + Clone + Send>(self, model: &M) -> Self::Output {
        let mut model = model.clone();
        for &(p, v) in self.params {
            model.set_param(p, v);
        }
        simulate(&model, self.scenario, &mut |_| {})
    }
}

impl Sweep {
    /// Reads and checks a sweep file (paths in it are relative to its directory).
    pub fn from_file(path: &Path) -> Result<Sweep, SweepError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SweepError {
            file: file.clone(),
            message: format!("cannot read the sweep file: {e}"),
        })?;
        let base_dir = path.parent().unwrap_or_else(|| Path::new("."));
        Sweep::from_toml(&file, &text, base_dir)
    }

    /// Parses a sweep from text; `file` names it in errors, `base_dir` resolves relative paths.
    pub fn from_toml(file: &str, text: &str, base_dir: &Path) -> Result<Sweep, SweepError> {
        let err = |message: String| SweepError {
            file: file.to_string(),
            message,
        };
        let raw: RawSweep = toml::from_str(text).map_err(|e| err(describe_toml_error(text, &e)))?;
        if raw.name.trim().is_empty() {
            return Err(err("key `name`: expected a name for the sweep".into()));
        }
        let (compiled, model) = load_model(file, base_dir, &raw.model)?;
        let (scenario_file, scenario_text) = load_scenario_text(file, base_dir, &raw.scenario)?;
        let base: toml::Table = toml::from_str(&scenario_text).map_err(|e| SweepError {
            file: scenario_file.clone(),
            message: describe_toml_error(&scenario_text, &e),
        })?;
        // The base scenario must load on its own: otherwise every run fails.
        Scenario::from_toml(&scenario_file, &scenario_text).map_err(|e| SweepError {
            file: e.file,
            message: e.message,
        })?;
        let facts = with_sim_model(&compiled, Facts);
        drop(compiled);

        let shifts = match raw.metrics.shifts {
            None => 1,
            Some(n) if n <= 1000 => n as usize,
            Some(n) => {
                return Err(err(format!(
                    "key `metrics.shifts`: expected at most 1000 shifts, found {n}"
                )));
            }
        };

        if raw.vary.is_empty() {
            return Err(err(
                "key `vary`: expected at least one `[[vary]]` table (a quantity to vary)".into(),
            ));
        }
        let metric_names = metrics::metric_names(&facts.elements);
        let mut varied = Vec::new();
        for (i, v) in raw.vary.iter().enumerate() {
            let here = format!("`[[vary]]` #{} (`{}`)", i + 1, v.name);
            if v.name.trim().is_empty() {
                return Err(err(format!(
                    "`[[vary]]` #{}, key `name`: expected a column name",
                    i + 1
                )));
            }
            if varied.iter().any(|o: &Varied| o.name == v.name)
                || FIXED.contains(&v.name.as_str())
                || metric_column(&v.name, shifts, &metric_names)
            {
                return Err(err(format!(
                    "{here}, key `name`: `{}` is already a column of the sweep; expected another name",
                    v.name
                )));
            }
            let targets = targets_of(v, &here, &base, &facts).map_err(err)?;
            varied.push(Varied {
                name: v.name.clone(),
                targets,
            });
        }

        let (sampling, points) = points_of(&raw).map_err(err)?;
        // Every parameter value of every run is known now: check the bounds.
        for (point_index, point) in points.iter().enumerate() {
            for (j, v) in varied.iter().enumerate() {
                for t in &v.targets {
                    if let Place::Param(p) = t.place {
                        let (pname, _, bound) = facts
                            .params
                            .iter()
                            .find(|(_, id, _)| *id == p)
                            .expect("the target's parameter came from this list");
                        let value = t.value(point[j]);
                        if !bound.admits(value) {
                            return Err(err(format!(
                                "`[[vary]]` #{} (`{}`), key `param`: run {point_index} sets `{pname}` = {value} (x = {}), but it must be {}",
                                j + 1,
                                v.name,
                                point[j],
                                bound.requirement()
                            )));
                        }
                    }
                }
            }
        }

        let mut columns = vec![column("run", Kind::Int)];
        columns.extend(varied.iter().map(|v| column(&v.name, Kind::Float)));
        columns.push(column("status", Kind::Text));
        columns.push(column("error", Kind::Text));
        columns.push(column("steps", Kind::Int));
        for k in 1..=shifts {
            columns.extend(
                metric_names
                    .iter()
                    .map(|n| column(&format!("s{k}_{n}"), Kind::Float)),
            );
        }

        let fingerprint = fingerprint_of(&[text, &model.source, &scenario_text]);
        Ok(Sweep {
            file: file.to_string(),
            name: raw.name,
            description: raw.description,
            model,
            scenario_file,
            base,
            varied,
            sampling,
            points,
            shifts,
            metric_names,
            columns,
            fingerprint,
        })
    }

    /// The sweep's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The sweep's description (empty if the file has none).
    pub fn description(&self) -> &str {
        &self.description
    }

    /// The file it was loaded from, as named in messages.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The name of the model every run simulates (`nine-speed`, or the
    /// declared name of a `.gear` file's model).
    pub fn model_name(&self) -> &str {
        &self.model.name
    }

    /// Where the model came from (`built-in model `nine-speed``, a path).
    pub fn model_origin(&self) -> &str {
        &self.model.origin
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether it has no runs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The columns of every row (`run`, the varied quantities, `status`, `error`, `steps`, metrics).
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// Names of the varied quantities, in file order.
    pub fn varied(&self) -> Vec<String> {
        self.varied.iter().map(|v| v.name.clone()).collect()
    }

    /// The values `x` of the varied quantities of run `index` (file order),
    /// `None` past the last run: where a run sits in the sweep without
    /// running it.
    pub fn point(&self, index: usize) -> Option<&[f64]> {
        self.points.get(index).map(Vec::as_slice)
    }

    /// For a full grid: the number of values of each varied quantity (heat maps).
    /// Runs are numbered row-major, the last quantity fastest.
    pub fn grid_shape(&self) -> Option<Vec<usize>> {
        match &self.sampling {
            Sampling::Grid(shape) => Some(shape.clone()),
            Sampling::List | Sampling::LatinHypercube => None,
        }
    }

    /// A digest of everything that decides the rows (sweep, model and scenario text).
    pub fn fingerprint(&self) -> String {
        self.fingerprint.clone()
    }

    /// The scenario of run `index`: the base scenario with the run's values
    /// set. An error (a varied value the scenario refuses, such as a
    /// pressure out of range or profile times out of order) names the
    /// scenario file and key.
    pub fn scenario(&self, index: usize) -> Result<Scenario, SweepError> {
        let point = self.point(index).ok_or_else(|| SweepError {
            file: self.file.clone(),
            message: format!("no run {index}: the sweep has {} runs", self.len()),
        })?;
        let err = |message: String| SweepError {
            file: self.scenario_file.clone(),
            message,
        };
        let mut tree = self.base.clone();
        for (v, &x) in self.varied.iter().zip(point) {
            for t in &v.targets {
                if let Place::Scenario(path) = &t.place {
                    path.set(&mut tree, t.value(x))
                        .map_err(|m| err(format!("key `{path}`: {m}")))?;
                }
            }
        }
        let scenario: Scenario = toml::Value::Table(tree)
            .try_into()
            .map_err(|e: toml::de::Error| err(e.message().trim().to_string()))?;
        scenario.validate().map_err(err)?;
        Ok(scenario)
    }

    /// The scenario's `[metrics]` options of a run (default when it has none).
    fn metric_options(&self, index: usize) -> MetricOptions {
        // Read from the value tree, so the options are the run's even
        // where a varied quantity sets one of them.
        let mut tree = self.base.clone();
        if let Some(point) = self.point(index) {
            for (v, &x) in self.varied.iter().zip(point) {
                for t in &v.targets {
                    if let Place::Scenario(path) = &t.place {
                        let _ = path.set(&mut tree, t.value(x));
                    }
                }
            }
        }
        tree.remove("metrics")
            .and_then(|m| m.try_into().ok())
            .unwrap_or_default()
    }

    /// The parameters run `index` sets, as (id, value).
    fn params(&self, point: &[f64]) -> Vec<(ParamId, f64)> {
        let mut out = Vec::new();
        for (v, &x) in self.varied.iter().zip(point) {
            for t in &v.targets {
                if let Place::Param(p) = t.place {
                    out.push((p, t.value(x)));
                }
            }
        }
        out
    }

    /// Simulates run `index` and returns all its results (every column and
    /// event), for looking at one run of a sweep closely. The error is the
    /// message a failed row carries.
    pub fn results(&self, index: usize) -> Result<Results, String> {
        let scenario = self.scenario(index).map_err(|e| e.to_string())?;
        let point = self.point(index).unwrap_or(&[]);
        let params = self.params(point);
        with_model(&self.model, |model| {
            with_sim_model(
                model,
                RunJob {
                    scenario: &scenario,
                    params: &params,
                },
            )
        })
        .and_then(|r| r.map_err(|e| e.to_string()))
    }

    /// Runs run `index`; never panics: a failed run is a row with status `failed`.
    pub fn run(&self, index: usize) -> Row {
        let outcome = match self.point(index) {
            None => Err(format!("no run {index}: the sweep has {} runs", self.len())),
            Some(_) => {
                catch_unwind(AssertUnwindSafe(|| self.results(index))).unwrap_or_else(|panic| {
                    let what = panic
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| panic.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    Err(format!("the simulator panicked (a bug): {what}"))
                })
            }
        };
        self.row(index, outcome)
    }

    /// The row of run `index` from its outcome.
    fn row(&self, index: usize, outcome: Result<Results, String>) -> Row {
        let mut values = Vec::with_capacity(self.columns.len());
        values.push(Value::Int(i64::try_from(index).unwrap_or(i64::MAX)));
        match self.point(index) {
            Some(point) => values.extend(point.iter().map(|&x| Value::Float(Some(x)))),
            None => values.extend(self.varied.iter().map(|_| Value::Float(None))),
        }
        let n_metrics = self.shifts * self.metric_names.len();
        match outcome {
            Ok(results) => {
                values.push(Value::Text("ok".into()));
                values.push(Value::Text(String::new()));
                let steps = results.stats.accepted + results.stats.rejected;
                values.push(Value::Int(i64::try_from(steps).unwrap_or(i64::MAX)));
                let shifts = metrics::shift_metrics(&results, &self.metric_options(index));
                for k in 0..self.shifts {
                    let fields = shifts.get(k).map(|s| s.fields()).unwrap_or_default();
                    for name in &self.metric_names {
                        let v = fields
                            .iter()
                            .find(|(n, _)| n == name)
                            .and_then(|(_, v)| *v)
                            .filter(|v| v.is_finite());
                        values.push(Value::Float(v));
                    }
                }
            }
            Err(message) => {
                values.push(Value::Text("failed".into()));
                values.push(Value::Text(message));
                values.push(Value::Int(0));
                values.extend((0..n_metrics).map(|_| Value::Float(None)));
            }
        }
        Row { values }
    }

    /// Runs `indices` on `jobs` threads (all cores if `None`), rows in the order of `indices`.
    pub fn run_many(&self, indices: &[usize], jobs: Option<usize>) -> Vec<Row> {
        let work = || indices.par_iter().map(|&i| self.run(i)).collect();
        match jobs {
            None => work(),
            Some(n) => match rayon::ThreadPoolBuilder::new().num_threads(n).build() {
                Ok(pool) => pool.install(work),
                // No threads to be had: the same rows, one after another.
                Err(_) => indices.iter().map(|&i| self.run(i)).collect(),
            },
        }
    }
}

fn column(name: &str, kind: Kind) -> Column {
    Column {
        name: name.to_string(),
        kind,
    }
}

/// Whether `name` is one of the metric columns `s{k}_{metric}`.
fn metric_column(name: &str, shifts: usize, metric_names: &[String]) -> bool {
    (1..=shifts).any(|k| {
        name.strip_prefix(&format!("s{k}_"))
            .is_some_and(|rest| metric_names.iter().any(|m| m == rest))
    })
}

/// What one `[[vary]]` sets, checked against the base scenario and model.
fn targets_of(
    v: &RawVary,
    here: &str,
    base: &toml::Table,
    facts: &ModelFacts,
) -> Result<Vec<Target>, String> {
    let mut raw = Vec::new();
    if v.scenario.is_some() || v.param.is_some() {
        raw.push((
            String::new(),
            v.scenario.clone(),
            v.param.clone(),
            v.offset,
            v.scale,
        ));
    } else if v.offset.is_some() || v.scale.is_some() {
        return Err(format!(
            "{here}, key `{}`: `offset` and `scale` belong to a `scenario` or `param` key of the same table (or of an entry of `set`)",
            if v.offset.is_some() {
                "offset"
            } else {
                "scale"
            }
        ));
    }
    for (k, t) in v.set.iter().flatten().enumerate() {
        raw.push((
            format!("set[{k}]."),
            t.scenario.clone(),
            t.param.clone(),
            t.offset,
            t.scale,
        ));
    }
    if raw.is_empty() {
        return Err(format!(
            "{here}: expected what it sets: `scenario = \"path\"`, `param = \"name\"` or `set = [{{ scenario = … }}, …]`"
        ));
    }
    let mut out = Vec::new();
    for (prefix, scenario, param, offset, scale) in raw {
        let offset = finite(here, &format!("{prefix}offset"), offset.unwrap_or(0.0))?;
        let scale = finite(here, &format!("{prefix}scale"), scale.unwrap_or(1.0))?;
        let place = match (scenario, param) {
            (Some(_), Some(_)) => {
                return Err(format!(
                    "{here}, keys `{prefix}scenario` and `{prefix}param`: expected one of them per target"
                ));
            }
            (None, None) => {
                return Err(format!(
                    "{here}, key `{prefix}scenario`: expected `scenario = \"path\"` or `param = \"name\"`"
                ));
            }
            (Some(path), None) => {
                let key = format!("{prefix}scenario");
                let parsed =
                    TreePath::parse(&path).map_err(|m| format!("{here}, key `{key}`: {m}"))?;
                parsed
                    .get(base)
                    .map_err(|m| format!("{here}, key `{key}` = \"{path}\": {m}"))?;
                Place::Scenario(parsed)
            }
            (None, Some(name)) => {
                let key = format!("{prefix}param");
                let Some((_, id, _)) = facts.params.iter().find(|(n, _, _)| *n == name) else {
                    return Err(format!(
                        "{here}, key `{key}`: the model has no parameter `{name}`; it has {}",
                        facts
                            .params
                            .iter()
                            .map(|(n, _, _)| format!("`{n}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ));
                };
                Place::Param(*id)
            }
        };
        out.push(Target {
            place,
            offset,
            scale,
        });
    }
    Ok(out)
}

fn finite(here: &str, key: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!(
            "{here}, key `{key}`: expected a finite number, found {v}"
        ))
    }
}

/// The most runs one sweep may have (a typo such as `steps = 1e6` would
/// otherwise allocate points for days of simulation).
const MAX_RUNS: usize = 10_000_000;

/// The sampling and the point of every run.
fn points_of(raw: &RawSweep) -> Result<(Sampling, Vec<Vec<f64>>), String> {
    let kind = raw.sampling.kind.as_str();
    let here = |i: usize| format!("`[[vary]]` #{} (`{}`)", i + 1, raw.vary[i].name);
    let refuse = |i: usize, keys: &[(&str, bool)], what: &str| -> Result<(), String> {
        match keys.iter().find(|(_, present)| *present) {
            Some((key, _)) => Err(format!(
                "{}, key `{key}`: not used with `sampling.kind = \"{kind}\"`; {what}",
                here(i)
            )),
            None => Ok(()),
        }
    };
    let values = |i: usize, v: &[f64]| -> Result<Vec<f64>, String> {
        if v.is_empty() {
            return Err(format!(
                "{}, key `values`: expected at least one value, found an empty list",
                here(i)
            ));
        }
        for x in v {
            finite(&here(i), "values", *x)?;
        }
        Ok(v.to_vec())
    };
    match kind {
        "grid" => {
            if raw.sampling.samples.is_some() || raw.sampling.seed.is_some() {
                return Err(format!(
                    "key `sampling.{}`: only for `kind = \"latin-hypercube\"`; a grid has every combination of the values",
                    if raw.sampling.samples.is_some() {
                        "samples"
                    } else {
                        "seed"
                    }
                ));
            }
            let mut axes = Vec::new();
            for (i, v) in raw.vary.iter().enumerate() {
                refuse(
                    i,
                    &[("min", v.min.is_some()), ("max", v.max.is_some())],
                    "a grid takes `values = [...]` or `from`, `to`, `steps`",
                )?;
                let axis = match (&v.values, v.from, v.to, v.steps) {
                    (Some(list), None, None, None) => values(i, list)?,
                    (None, Some(from), Some(to), Some(steps)) => {
                        finite(&here(i), "from", from)?;
                        finite(&here(i), "to", to)?;
                        if steps < 2 || steps as usize > MAX_RUNS {
                            return Err(format!(
                                "{}, key `steps`: expected 2 to {MAX_RUNS} steps (from and to included), found {steps}",
                                here(i)
                            ));
                        }
                        sample::linspace(from, to, steps as usize)
                    }
                    (Some(_), ..) => {
                        return Err(format!(
                            "{}, key `values`: give either `values` or `from`, `to` and `steps`",
                            here(i)
                        ));
                    }
                    (None, from, to, steps) => {
                        let missing = [
                            ("from", from.is_none()),
                            ("to", to.is_none()),
                            ("steps", steps.is_none()),
                        ]
                        .iter()
                        .filter(|(_, m)| *m)
                        .map(|(k, _)| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ");
                        return Err(format!(
                            "{}: expected `values = [...]`, or `from`, `to` and `steps` (missing {missing})",
                            here(i)
                        ));
                    }
                };
                axes.push(axis);
            }
            let shape: Vec<usize> = axes.iter().map(Vec::len).collect();
            let total = shape
                .iter()
                .try_fold(1usize, |acc, &n| acc.checked_mul(n))
                .filter(|&t| t <= MAX_RUNS)
                .ok_or_else(|| {
                    format!(
                        "key `vary`: the grid {} has more than {MAX_RUNS} runs",
                        shape
                            .iter()
                            .map(usize::to_string)
                            .collect::<Vec<_>>()
                            .join(" × ")
                    )
                })?;
            debug_assert!(total > 0);
            Ok((Sampling::Grid(shape), sample::grid(&axes)))
        }
        "list" => {
            if raw.sampling.samples.is_some() || raw.sampling.seed.is_some() {
                return Err(format!(
                    "key `sampling.{}`: only for `kind = \"latin-hypercube\"`; a list runs its values in order",
                    if raw.sampling.samples.is_some() {
                        "samples"
                    } else {
                        "seed"
                    }
                ));
            }
            let mut lists: Vec<Vec<f64>> = Vec::new();
            for (i, v) in raw.vary.iter().enumerate() {
                refuse(
                    i,
                    &[
                        ("from", v.from.is_some()),
                        ("to", v.to.is_some()),
                        ("steps", v.steps.is_some()),
                        ("min", v.min.is_some()),
                        ("max", v.max.is_some()),
                    ],
                    "a list takes `values = [...]`, one per run",
                )?;
                let Some(list) = &v.values else {
                    return Err(format!(
                        "{}: expected `values = [...]` (run i takes the i-th value)",
                        here(i)
                    ));
                };
                let list = values(i, list)?;
                if let Some(first) = lists.first()
                    && first.len() != list.len()
                {
                    return Err(format!(
                        "{}, key `values`: expected {} values, as many as `[[vary]]` #1 has, found {}",
                        here(i),
                        first.len(),
                        list.len()
                    ));
                }
                lists.push(list);
            }
            Ok((Sampling::List, sample::list(&lists)))
        }
        "latin-hypercube" => {
            let samples = match raw.sampling.samples {
                Some(n) if n >= 1 && n as usize <= MAX_RUNS => n as usize,
                Some(n) => {
                    return Err(format!(
                        "key `sampling.samples`: expected 1 to {MAX_RUNS} samples, found {n}"
                    ));
                }
                None => {
                    return Err(
                        "key `sampling.samples`: a Latin hypercube needs the number of samples"
                            .into(),
                    );
                }
            };
            let Some(seed) = raw.sampling.seed else {
                return Err(
                    "key `sampling.seed`: a Latin hypercube needs a seed (an integer ≥ 0), so its samples are the same on every run of the sweep"
                        .into(),
                );
            };
            let mut ranges = Vec::new();
            for (i, v) in raw.vary.iter().enumerate() {
                refuse(
                    i,
                    &[
                        ("values", v.values.is_some()),
                        ("from", v.from.is_some()),
                        ("to", v.to.is_some()),
                        ("steps", v.steps.is_some()),
                    ],
                    "a Latin hypercube takes `min` and `max`",
                )?;
                let (Some(min), Some(max)) = (v.min, v.max) else {
                    return Err(format!(
                        "{}, key `{}`: a Latin hypercube needs `min` and `max`",
                        here(i),
                        if v.min.is_none() { "min" } else { "max" }
                    ));
                };
                finite(&here(i), "min", min)?;
                finite(&here(i), "max", max)?;
                if min > max {
                    return Err(format!(
                        "{}, keys `min` and `max`: expected min ≤ max, found {min} > {max}",
                        here(i)
                    ));
                }
                ranges.push((min, max));
            }
            Ok((
                Sampling::LatinHypercube,
                sample::latin_hypercube(&ranges, samples, seed),
            ))
        }
        other => Err(format!(
            "key `sampling.kind`: expected \"grid\", \"list\" or \"latin-hypercube\", found \"{other}\""
        )),
    }
}

/// What a run needs to build the sweep's model on its own thread.
struct ModelSource {
    /// As [`catalog::Model::origin`].
    origin: String,
    /// The file name its diagnostics would name.
    file_name: String,
    /// The `.gear` text.
    source: String,
    /// [`catalog::Model::name`].
    name: String,
}

/// How many compiled models a thread keeps (a few sweeps at once).
const MODELS_PER_THREAD: usize = 4;

thread_local! {
    /// The models this thread compiled, newest last.
    static MODELS: RefCell<Vec<(String, String, Rc<catalog::Model>)>> =
        const { RefCell::new(Vec::new()) };
}

/// Calls `f` with the compiled model of `m`, compiled once per thread
/// (the same text compiled at load, so it compiles again; if it somehow
/// does not, the run fails with the diagnostics).
fn with_model<T>(m: &ModelSource, f: impl FnOnce(&catalog::Model) -> T) -> Result<T, String> {
    let cached = MODELS.with(|c| {
        c.borrow()
            .iter()
            .find(|(o, s, _)| *o == m.origin && *s == m.source)
            .map(|(_, _, model)| Rc::clone(model))
    });
    let model = match cached {
        Some(model) => model,
        None => {
            let model = Rc::new(
                catalog::Model::from_source(&m.origin, &m.file_name, &m.source)
                    .map_err(|e| format!("{}\n{}", e.summary, e.rendered))?,
            );
            MODELS.with(|c| {
                let mut c = c.borrow_mut();
                if c.len() >= MODELS_PER_THREAD {
                    c.remove(0);
                }
                c.push((m.origin.clone(), m.source.clone(), Rc::clone(&model)));
            });
            model
        }
    };
    Ok(f(&model))
}

/// Loads the model the sweep names: a built-in name or a `.gear` path.
fn load_model(
    file: &str,
    base_dir: &Path,
    spec: &str,
) -> Result<(catalog::Model, ModelSource), SweepError> {
    if let Some(model) = catalog::Model::built_in(spec) {
        let source = catalog::BUILT_IN
            .iter()
            .find(|(n, _)| *n == spec)
            .map_or("", |(_, s)| s);
        let held = ModelSource {
            origin: model.origin.clone(),
            file_name: format!("{spec}.gear"),
            source: source.to_string(),
            name: model.name(),
        };
        return Ok((model, held));
    }
    if !spec.ends_with(".gear") {
        return Err(SweepError {
            file: file.to_string(),
            message: format!(
                "key `model`: no built-in model `{spec}`; expected one of {} or a path to a .gear file",
                catalog::built_in_names()
            ),
        });
    }
    let path = base_dir.join(spec);
    let shown = path.display().to_string();
    let source = std::fs::read_to_string(&path).map_err(|e| SweepError {
        file: file.to_string(),
        message: format!("key `model`: cannot read `{shown}`: {e}"),
    })?;
    let model = catalog::Model::from_source(&shown, &shown, &source).map_err(|e| SweepError {
        file: shown.clone(),
        message: format!("{}\n{}", e.summary, e.rendered),
    })?;
    let held = ModelSource {
        origin: shown.clone(),
        file_name: shown,
        source,
        name: model.name(),
    };
    Ok((model, held))
}

/// The base scenario's file name (for messages) and text: a built-in name
/// or a `.toml` path.
fn load_scenario_text(
    file: &str,
    base_dir: &Path,
    spec: &str,
) -> Result<(String, String), SweepError> {
    if let Some((name, text)) = crate::sim::scenario::BUILT_IN
        .iter()
        .find(|(n, _)| *n == spec)
    {
        return Ok((format!("scenario `{name}`"), text.to_string()));
    }
    if !spec.ends_with(".toml") {
        return Err(SweepError {
            file: file.to_string(),
            message: format!(
                "key `scenario`: no built-in scenario `{spec}`; expected one of {} or a path to a .toml file",
                crate::sim::scenario::BUILT_IN
                    .iter()
                    .map(|(n, _)| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    let path = base_dir.join(spec);
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| SweepError {
        file: file.to_string(),
        message: format!("key `scenario`: cannot read `{shown}`: {e}"),
    })?;
    Ok((shown, text))
}

/// FNV-1a (64 bit) over the crate version and each text with its length
/// in front (so moving text from one part to another changes the digest).
fn fingerprint_of(parts: &[&str]) -> String {
    let mut h = fnv::FnvHasher::default();
    let version = env!("CARGO_PKG_VERSION");
    for part in std::iter::once(version).chain(parts.iter().copied()) {
        h.write(&(part.len() as u64).to_le_bytes());
        h.write(part.as_bytes());
    }
    format!("fnv1a64:{:016x}", h.finish())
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
