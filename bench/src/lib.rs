//! orrery's benchmarks (`benches/`, results in `BENCHMARKS.md` at the
//! workspace root), kept out of the root crate so that `cargo test
//! --workspace` does not build diffsol (and faer, which it pulls in):
//! criterion and diffsol are optional dependencies behind the `bench`
//! feature, which every bench target requires. `cargo test -p orrery-bench`
//! checks what the benchmarks measure (`tests/bench_support.rs`) without
//! them.
#![forbid(unsafe_code)]

/// The test fixtures the scale benchmark runs as generated code
/// (`tests/fixtures/lepelletier.gear`, `tests/fixtures/ten_speed.gear`, each
/// with its audit variant), compiled by `build.rs`; only with the `bench`
/// feature.
#[cfg(feature = "bench")]
pub mod models {
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}
