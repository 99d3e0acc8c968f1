//! The command-line grammar (clap derive). Every subcommand and option is
//! documented here; `orrery help <command>` shows it.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Symbolic model compiler and simulator for multispeed planetary
/// transmissions.
#[derive(Debug, Parser)]
#[command(
    name = "orrery",
    version,
    about,
    long_about = "Symbolic model compiler and simulator for multispeed planetary transmissions.\n\n\
        A MODEL is a path to a `.gear` file or the name of a built-in model \
        (`nine-speed`, `simpson`).\n\n\
        Exit status: 0 on success, 1 when the input is wrong (missing or \
        unreadable file, model errors, unknown names, unwritable output), \
        2 for a usage error.",
    after_help = "Examples:\n  \
        orrery ratios models/nine_speed.gear\n  \
        orrery statics models/nine_speed.gear --json\n  \
        orrery powerflow --gear 5 --svg flow5.svg\n  \
        orrery simulate --scenario take-off --out out/take-off\n  \
        orrery simulate my_box.gear --scenario run-up --out out/my_box\n  \
        orrery sweep sweeps/shift-4-5-ramps.toml --out out/ramps"
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the derived equations (the member balances of system (2) first)
    Equations(EquationsArgs),
    /// Gear ratios, degrees of freedom and idle elements of the shift matrix
    Ratios(RatiosArgs),
    /// Static torque of every shift element, gear-set element and the output, per unit input torque
    Statics(StaticsArgs),
    /// Efficiency of every gear from the gear sets' basic efficiencies and the statics' power flow
    Efficiency(EfficiencyArgs),
    /// Compile a model and report every mistake with file:line:col
    Check(CheckArgs),
    /// Simulate a scenario on any model (default: the nine-speed vehicle) and write CSV, JSON and plots
    Simulate(SimulateArgs),
    /// Power flow of one gear: branches, splits, merges and circulation loops (Fig. 4)
    Powerflow(PowerflowArgs),
    /// Export a model as an FMI 2.0 FMU (Model Exchange and/or Co-Simulation)
    Fmu(crate::cli::commands::fmu::FmuArgs),
    /// Run a calibration sweep on all cores into a resumable store (Parquet parts, rows.csv) with figures
    #[command(
        long_about = "Run a calibration sweep (a sweep file: model, base scenario, varied quantities; \
            see sweeps/README.md) on all cores.\n\n\
            Rows are committed to DIR in batches as runs finish (DIR/rows/part-NNNNNN.parquet, \
            written atomically), so a sweep that is killed and started again with the same \
            command skips the runs already written and loses none. At the end every row goes to \
            DIR/rows.csv (sorted by run) and the figures (fig-*.png, fig-*.svg) are drawn. \
            A failed run is a row with status `failed` and its error; the sweep goes on.\n\n\
            DIR holding another sweep's rows (or this sweep's after its file, model or scenario \
            changed) is refused: pass --fresh to replace them, or another --out."
    )]
    Sweep(SweepArgs),
}

/// `orrery equations`.
#[derive(Debug, Args)]
pub struct EquationsArgs {
    /// The model: a `.gear` file or a built-in model name
    #[arg(value_name = "MODEL")]
    pub model: PathBuf,
    /// Print the member balances and element equations as a LaTeX `align*` block (needs amsmath)
    #[arg(long)]
    pub latex: bool,
}

/// `orrery ratios`.
#[derive(Debug, Args)]
pub struct RatiosArgs {
    /// The model: a `.gear` file or a built-in model name
    #[arg(value_name = "MODEL")]
    pub model: PathBuf,
    /// Every combination of shift elements that leaves one degree of freedom, sorted by ratio, instead of the shift matrix
    #[arg(long)]
    pub all_combinations: bool,
    /// Print JSON: {"gears":[{"name","elements","ratio","dof","idle"}, …]}
    #[arg(long)]
    pub json: bool,
}

/// `orrery statics`.
#[derive(Debug, Args)]
pub struct StaticsArgs {
    /// The model: a `.gear` file or a built-in model name
    #[arg(value_name = "MODEL")]
    pub model: PathBuf,
    /// Print JSON: {"gears":[{"name","ratio","elements","gearsets","output"}, …]}
    #[arg(long)]
    pub json: bool,
}

