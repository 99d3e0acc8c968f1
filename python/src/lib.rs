//! `orrery._native`: the Rust side of the Python package `orrery`.
//!
//! Thin bindings over the library's front-end-neutral pieces: model loading
//! ([`orrery::catalog`]), the analyses the CLI prints (equation listing,
//! ratio table, statics), the simulator ([`orrery::sim::simulate`]) and
//! calibration sweeps ([`orrery::sweep`]). Values cross the boundary as plain
//! Python objects (lists, strings, JSON text for nested records); the
//! pandas frames are built in `orrery/__init__.py`, so this crate needs no
//! NumPy bindings.
//!
//! Every error is a Python exception carrying the Rust message: bad input
//! (an unknown name, an unreadable or invalid file, a scenario or parameter
//! the model cannot take) is `ValueError`, a run that fails (integration
//! breaks down) is `RuntimeError`. Runs are wrapped in `catch_unwind` so
//! that even an internal panic reaches Python as `RuntimeError`, and they
//! release the GIL (other Python threads, e.g. a Dask worker's heartbeat,
//! keep running).

use orrery::catalog::{self, WithModel};
use orrery::report::{EfficiencyTable, RatioTable, StaticsTable, require_shift_matrix};
use orrery::sim::scenario::{BUILT_IN as BUILT_IN_SCENARIOS, RUN_UP};
use orrery::sim::{EnergyAudit, Results, Scenario, SimError, energy_audit, simulate};
use orrery::sweep::drive::{self, Batching};
use orrery::sweep::store::{self, Store};
use orrery::sweep::{Column, Kind, Row, Sweep, Value};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;
use serde::Serialize;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The scenario the default model runs when none is named (as `orrery
/// simulate` does); any other model runs the generated run-up.
const DEFAULT_SCENARIO: &str = "full-throttle";

fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

fn runtime_error(message: impl Into<String>) -> PyErr {
    PyRuntimeError::new_err(message.into())
}

/// Runs `job`, turning a panic (a bug, never expected) into a
/// `RuntimeError` instead of letting it unwind into the interpreter.
fn guarded<T>(what: &str, job: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(job)) {
        Ok(result) => result,
        Err(panic) => {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(runtime_error(format!(
                "internal error in {what}: {message} (please report it)"
            )))
        }
    }
}

/// Whether `spec` names a file rather than a built-in: it exists, or it has
/// a directory separator or an extension (the CLI's rule).
fn looks_like_path(spec: &str) -> bool {
    let path = Path::new(spec);
    path.exists() || path.components().count() > 1 || path.extension().is_some()
}

/// A text file's contents, with errors that name the file.
fn read_text(path: &Path) -> PyResult<String> {
    let shown = path.display();
    if path.is_dir() {
        return Err(value_error(format!(
            "cannot read `{shown}`: it is a directory, not a file"
        )));
    }
    let bytes =
        std::fs::read(path).map_err(|e| value_error(format!("cannot read `{shown}`: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        let before = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        value_error(format!(
            "cannot read `{shown}`: not UTF-8 text (invalid byte on line {line})"
        ))
    })
}

/// JSON text of a serialisable record (parsed back with `json.loads`).
fn to_json<T: Serialize>(value: &T) -> PyResult<String> {
    serde_json::to_string(value)
        .map_err(|e| runtime_error(format!("internal error: cannot encode JSON: {e}")))
}

/// A transmission model: a built-in one (run as generated code) or a
/// `.gear` file (run through the interpreter).
///
/// Holds the checked source, not the compiled [`catalog::Model`]: that one
/// is neither `Send` nor `Sync` (its topology keeps source spans), and a
/// Python object may be used from any thread. Compiling takes milliseconds,
/// so every call compiles again (the text compiled once already, so it
/// cannot fail then).
#[pyclass(module = "orrery._native", frozen)]
struct NativeModel {
    source: ModelSource,
    /// As [`catalog::Model::name`].
    name: String,
    /// As [`catalog::Model::engine`].
    engine: &'static str,
}

/// Where a model's text came from.
#[derive(Clone)]
enum ModelSource {
    /// A built-in model by name.
    BuiltIn(&'static str),
    /// Any `.gear` text: (origin, file name in diagnostics, text).
    Text(String, String, String),
}

/// Sets parameters by name, checked against their bounds, then simulates.
struct Simulation<'a> {
    scenario: &'a Scenario,
    params: &'a [(String, f64)],
}

