//! `orrery equations`: the equation listing, or its LaTeX rendering.

use crate::cli::CliError;
use crate::cli::args::EquationsArgs;
use crate::cli::{latex, model, output};

/// Runs the command.
pub fn run(args: &EquationsArgs) -> Result<(), CliError> {
    let model = model::load(&args.model)?;
    let listing = model.compiled.listing();
    if args.latex {
        output::stdout(&latex::listing_to_latex(&listing))
    } else {
        output::stdout(&listing)
    }
}