/// `orrery efficiency`.
#[derive(Debug, Args)]
pub struct EfficiencyArgs {
    /// The model: a `.gear` file or a built-in model name
    #[arg(value_name = "MODEL")]
    pub model: PathBuf,
    /// Only this gear of the shift matrix (`R`, `1`, …)
    #[arg(long, value_name = "N")]
    pub gear: Option<String>,
    /// Print JSON: {"gears":[{"name","engaged","ratio","efficiency","output","sets"}, …]}
    #[arg(long)]
    pub json: bool,
}

/// `orrery check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The model: a `.gear` file or a built-in model name
    #[arg(value_name = "MODEL")]
    pub model: PathBuf,
}

/// `orrery simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The model: a `.gear` file (run by the interpreter) or a built-in model name (run as generated code) [default: nine-speed]
    #[arg(value_name = "MODEL", conflicts_with = "model_option")]
    pub model: Option<PathBuf>,
    /// The model, as an option (same as MODEL)
    #[arg(long = "model", id = "model_option", value_name = "FILE|NAME")]
    pub model_option: Option<PathBuf>,
    /// The scenario: a TOML file, a built-in name (`take-off`, `shift-4-5`, `full-throttle`, `simpson-1-2-3`), or `run-up` (generated for any model: full throttle through every forward gear) [default: full-throttle for nine-speed, run-up for other models]
    #[arg(long, value_name = "FILE|NAME")]
    pub scenario: Option<PathBuf>,
    /// Output directory (created if missing) for results.csv, columns.json, summary.json and plots
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Do not render plots
    #[arg(long)]
    pub no_plots: bool,
}

/// `orrery sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The sweep file (TOML)
    #[arg(value_name = "SWEEP.toml")]
    pub sweep: PathBuf,
    /// The store directory (created if missing; resumed if it holds this sweep)
    #[arg(long, value_name = "DIR", default_value = "sweep-out")]
    pub out: PathBuf,
    /// Worker threads [default: all cores]
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub jobs: Option<u16>,
    /// Delete the rows a store in DIR already holds (of this or another sweep) and start over
    #[arg(long)]
    pub fresh: bool,
    /// Do not draw the figures
    #[arg(long)]
    pub no_plots: bool,
}

/// `orrery powerflow`.
#[derive(Debug, Args)]
pub struct PowerflowArgs {
    /// The model: a `.gear` file or a built-in model name [default: nine-speed]
    #[arg(value_name = "MODEL", conflicts_with = "model_option")]
    pub model: Option<PathBuf>,
    /// The model, as an option (same as MODEL)
    #[arg(long = "model", id = "model_option", value_name = "FILE|NAME")]
    pub model_option: Option<PathBuf>,
    /// The gear of the shift matrix (`R`, `1`, …)
    #[arg(long, value_name = "N")]
    pub gear: String,
    /// Print JSON: {"gear","source","input_power_w","branches","splits","merges","loops"}
    #[arg(long)]
    pub json: bool,
    /// Write an SVG diagram of the flow (in the style of the paper's Fig. 4)
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Write the flow graph as Graphviz DOT
    #[arg(long, value_name = "FILE")]
    pub dot: Option<PathBuf>,
    /// Where the flow comes from [default: steady-state for the built-in nine-speed model, statics for others]
    #[arg(long, value_enum)]
    pub source: Option<FlowSource>,
    /// Ports whose |power| is at most this fraction of the input power carry no flow (statics; the steady state uses 1e-3)
    #[arg(long, value_name = "FRACTION", default_value_t = 1e-6, value_parser = non_negative)]
    pub threshold: f64,
}

/// The source of a power flow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FlowSource {
    /// Ideal lossless statics of the gear: unit input torque at unit input speed (any model)
    Statics,
    /// The simulated steady state of the gear at full throttle from mid-range input speed (any model with an engine; takes a simulation)
    SteadyState,
}

impl SimulateArgs {
    /// MODEL or `--model`, default the nine-speed vehicle.
    pub fn model(&self) -> PathBuf {
        self.model
            .clone()
            .or_else(|| self.model_option.clone())
            .unwrap_or_else(|| PathBuf::from(super::model::DEFAULT))
    }
}

impl PowerflowArgs {
    /// MODEL or `--model`, default the nine-speed vehicle.
    pub fn model(&self) -> PathBuf {
        self.model
            .clone()
            .or_else(|| self.model_option.clone())
            .unwrap_or_else(|| PathBuf::from(super::model::DEFAULT))
    }
}

/// A finite number ≥ 0.
fn non_negative(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(_) => Err(format!("expected a finite number >= 0, found `{text}`")),
        Err(e) => Err(format!("`{text}` is not a number: {e}")),
    }
}
