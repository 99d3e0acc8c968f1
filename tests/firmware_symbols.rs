//! The firmware build links no allocator: builds `orrery-firmware` as a
//! `no_std` static library (feature `panic-handler`, panic = "abort", in its
//! own target directory so as not to wait for the lock of the one running
//! this test) and reads the archive's symbol table with `nm`.
//!
//! With `--nocapture` it also prints the code size of the model and
//! integrator (the `.text` of the archive members compiled from
//! `orrery-firmware` and `orrery-runtime`, and the largest functions), the
//! figures quoted in `BENCHMARKS.md`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Symbols of a heap: Rust's global-allocator shims and the C allocator.
const ALLOCATOR_SYMBOLS: [&str; 13] = [
    "__rust_alloc",
    "__rust_alloc_zeroed",
    "__rust_realloc",
    "__rust_dealloc",
    "__rust_alloc_error_handler",
    "__rg_alloc",
    "__rdl_alloc",
    "malloc",
    "calloc",
    "realloc",
    "free",
    "posix_memalign",
    "aligned_alloc",
];

fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// What the build produced: the static library, and the rlibs of the
/// firmware and of the runtime it links.
struct Artifacts {
    staticlib: PathBuf,
    rlibs: Vec<PathBuf>,
}

/// Builds the static library (and the rlib) and returns the paths cargo
/// reports for them.
fn build() -> Artifacts {
    let root = workspace_root();
    let target_dir = root.join("target").join("firmware-symbols");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| env!("CARGO").into());
    let out = Command::new(cargo)
        .current_dir(&root)
        .env("CARGO_PROFILE_RELEASE_PANIC", "abort")
        .args(["rustc", "-p", "orrery-firmware", "--release", "--lib"])
        .args([
            "--crate-type",
            "staticlib,rlib",
            "--features",
            "panic-handler",
        ])
        .args(["--message-format", "json"])
        .arg("--target-dir")
        .arg(&target_dir)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "building the firmware static library failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut staticlib = None;
    let mut rlibs = Vec::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Ok(msg) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        if msg["reason"] != "compiler-artifact" {
            continue;
        }
        let name = msg["target"]["name"].as_str().unwrap_or("");
        // The target's own units (the build script's dependencies are
        // built unoptimised for the host).
        if msg["profile"]["opt_level"] != "3" {
            continue;
        }
        for f in msg["filenames"].as_array().into_iter().flatten() {
            let f = PathBuf::from(f.as_str().unwrap_or(""));
            let ext = f.extension().and_then(|e| e.to_str());
            match (name, ext) {
                ("orrery_firmware", Some("a")) => staticlib = Some(f),
                ("orrery_firmware" | "orrery_runtime", Some("rlib")) => rlibs.push(f),
                _ => {}
            }
        }
    }
    let staticlib = staticlib.expect("cargo reports the static library");
    assert!(staticlib.is_file(), "{} was not built", staticlib.display());
    assert_eq!(rlibs.len(), 2, "{rlibs:?}");
    Artifacts { staticlib, rlibs }
}

/// Runs a binutils tool on the archive.
fn tool(name: &str, args: &[&str], lib: &Path) -> String {
    let out = Command::new(name)
        .args(args)
        .arg(lib)
        .output()
        .unwrap_or_else(|e| panic!("`{name}` (binutils) is needed to read the archive: {e}"));
    // An rlib's `lib.rmeta` member has no symbols, which nm reports (and
    // older versions turn into a failure status): judge by the output.
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success() || !stdout.is_empty(),
        "{name} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The symbol names (defined and undefined) of every archive member.
fn symbol_names(nm_output: &str) -> Vec<&str> {
    nm_output
        .lines()
        .filter_map(|l| l.split_whitespace().last())
        .filter(|s| !s.ends_with(':'))
        .collect()
}

fn assert_no_allocator(lib: &Path) -> usize {
    let raw = tool("nm", &["-A"], lib);
    let names = symbol_names(&raw);
    let found: Vec<&&str> = names
        .iter()
        .filter(|n| ALLOCATOR_SYMBOLS.contains(n))
        .collect();
    assert!(
        found.is_empty(),
        "allocator symbols in {}: {found:?}",
        lib.display()
    );
    names.len()
}

#[test]
fn the_firmware_static_library_has_no_allocator() {
    let art = build();

    // The static library: the whole link closure (core, compiler_builtins,
    // libm, the runtime, the firmware). It exports no Rust function (plain
    // Rust functions only: `#[unsafe(no_mangle)]` is unsafe code, which the
    // workspace forbids), so its firmware member holds just the panic
    // handler; the model and integrator code is checked in the rlibs.
    let n = assert_no_allocator(&art.staticlib);
    assert!(n > 1000, "too few symbols in the static library: {n}");

    // The rlibs: the generated model and the integrator monomorphised in
    // the firmware's object, the runtime's own functions.
    for rlib in &art.rlibs {
        assert_no_allocator(rlib);
    }
    let firmware = art
        .rlibs
        .iter()
        .find(|p| p.to_string_lossy().contains("orrery_firmware"))
        .expect("the firmware rlib");
    // Not vacuous: the firmware's own functions are there.
    let demangled = tool("nm", &["-C", "--defined-only"], firmware);
    for needle in [
        "orrery_firmware::Drive::step",
        "orrery_firmware::launch",
        "orrery_firmware::derivative",
        "Integrator<_>::step_fixed",
        "System<29_usize>>::jacobian",
    ] {
        assert!(demangled.contains(needle), "{needle} is not in the rlib");
    }

    report_code_size(&art.rlibs);
}

/// Prints the `.text` of the firmware's and the runtime's objects (the
/// model and the integrator; `libm`'s functions come on top) and the
/// largest functions.
fn report_code_size(rlibs: &[PathBuf]) {
    let mut total = 0u64;
    for rlib in rlibs {
        let size = tool("size", &["-A"], rlib);
        let text: u64 = size
            .lines()
            .filter(|l| l.starts_with(".text"))
            .filter_map(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
            .sum();
        let name = rlib.file_name().unwrap_or_default().to_string_lossy();
        eprintln!("{name}: .text {text} bytes");
        total += text;
    }
    eprintln!("model + integrator .text: {total} bytes");
    let mut funcs: Vec<(u64, String)> = Vec::new();
    for rlib in rlibs {
        let sized = tool("nm", &["-C", "-S", "--defined-only"], rlib);
        funcs.extend(sized.lines().filter_map(|l| {
            let mut f = l.splitn(4, ' ');
            let (_addr, sz, ty, name) = (f.next()?, f.next()?, f.next()?, f.next()?);
            if !(ty == "T" || ty == "t") {
                return None;
            }
            Some((u64::from_str_radix(sz, 16).ok()?, name.to_string()))
        }));
    }
    funcs.sort_by_key(|f| std::cmp::Reverse(f.0));
    for (sz, name) in funcs.iter().take(10) {
        eprintln!("{sz:>8} bytes  {name}");
    }
}