impl WithModel for Simulation<'_> {
    type Output = PyResult<(Results, Option<EnergyAudit>)>;

    fn run<M: orrery::runtime::Model + Clone + Send>(self, model: &M) -> Self::Output {
        let mut model = model.clone();
        for (name, value) in self.params {
            let description = model.description();
            let Some(p) = description.param(name) else {
                let known: Vec<&str> = description.params.iter().map(|p| p.name.as_ref()).collect();
                return Err(value_error(format!(
                    "unknown parameter `{name}`: the model has {}",
                    known.join(", ")
                )));
            };
            let bound = description.param_bound(p);
            if !bound.admits(*value) {
                return Err(value_error(format!(
                    "parameter `{name}` = {value}: it must be {}",
                    bound.requirement()
                )));
            }
            model.set_param(p, *value);
        }
        let results = simulate(&model, self.scenario, &mut |_| {}).map_err(|e| match e {
            SimError::Scenario { .. } | SimError::Model { .. } | SimError::Parameter { .. } => {
                value_error(e.to_string())
            }
            _ => runtime_error(format!("simulation failed: {e}")),
        })?;
        let audit = energy_audit(&model, &results);
        Ok((results, audit))
    }
}

/// The parameters of a model: (name, unit, declared value).
struct Parameters;

impl WithModel for Parameters {
    type Output = Vec<(String, String, f64)>;

    fn run<M: orrery::runtime::Model + Clone + Send>(self, model: &M) -> Self::Output {
        model
            .description()
            .params
            .iter()
            .map(|p| (p.name.as_ref().to_string(), p.unit.to_string(), p.default))
            .collect()
    }
}

#[pymethods]
impl NativeModel {
    /// The built-in model `name` (`nine-speed`, `simpson`); `ValueError`
    /// naming the built-in models otherwise.
    #[staticmethod]
    fn built_in(name: &str) -> PyResult<NativeModel> {
        let known = catalog::BUILT_IN.iter().find(|(n, _)| *n == name);
        known
            .map(|(n, _)| ModelSource::BuiltIn(n))
            .ok_or_else(|| {
                value_error(format!(
                    "unknown model `{name}`: expected a path to a .gear file or a built-in model: {}",
                    catalog::built_in_names()
                ))
            })
            .and_then(NativeModel::new)
    }

