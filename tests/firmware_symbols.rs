//! The firmware build links no allocator: builds `orrery-firmware` as a
//! `no_std` static library (feature `panic-handler`, panic = "abort", in its
//! own target directory so as not to wait for the lock of the one running
//! this test) for the host and for the microcontroller target
//! `thumbv7em-none-eabihf` (Cortex-M4F/M7), and reads the archives' symbol
//! tables with `nm`. The thumb target is installed with rustup if it is
//! missing (as `.ci/firmware.sh` does before the tests); if that fails, the
//! test fails: it never skips. The C header `firmware/include/orrery_fw.h` is
//! checked against the archive's exported symbols and the Rust constants.
//!
//! With `--nocapture` it also prints the code size of the model and
//! integrator per target (`.text`/`.rodata`/`.data`/`.bss` of the archive
//! members compiled from `orrery-firmware` and `orrery-runtime`, and the
//! largest functions), the figures quoted in `BENCHMARKS.md`.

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

/// The microcontroller target CI builds the firmware for.
const THUMB: &str = "thumbv7em-none-eabihf";

/// Installs `target` with rustup if it is missing, so the README's test
/// command works on a fresh machine (`.ci/firmware.sh` does the same before
/// the tests). Fails loudly if it cannot: this test never skips.
fn ensure_target_installed(target: &str) {
    let installed = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .expect("rustup runs (the firmware's microcontroller build needs it)");
    assert!(
        installed.status.success(),
        "`rustup target list --installed` failed:\n{}",
        String::from_utf8_lossy(&installed.stderr)
    );
    if String::from_utf8_lossy(&installed.stdout)
        .lines()
        .any(|l| l.trim() == target)
    {
        return;
    }
    let add = Command::new("rustup")
        .args(["target", "add", target])
        .output()
        .expect("rustup runs");
    assert!(
        add.status.success(),
        "cannot install the Rust target {target} (`rustup target add {target}`):\n{}",
        String::from_utf8_lossy(&add.stderr)
    );
}

/// Builds the static library (and the rlib), for the host or for `target`,
/// and returns the paths cargo reports for them.
fn build(target: Option<&str>) -> Artifacts {
    let root = workspace_root();
    let target_dir = root.join("target").join("firmware-symbols");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| env!("CARGO").into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(&root)
        .env("CARGO_PROFILE_RELEASE_PANIC", "abort")
        .args(["rustc", "-p", "orrery-firmware", "--release", "--lib"]);
    if let Some(t) = target {
        cmd.args(["--target", t]);
    }
    let out = cmd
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
        "building the firmware static library for {} failed (for {THUMB}: is the target \
         installed? `.ci/firmware.sh` or `rustup target add {THUMB}` installs it):\n{}",
        target.unwrap_or("the host"),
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
    let art = build(None);

    // The static library: the whole link closure (core, compiler_builtins,
    // libm, the runtime, the firmware).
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
        "rosenbrock::Core<D,W>::step_fixed",
        "System<29_usize>>::jacobian",
    ] {
        assert!(demangled.contains(needle), "{needle} is not in the rlib");
    }
    check_header(&art.staticlib);

    report_code_size("x86-64", &art);
}

/// The same for the Cortex-M4F/M7 target: it builds (`no_std`, panic =
/// "abort"), links no allocator and exports the C interface.
#[test]
fn the_thumbv7em_static_library_builds_and_has_no_allocator() {
    ensure_target_installed(THUMB);
    let art = build(Some(THUMB));
    let n = assert_no_allocator(&art.staticlib);
    assert!(
        n > 1000,
        "too few symbols in the {THUMB} static library: {n}"
    );
    for rlib in &art.rlibs {
        assert_no_allocator(rlib);
    }
    // An ARM archive, not the host's: every member's ELF header says so.
    let headers = tool("readelf", &["-h"], &art.staticlib);
    let machines: Vec<&str> = headers
        .lines()
        .filter_map(|l| l.trim().strip_prefix("Machine:"))
        .map(str::trim)
        .collect();
    assert!(
        !machines.is_empty() && machines.iter().all(|m| *m == "ARM"),
        "not an ARM archive: machines {:?}",
        machines.iter().take(3).collect::<Vec<_>>()
    );
    check_header(&art.staticlib);
    report_code_size(THUMB, &art);
}

