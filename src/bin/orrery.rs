//! The `orrery` command line: the equations, gear ratios, static torques and
//! power flows of a `.gear` model, its diagnostics, and simulations of the
//! built-in nine-speed vehicle. `orrery --help` lists the subcommands; the
//! code lives in `src/cli/`.

#[path = "../cli/mod.rs"]
mod cli;

fn main() -> std::process::ExitCode {
    cli::run()
}