    /// Reads and compiles a `.gear` file; `ValueError` with every compile
    /// diagnostic (`file:line:col` and a caret) if it does not compile.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<NativeModel> {
        let text = read_text(&path)?;
        let shown = path.display().to_string();
        Self::compile(&shown, &shown, &text)
    }

    /// Compiles `.gear` source text; `file_name` names it in diagnostics.
    #[staticmethod]
    #[pyo3(signature = (source, file_name = "<string>"))]
    fn from_source(source: &str, file_name: &str) -> PyResult<NativeModel> {
        Self::compile(file_name, file_name, source)
    }

    /// Whether `spec` is taken as a file path (else a built-in model name).
    #[staticmethod]
    fn looks_like_path(spec: &str) -> bool {
        looks_like_path(spec)
    }

    /// `nine-speed` for a built-in model, the declared model name otherwise.
    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }

    /// Where the model came from (a file path or `built-in model ...`).
    #[getter]
    fn origin(&self) -> String {
        match &self.source {
            ModelSource::BuiltIn(name) => format!("built-in model `{name}`"),
            ModelSource::Text(origin, _, _) => origin.clone(),
        }
    }

    /// `compiled` (generated code) or `interpreted`.
    #[getter]
    fn engine(&self) -> &'static str {
        self.engine
    }

    /// The equation listing (`orrery equations`).
    fn listing(&self) -> PyResult<String> {
        Ok(self.model()?.compiled.listing())
    }

    /// The ratio table as JSON (`orrery ratios --json`): the shift matrix, or
    /// every combination of shift elements that leaves one degree of
    /// freedom.
    #[pyo3(signature = (all_combinations = false))]
    fn ratios_json(&self, all_combinations: bool) -> PyResult<String> {
        let model = self.model()?;
        let topo = &model.compiled.topology;
        if !all_combinations && topo.gears.is_empty() {
            return Err(value_error(format!(
                "{}: model `{}` has no shift matrix (`gears {{ … }}`); try all_combinations=True",
                model.origin, topo.name
            )));
        }
        to_json(&RatioTable::of(topo, all_combinations))
    }

    /// The static torques of every gear of the shift matrix per unit input
    /// torque, as JSON (`orrery statics --json`).
    fn statics_json(&self) -> PyResult<String> {
        let model = self.model()?;
        let topo = &model.compiled.topology;
        require_shift_matrix(&model.origin, topo).map_err(value_error)?;
        to_json(&StaticsTable::of(topo))
    }

    /// The static efficiency of every gear of the shift matrix, as JSON
    /// (`orrery efficiency --json`).
    fn efficiency_json(&self) -> PyResult<String> {
        let model = self.model()?;
        let topo = &model.compiled.topology;
        require_shift_matrix(&model.origin, topo).map_err(value_error)?;
        to_json(&EfficiencyTable::of(topo, &topo.gears))
    }

    /// The model's parameters: (name, unit, declared value).
    fn parameters(&self) -> PyResult<Vec<(String, String, f64)>> {
        Ok(catalog::with_sim_model(&self.model()?, Parameters))
    }

    /// Runs a scenario (a built-in name, `run-up`, or a TOML file path;
    /// `None`: what `orrery simulate` runs) with parameters set by name.
    /// Returns (columns as (name, unit), column-major data, JSON of the
    /// scenario, events, statistics and energy audit). Releases the GIL.
    #[pyo3(signature = (scenario = None, params = Vec::new()))]
    #[allow(clippy::type_complexity)]
    fn simulate(
        &self,
        py: Python<'_>,
        scenario: Option<String>,
        params: Vec<(String, f64)>,
    ) -> PyResult<(Vec<(String, String)>, Vec<Vec<f64>>, String)> {
        let scenario = self.load_scenario(scenario.as_deref())?;
        let (results, audit) = py.detach(|| {
            guarded("simulate", || {
                catalog::with_sim_model(
                    &self.model()?,
                    Simulation {
                        scenario: &scenario,
                        params: &params,
                    },
                )
            })
        })?;
        #[derive(Serialize)]
        struct Meta<'a> {
            scenario: &'a str,
            description: &'a str,
            model: &'a str,
            engine: &'a str,
            duration_s: f64,
            events: &'a [orrery::sim::Event],
            stats: orrery::sim::RunStats,
            energy_audit: Option<EnergyAudit>,
        }
        let meta = to_json(&Meta {
            scenario: &scenario.name,
            description: &scenario.description,
            model: &results.model,
            engine: self.engine,
            duration_s: scenario.duration,
            events: &results.events,
            stats: results.stats,
            energy_audit: audit,
        })?;
        let columns = results
            .columns
            .iter()
            .map(|c| (c.name.clone(), c.unit.clone()))
            .collect();
        Ok((columns, results.data, meta))
    }

    fn __repr__(&self) -> String {
        format!("orrery.Model({:?}, {})", self.name, self.engine)
    }
}

impl NativeModel {
    fn compile(origin: &str, file_name: &str, source: &str) -> PyResult<NativeModel> {
        NativeModel::new(ModelSource::Text(
            origin.to_string(),
            file_name.to_string(),
            source.to_string(),
        ))
    }

    /// Checks that `source` compiles and keeps it.
    fn new(source: ModelSource) -> PyResult<NativeModel> {
        let model = compile(&source)?;
        Ok(NativeModel {
            name: model.name(),
            engine: model.engine(),
            source,
        })
    }

    /// The compiled model (compiled again: see [`NativeModel`]).
    fn model(&self) -> PyResult<catalog::Model> {
        compile(&self.source)
    }

    /// The scenario `spec` names, as `orrery simulate --scenario` reads it.
    fn load_scenario(&self, spec: Option<&str>) -> PyResult<Scenario> {
        let model = self.model()?;
        let topo = &model.compiled.topology;
        let spec = spec.unwrap_or(if model.is_default() {
            DEFAULT_SCENARIO
        } else {
            RUN_UP
        });
        if looks_like_path(spec) {
            let text = read_text(Path::new(spec))?;
            return Scenario::from_toml(spec, &text).map_err(|e| value_error(e.to_string()));
        }
        if spec == RUN_UP {
            return Scenario::run_up(topo).map_err(|e| value_error(e.to_string()));
        }
        if !BUILT_IN_SCENARIOS.iter().any(|(n, _)| *n == spec) {
            let names: Vec<String> = BUILT_IN_SCENARIOS
                .iter()
                .map(|(n, _)| format!("`{n}`"))
                .collect();
            return Err(value_error(format!(
                "unknown scenario `{spec}`: expected a path to a .toml file, `{RUN_UP}` or a built-in scenario: {}",
                names.join(", ")
            )));
        }
        Scenario::built_in(spec).map_err(|e| value_error(e.to_string()))
    }
}

