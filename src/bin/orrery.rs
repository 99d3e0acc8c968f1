//! The `orrery` command line (being written).
fn main() {}