/// The exported `orrery_fw_*` functions of the archive are exactly those
/// declared in `firmware/include/orrery_fw.h`, and the header's constants
/// equal the `pub const`s of `firmware/src/ffi.rs`.
fn check_header(lib: &Path) {
    let root = workspace_root();
    let header = std::fs::read_to_string(root.join("firmware/include/orrery_fw.h"))
        .expect("firmware/include/orrery_fw.h");
    let rust = std::fs::read_to_string(root.join("firmware/src/ffi.rs")).expect("ffi.rs");
    let mut declared: Vec<String> = header
        .lines()
        .filter(|l| l.trim_end().ends_with(");") && !l.trim_start().starts_with('*'))
        .filter_map(|l| {
            let i = l.find("orrery_fw_")?;
            let name = &l[i..];
            let end = name.find('(')?;
            Some(name[..end].to_string())
        })
        .collect();
    declared.sort();
    declared.dedup();
    let syms = tool("nm", &["--defined-only", "-g"], lib);
    let mut defined: Vec<String> = syms
        .lines()
        .filter_map(|l| {
            let mut f = l.split_whitespace().rev();
            let (name, ty) = (f.next()?, f.next()?);
            (ty == "T" && name.starts_with("orrery_fw_")).then(|| name.to_string())
        })
        .collect();
    defined.sort();
    defined.dedup();
    assert!(
        declared.len() >= 14,
        "too few functions in the header: {declared:?}"
    );
    assert_eq!(declared, defined, "header declarations vs archive exports");
    let mut constants = 0;
    for line in header.lines() {
        let Some(rest) = line.strip_prefix("#define ORRERY_FW_") else {
            continue;
        };
        let mut f = rest.split_whitespace();
        let (Some(name), Some(value)) = (f.next(), f.next()) else {
            continue;
        };
        let value = value
            .trim_matches(|c| c == '(' || c == ')')
            .trim_end_matches('u');
        let decl = rust
            .lines()
            .find(|l| l.starts_with(&format!("pub const ORRERY_FW_{name}:")))
            .unwrap_or_else(|| panic!("ORRERY_FW_{name} is not a constant in ffi.rs"));
        let rust_value = decl
            .rsplit('=')
            .next()
            .unwrap_or("")
            .trim()
            .trim_end_matches(';');
        assert_eq!(
            value, rust_value,
            "ORRERY_FW_{name}: header {value}, Rust {rust_value}"
        );
        constants += 1;
    }
    assert!(constants >= 13, "only {constants} constants checked");
}

/// `.text`, `.rodata`, `.data` and `.bss` bytes of one archive member (the
/// sum over its per-function sections).
fn sections(size_output: &str, member: &str) -> [u64; 4] {
    let mut out = [0u64; 4];
    let mut inside = false;
    for line in size_output.lines() {
        if line.contains("(ex ") {
            inside = line.starts_with(member);
            continue;
        }
        if !inside {
            continue;
        }
        let mut f = line.split_whitespace();
        let (Some(name), Some(sz)) = (f.next(), f.next().and_then(|v| v.parse::<u64>().ok()))
        else {
            continue;
        };
        for (k, prefix) in [".text", ".rodata", ".data", ".bss"].iter().enumerate() {
            if name == *prefix || name.starts_with(&format!("{prefix}.")) {
                out[k] += sz;
            }
        }
    }
    out
}

/// Prints the sizes of the firmware's and the runtime's members of the
/// static library (model, integrator and C interface; `libm`'s functions
/// come on top) and the largest functions.
fn report_code_size(target: &str, art: &Artifacts) {
    let size = tool("size", &["-A"], &art.staticlib);
    let mut total = [0u64; 4];
    for member in ["orrery_firmware-", "orrery_runtime-"] {
        let s = sections(&size, member);
        eprintln!(
            "{target} {member}: .text {} .rodata {} .data {} .bss {} bytes",
            s[0], s[1], s[2], s[3]
        );
        for k in 0..4 {
            total[k] += s[k];
        }
    }
    eprintln!(
        "{target} model + integrator + C interface: .text {} .rodata {} .data {} .bss {} bytes",
        total[0], total[1], total[2], total[3]
    );
    assert!(
        total[0] > 10_000,
        "{target}: .text {} bytes is too small to hold the model",
        total[0]
    );
    report_functions(&art.rlibs);
}

/// Prints the largest functions of the rlibs.
fn report_functions(rlibs: &[PathBuf]) {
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
