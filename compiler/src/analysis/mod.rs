//! Analysis (stub; being written).

use crate::diagnostic::Diagnostic;
use crate::topology::Topology;

/// Errors for gears of the shift matrix that leave other than one degree of freedom.
pub fn gear_diagnostics(topo: &Topology) -> Vec<Diagnostic> {
    let _ = topo;
    Vec::new()
}
