//! `orrery fmu`: export a model (built-in name or `.gear` file) as an FMI
//! 2.0 FMU.
//!
//! The FMU's binary is the prebuilt generic library of crate `orrery-fmu`
//! (`cargo build --release -p orrery-fmu` makes
//! `target/release/liborrery_fmu.so`), copied under the model's
//! identifier; it compiles the FMU's `resources/model.gear` when the host
//! instantiates it, so exporting needs no Rust toolchain and no code
//! generation. The library is taken from `--library`, else from the
//! environment variable `ORRERY_FMU_LIBRARY`, else from next to the
//! `orrery` executable.

use crate::cli::CliError;
use crate::cli::model;
use clap::{Args, ValueEnum};
use orrery_fmu::Interfaces;
use orrery_fmu::package::{self, Export};
use orrery_fmu::xml::Experiment;
use std::path::{Path, PathBuf};

/// The environment variable naming the generic FMU library.
pub const LIBRARY_ENV: &str = "ORRERY_FMU_LIBRARY";
/// The library's file name as cargo builds it.
pub const LIBRARY_FILE: &str = "liborrery_fmu.so";

/// `orrery fmu`.
#[derive(Debug, Args)]
pub struct FmuArgs {
    /// The model: a `.gear` file or a built-in model name
    #[arg(value_name = "MODEL")]
    pub model: PathBuf,
    /// The FMU to write (replaced atomically; nothing is written on error)
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// FMI version (only 2.0)
    #[arg(long, value_name = "VERSION", default_value = "2.0")]
    pub fmi: String,
    /// Interfaces the FMU provides
    #[arg(long, value_enum, default_value_t = FmuKind::Both)]
    pub kind: FmuKind,
    /// The generic FMU library [default: $ORRERY_FMU_LIBRARY, else liborrery_fmu.so next to the orrery executable]
    #[arg(long, value_name = "FILE")]
    pub library: Option<PathBuf>,
    /// Stop time of the DefaultExperiment, s
    #[arg(long, value_name = "SECONDS", default_value_t = 3.0, value_parser = positive)]
    pub stop_time: f64,
}

/// `--kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FmuKind {
    /// Model Exchange
    Me,
    /// Co-Simulation
    Cs,
    /// Both
    Both,
}

fn positive(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(_) => Err(format!("expected a finite number > 0, found `{text}`")),
        Err(e) => Err(format!("`{text}` is not a number: {e}")),
    }
}

/// Where the library is: the path and how it was found (for messages).
fn find_library(args: &FmuArgs) -> Result<(PathBuf, String), CliError> {
    if let Some(p) = &args.library {
        return Ok((p.clone(), "--library".into()));
    }
    if let Some(p) = std::env::var_os(LIBRARY_ENV) {
        return Ok((PathBuf::from(p), format!("${LIBRARY_ENV}")));
    }
    let exe = std::env::current_exe()
        .map_err(|e| CliError::new(format!("cannot locate the orrery executable: {e}")))?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let candidate = dir.join(LIBRARY_FILE);
    if candidate.is_file() {
        return Ok((candidate, "next to the orrery executable".into()));
    }
    Err(CliError::new(format!(
        "cannot find the generic FMU library: no --library, no ${LIBRARY_ENV}, and no `{}`; \
         build it with `cargo build --release -p orrery-fmu` (it is \
         target/release/{LIBRARY_FILE}) and pass it with --library",
        candidate.display()
    )))
}

/// Runs the command.
pub fn run(args: &FmuArgs) -> Result<(), CliError> {
    if args.fmi != "2.0" {
        return Err(CliError::new(format!(
            "--fmi {}: only FMI 2.0 is supported",
            args.fmi
        )));
    }
    let model = model::load(&args.model)?;
    let (library_path, how) = find_library(args)?;
    let library = std::fs::read(&library_path).map_err(|e| {
        CliError::new(format!(
            "cannot read the FMU library `{}` ({how}): {e}",
            library_path.display()
        ))
    })?;
    package::check_library(&library_path, &library).map_err(|e| CliError::new(e.0))?;
    let interfaces = match args.kind {
        FmuKind::Me => Interfaces::ModelExchange,
        FmuKind::Cs => Interfaces::CoSimulation,
        FmuKind::Both => Interfaces::Both,
    };
    let export = Export {
        compiled: &model.compiled,
        library: &library,
        interfaces,
        experiment: Experiment {
            stop: args.stop_time,
            ..Experiment::default()
        },
    };
    let bytes =
        package::fmu_bytes(&export).map_err(|e| CliError::new(format!("{}: {e}", model.origin)))?;
    // All or nothing, and a killed export's temporary is swept by the
    // next command that writes into the directory (see `cli::output`).
    crate::cli::output::write_all_or_nothing(&[(args.out.clone(), bytes)])?;
    let d = model.compiled.description();
    crate::cli::output::stdout(&format!(
        "wrote {} (FMI 2.0 {}, model `{}`: {} states, {} inputs, {} outputs, {} parameters)\n",
        args.out.display(),
        match args.kind {
            FmuKind::Me => "Model Exchange",
            FmuKind::Cs => "Co-Simulation",
            FmuKind::Both => "Model Exchange and Co-Simulation",
        },
        d.name,
        d.states.len(),
        d.inputs.len(),
        d.outputs.len(),
        d.params.len()
    ))
}