/// Compiles a model's text; `ValueError` with every diagnostic.
fn compile(source: &ModelSource) -> PyResult<catalog::Model> {
    match source {
        ModelSource::BuiltIn(name) => catalog::Model::built_in(name).ok_or_else(|| {
            runtime_error(format!(
                "internal error: built-in model `{name}` does not compile"
            ))
        }),
        ModelSource::Text(origin, file_name, text) => {
            catalog::Model::from_source(origin, file_name, text)
                .map_err(|e| value_error(format!("{}\n{}", e.summary, e.rendered.trim_end())))
        }
    }
}

/// A calibration sweep file loaded and checked: runs 0..len() of one model
/// and base scenario with the varied quantities set per run.
#[pyclass(module = "orrery._native", frozen)]
struct NativeSweep {
    sweep: Sweep,
    path: PathBuf,
}

#[pymethods]
impl NativeSweep {
    /// Reads and checks a sweep file; `ValueError` naming the file, key and
    /// what was expected.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<NativeSweep> {
        let sweep = py.detach(|| {
            guarded("loading the sweep", || {
                Sweep::from_file(&path).map_err(|e| value_error(e.to_string()))
            })
        })?;
        Ok(NativeSweep { sweep, path })
    }

    /// The sweep's name.
    #[getter]
    fn name(&self) -> String {
        self.sweep.name().to_string()
    }

    /// The file it was read from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// (name, kind) of every column; kind is `int`, `float` or `text`.
    #[getter]
    fn columns(&self) -> Vec<(String, &'static str)> {
        self.sweep
            .columns()
            .iter()
            .map(|c| (c.name.clone(), kind_name(c.kind)))
            .collect()
    }

    /// The varied quantities, in file order.
    #[getter]
    fn varied(&self) -> Vec<String> {
        self.sweep.varied()
    }

    /// For a full grid, the number of values of each varied quantity.
    #[getter]
    fn grid_shape(&self) -> Option<Vec<usize>> {
        self.sweep.grid_shape()
    }

    /// A digest of everything that decides the rows.
    #[getter]
    fn fingerprint(&self) -> String {
        self.sweep.fingerprint()
    }

    fn __len__(&self) -> usize {
        self.sweep.len()
    }

    /// Runs `indices` (all runs if `None`) on `jobs` threads (all cores if
    /// `None`) with the GIL released. Returns one Python list per column, in
    /// column order: `int` for Int, `float` or `None` (null) for Float, `str`
    /// for Text. `ValueError` for an index out of range.
    #[pyo3(signature = (indices = None, jobs = None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        indices: Option<Vec<usize>>,
        jobs: Option<usize>,
    ) -> PyResult<Vec<Bound<'py, PyList>>> {
        let n = self.sweep.len();
        let indices = indices.unwrap_or_else(|| (0..n).collect());
        if let Some(bad) = indices.iter().find(|&&i| i >= n) {
            return Err(value_error(format!(
                "run {bad} is out of range: the sweep `{}` has {n} runs (0..{n})",
                self.sweep.name()
            )));
        }
        if jobs == Some(0) {
            return Err(value_error("jobs must be at least 1 (or None: all cores)"));
        }
        let sweep = &self.sweep;
        let rows = py.detach(|| guarded("the sweep", || Ok(sweep.run_many(&indices, jobs))))?;
        rows_to_columns(py, sweep.columns(), &rows)
    }

    /// Runs every run not yet in the store in `out_dir` (the store of
    /// `orrery sweep --out`: created, or resumed when it holds this sweep;
    /// another sweep's store is refused unless `fresh`) on `jobs` threads,
    /// committing rows in atomic batches, then writes `rows.csv`. Returns
    /// (outcome as JSON, every row of the store as column lists). Releases
    /// the GIL.
    #[pyo3(signature = (out_dir, jobs = None, fresh = false))]
    fn run_to<'py>(
        &self,
        py: Python<'py>,
        out_dir: PathBuf,
        jobs: Option<usize>,
        fresh: bool,
    ) -> PyResult<(String, Vec<Bound<'py, PyList>>)> {
        if jobs == Some(0) {
            return Err(value_error("jobs must be at least 1 (or None: all cores)"));
        }
        let sweep = &self.sweep;
        let (outcome, rows) = py.detach(|| {
            guarded("the sweep", || {
                let mut store = Store::for_sweep(&out_dir, sweep, fresh)
                    .map_err(|e| value_error(e.to_string()))?;
                let outcome = drive::drive(
                    sweep,
                    &mut store,
                    jobs,
                    Batching::default(),
                    &mut |_, _| {},
                )
                .map_err(|e| {
                    runtime_error(format!(
                        "{e}; the rows committed so far are kept in {}: run again to resume",
                        out_dir.display()
                    ))
                })?;
                let rows = store.finish().map_err(|e| runtime_error(e.to_string()))?;
                Ok((outcome, rows))
            })
        })?;
        #[derive(Serialize)]
        struct Outcome {
            total: usize,
            skipped: usize,
            ran: usize,
            failed: usize,
            parts: usize,
            elapsed_s: f64,
        }
        let json = to_json(&Outcome {
            total: outcome.total,
            skipped: outcome.skipped,
            ran: outcome.ran,
            failed: outcome.failed,
            parts: outcome.parts,
            elapsed_s: outcome.elapsed_s,
        })?;
        Ok((json, rows_to_columns(py, sweep.columns(), &rows)?))
    }

    fn __repr__(&self) -> String {
        format!(
            "orrery.Sweep({:?}, {} runs)",
            self.path.display().to_string(),
            self.sweep.len()
        )
    }
}

