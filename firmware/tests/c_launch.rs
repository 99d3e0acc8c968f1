//! The C interface from C: builds the host static library (panic = abort,
//! feature `panic-handler`), compiles `firmware/c/launch.c` with the system
//! C compiler (`cc`, or `$CC`) against it and `firmware/include/orrery_fw.h`,
//! runs it, and compares FC1's lock-up time and the final speeds it prints
//! with the same launch run in Rust through `Drive` here, and with the
//! adaptive run of the paper's exact model (an independent check).

use orrery_firmware::{Drive, H, N, nine_speed, take_off_commands, take_off_state};
use orrery_runtime::{InputSignals, Integrator, Method, Options};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the workspace root")
        .to_path_buf()
}

/// The host static library, built like `tests/firmware_symbols.rs` builds it
/// (same command and target directory, so one build serves both).
fn staticlib() -> PathBuf {
    let target_dir = root().join("target").join("firmware-symbols");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(root())
        .env("CARGO_PROFILE_RELEASE_PANIC", "abort")
        .args(["rustc", "-p", "orrery-firmware", "--release", "--lib"])
        .args([
            "--crate-type",
            "staticlib,rlib",
            "--features",
            "panic-handler",
        ])
        .arg("--target-dir")
        .arg(&target_dir)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "building the firmware static library failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lib = target_dir.join("release").join("liborrery_firmware.a");
    assert!(lib.is_file(), "{} was not built", lib.display());
    lib
}

/// FC1's lock-up (|slip| < 0.5 rad/s with clamp force from then on) and the
/// final state of the launch in Rust, the loop of `launch.c`.
fn rust_launch() -> (f64, [f64; N]) {
    let mut drive = Drive::new(take_off_state()).expect("options");
    let mut last_slipping = 0.0;
    for k in 0..3000 {
        drive.set_commands(take_off_commands(drive.time()));
        drive.step().expect("the step succeeds");
        let out = drive.outputs();
        if !(out.slip_FC1.abs() < 0.5 && out.F_N_FC1 > 0.0) {
            last_slipping = (k + 1) as f64 * 1e-3;
        }
    }
    (last_slipping + 1e-3, *drive.state())
}

/// The take-off ramp as a continuous signal, for the adaptive reference.
struct Ramp;

impl InputSignals<7> for Ramp {
    fn eval(&self, t: f64, u: &mut [f64; 7], du: &mut [f64; 7]) {
        take_off_commands(t).eval(t, u, du);
        let r = &orrery_firmware::FC1_RAMP;
        for k in 1..r.len() {
            if t >= r[k - 1].0 && t < r[k].0 {
                du[nine_speed::input::p_cmd_FC1] = (r[k].1 - r[k - 1].1) / (r[k].0 - r[k - 1].0);
            }
        }
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        orrery_firmware::FC1_RAMP
            .iter()
            .map(|c| c.0)
            .find(|&c| c > t)
    }
}

/// FC1's lock-up and the final state of the exact model, adaptive at
/// rtol = atol = 1e-8 (lock detected on the same 1 ms grid).
fn reference_launch() -> (f64, [f64; N]) {
    let mut model = orrery::models::nine_speed::NineSpeed::new(Ramp);
    let mut x = take_off_state();
    let opts = Options::new(Method::Rodas4).with_tol(1e-8, 1e-8);
    let mut integ = Integrator::new(opts).expect("options");
    let mut last_slipping = 0.0;
    for k in 0..3000 {
        let t = k as f64 * H;
        if let Some(h) = integ.next_step_size() {
            integ.set_options(opts.with_h0(h)).expect("options");
        }
        integ
            .integrate(&mut model, t, &mut x, t + H, &mut ())
            .expect("the reference runs");
        let out = model.outputs(t + H, &x);
        if !(out.slip_FC1.abs() < 0.5 && out.F_N_FC1 > 0.0) {
            last_slipping = (k + 1) as f64 * 1e-3;
        }
    }
    (last_slipping + 1e-3, x)
}

#[test]
fn the_c_program_runs_the_launch_like_rust() {
    let lib = staticlib();
    let exe = lib.with_file_name("orrery_fw_launch");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let fw = root().join("firmware");
    let out = Command::new(&cc)
        .args(["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(fw.join("include"))
        .arg(fw.join("c").join("launch.c"))
        .arg(&lib)
        // The host's precompiled `core` is built for unwinding and keeps a
        // reference to `rust_eh_personality` in a section nothing uses;
        // `--gc-sections` drops it (a firmware link does the same).
        .args(["-Wl,--gc-sections", "-lm", "-o"])
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("the system C compiler `{cc}` is needed: {e}"));
    assert!(
        out.status.success(),
        "compiling launch.c failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&exe).output().expect("the C program runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "launch.c failed:\n{}{stdout}",
        String::from_utf8_lossy(&run.stderr)
    );
    let value = |name: &str| -> f64 {
        stdout
            .lines()
            .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.parse().ok())
            .unwrap_or_else(|| panic!("launch.c printed no `{name}`:\n{stdout}"))
    };

    let (lock, x) = rust_launch();
    let (ref_lock, xr) = reference_launch();
    let c_lock = value("lock_FC1");
    eprintln!(
        "FC1 locks at {c_lock:.3} s in C, {lock:.3} s in Rust, {ref_lock:.3} s in the adaptive reference"
    );
    assert!((1.0..1.5).contains(&lock), "FC1 locks at {lock} s");
    assert!(
        (c_lock - lock).abs() < 0.5e-3,
        "C {c_lock} s, Rust {lock} s"
    );
    assert!(
        (c_lock - ref_lock).abs() <= 5e-3,
        "C {c_lock} s, reference {ref_lock} s"
    );
    for (i, name) in nine_speed::STATE_NAMES.iter().enumerate() {
        let c = value(name);
        // The same library code on the same inputs: equal to rounding.
        assert!(
            (c - x[i]).abs() <= 1e-9 * x[i].abs().max(1e-6),
            "{name}: C {c}, Rust {}",
            x[i]
        );
        if name.starts_with("omega_") || *name == "v_vehicle" {
            eprintln!("{name}: C {c:.6}, Rust {:.6}, reference {:.6}", x[i], xr[i]);
            assert!(
                (c - xr[i]).abs() <= 0.01 * xr[i].abs().max(1.0),
                "{name}: C {c}, reference {}",
                xr[i]
            );
        }
    }
}
