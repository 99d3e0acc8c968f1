//! Where the benchmarks find criterion's medians after it ran: every bench
//! sets criterion's output directory to [`criterion_home`] (the workspace's
//! `target/criterion`, not this package's: cargo runs benches in the package
//! directory, where criterion's default would put them) and reads its
//! `estimates.json` files back to print the summary tables.

use std::path::PathBuf;
use std::time::SystemTime;

/// Criterion's output directory: `CRITERION_HOME`, else
/// `$CARGO_TARGET_DIR/criterion`, else the workspace's `target/criterion`.
pub fn criterion_home() -> PathBuf {
    if let Some(h) = std::env::var_os("CRITERION_HOME") {
        return PathBuf::from(h);
    }
    if let Some(t) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(t).join("criterion");
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("target")
        .join("criterion")
}

/// Criterion's median (ns) of `group/id` from this process's run, if any
/// (a file older than `since` was not measured by this run: filtered out).
pub fn median_ns(group: &str, id: &str, since: SystemTime) -> Option<f64> {
    let path = criterion_home()
        .join(group)
        .join(id)
        .join("new")
        .join("estimates.json");
    let meta = std::fs::metadata(&path).ok()?;
    if meta.modified().ok()? < since {
        return None;
    }
    let text = std::fs::read_to_string(&path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["median"]["point_estimate"].as_f64()
}