/// Rows as one Python list per column: `int` for Int, `float` or `None`
/// (null) for Float, `str` for Text.
fn rows_to_columns<'py>(
    py: Python<'py>,
    columns: &[Column],
    rows: &[Row],
) -> PyResult<Vec<Bound<'py, PyList>>> {
    let mut out = Vec::with_capacity(columns.len());
    for (c, column) in columns.iter().enumerate() {
        let list = PyList::empty(py);
        for row in rows {
            match (column.kind, row.values.get(c)) {
                (Kind::Int, Some(Value::Int(v))) => list.append(*v)?,
                (Kind::Float, Some(Value::Float(v))) => list.append(*v)?,
                (Kind::Text, Some(Value::Text(v))) => list.append(v)?,
                (_, other) => {
                    return Err(runtime_error(format!(
                        "internal error: run {:?}, column `{}` ({:?}) holds {other:?}",
                        row.run(),
                        column.name,
                        column.kind
                    )));
                }
            }
        }
        out.push(list);
    }
    Ok(out)
}

/// Column lists (as [`rows_to_columns`] makes them, e.g. on a Dask worker)
/// back into rows; `ValueError` for a value of the wrong type or lists of
/// different lengths.
fn columns_to_rows(columns: &[Column], values: &[Bound<'_, PyAny>]) -> PyResult<Vec<Row>> {
    if values.len() != columns.len() {
        return Err(value_error(format!(
            "expected {} columns ({}), got {}",
            columns.len(),
            columns
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            values.len()
        )));
    }
    let mut lists: Vec<Vec<Bound<'_, PyAny>>> = Vec::with_capacity(values.len());
    for v in values {
        lists.push(v.try_iter()?.collect::<PyResult<Vec<_>>>()?);
    }
    let n = lists.first().map_or(0, Vec::len);
    if let Some((c, l)) = columns.iter().zip(&lists).find(|(_, l)| l.len() != n) {
        return Err(value_error(format!(
            "column `{}` has {} values, `run` has {n}",
            c.name,
            l.len()
        )));
    }
    (0..n)
        .map(|i| {
            let values = columns
                .iter()
                .zip(&lists)
                .map(|(column, list)| {
                    let item = &list[i];
                    let value = match column.kind {
                        Kind::Int => item.extract::<i64>().map(Value::Int),
                        Kind::Float => item.extract::<Option<f64>>().map(|v| {
                            // NaN is how pandas writes a null float.
                            Value::Float(v.filter(|x| !x.is_nan()))
                        }),
                        Kind::Text => item.extract::<String>().map(Value::Text),
                    };
                    value.map_err(|_| {
                        value_error(format!(
                            "row {i}, column `{}`: expected {}, got {}",
                            column.name,
                            kind_name(column.kind),
                            item.repr()
                                .map_or_else(|_| "?".to_string(), |r| r.to_string())
                        ))
                    })
                })
                .collect::<PyResult<Vec<Value>>>()?;
            Ok(Row { values })
        })
        .collect()
}

/// A sweep's store (the directory `orrery sweep --out` writes) open for
/// writing rows computed elsewhere, e.g. by Dask workers: atomic Parquet
/// parts, resumable, merged into `rows.csv` by `finish`.
#[pyclass(module = "orrery._native", frozen)]
struct NativeStore {
    store: Mutex<Store>,
}

#[pymethods]
impl NativeStore {
    /// Opens (creates or resumes) the store of `sweep` in `dir`; another
    /// sweep's store is refused unless `fresh` (which deletes its files).
    #[staticmethod]
    #[pyo3(signature = (dir, sweep, fresh = false))]
    fn open(dir: PathBuf, sweep: &NativeSweep, fresh: bool) -> PyResult<NativeStore> {
        let store =
            Store::for_sweep(&dir, &sweep.sweep, fresh).map_err(|e| value_error(e.to_string()))?;
        Ok(NativeStore {
            store: Mutex::new(store),
        })
    }

    /// The runs already in the store, ascending.
    #[getter]
    fn done(&self) -> PyResult<Vec<usize>> {
        Ok(self.lock()?.done().iter().copied().collect())
    }

    /// The store's directory.
    #[getter]
    fn dir(&self) -> PyResult<PathBuf> {
        Ok(self.lock()?.dir().to_path_buf())
    }

    /// Commits rows (one list per column, in column order) as one atomic
    /// part. A run already in the store is an error and nothing is written.
    fn commit(&self, py: Python<'_>, values: Vec<Bound<'_, PyAny>>) -> PyResult<()> {
        let mut store = self.lock()?;
        let rows = columns_to_rows(store.columns(), &values)?;
        let store = &mut *store;
        py.detach(|| {
            guarded("commit", || {
                store
                    .commit(&rows)
                    .map_err(|e| runtime_error(e.to_string()))
            })
        })
    }

    /// Writes `rows.csv` from every part and returns all rows, sorted by
    /// run, as column lists.
    fn finish<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyList>>> {
        let store = self.lock()?;
        let columns = store.columns().to_vec();
        let rows = {
            let store = &*store;
            py.detach(|| {
                guarded("finish", || {
                    store.finish().map_err(|e| runtime_error(e.to_string()))
                })
            })?
        };
        rows_to_columns(py, &columns, &rows)
    }
}

impl NativeStore {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Store>> {
        self.store
            .lock()
            .map_err(|_| runtime_error("internal error: the store's lock is poisoned"))
    }
}

/// The rows of the store in `dir` (any store `orrery sweep` or
/// `Sweep.run_to` wrote, complete or not): (columns as (name, kind), column
/// lists sorted by run).
#[pyfunction]
#[allow(clippy::type_complexity)]
fn read_store<'py>(
    py: Python<'py>,
    dir: PathBuf,
) -> PyResult<(Vec<(String, &'static str)>, Vec<Bound<'py, PyList>>)> {
    let columns = store::read_columns(&dir).map_err(|e| value_error(e.to_string()))?;
    let rows = py.detach(|| store::read_rows(&dir).map_err(|e| value_error(e.to_string())))?;
    let names = columns
        .iter()
        .map(|c| (c.name.clone(), kind_name(c.kind)))
        .collect();
    Ok((names, rows_to_columns(py, &columns, &rows)?))
}

fn kind_name(kind: Kind) -> &'static str {
    match kind {
        Kind::Int => "int",
        Kind::Float => "float",
        Kind::Text => "text",
    }
}

/// The built-in model names, in catalog order.
#[pyfunction]
fn built_in_models() -> Vec<&'static str> {
    catalog::BUILT_IN.iter().map(|(n, _)| *n).collect()
}

/// The built-in scenario names (plus `run-up`, generated for any model).
#[pyfunction]
fn built_in_scenarios() -> Vec<&'static str> {
    BUILT_IN_SCENARIOS
        .iter()
        .map(|(n, _)| *n)
        .chain(std::iter::once(RUN_UP))
        .collect()
}

/// The extension module `orrery._native`.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeModel>()?;
    m.add_class::<NativeSweep>()?;
    m.add_class::<NativeStore>()?;
    m.add_function(wrap_pyfunction!(read_store, m)?)?;
    m.add_function(wrap_pyfunction!(built_in_models, m)?)?;
    m.add_function(wrap_pyfunction!(built_in_scenarios, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
