//! `orrery equations --latex` compiles: the block is wrapped in a minimal
//! amsmath document and run through `pdflatex`. The project does not
//! install TeX, so the test is ignored by default: run it with
//! `cargo test --test cli_latex -- --ignored` on a machine with pdflatex.

use std::fs;
use std::process::{Command, Stdio};

fn has_pdflatex() -> bool {
    Command::new("pdflatex")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
#[ignore = "needs pdflatex, which the project does not install"]
fn latex_listing_compiles_with_pdflatex() {
    assert!(has_pdflatex(), "pdflatex not found");
    for model in ["nine-speed", "simpson"] {
        let out = Command::new(env!("CARGO_BIN_EXE_orrery"))
            .args(["equations", model, "--latex"])
            .output()
            .expect("orrery runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let block = String::from_utf8(out.stdout).expect("UTF-8");
        let dir = tempfile::tempdir().unwrap();
        let doc = format!(
            "\\documentclass{{article}}\n\\usepackage{{amsmath}}\n\\begin{{document}}\n{block}\\end{{document}}\n"
        );
        fs::write(dir.path().join("eq.tex"), doc).unwrap();
        let run = Command::new("pdflatex")
            .args(["-interaction=nonstopmode", "-halt-on-error", "eq.tex"])
            .current_dir(dir.path())
            .stdin(Stdio::null())
            .output()
            .expect("pdflatex runs");
        let log = String::from_utf8_lossy(&run.stdout);
        assert!(
            run.status.success(),
            "{model}: pdflatex failed:\n{}",
            log.lines()
                .filter(|l| l.starts_with('!') || l.starts_with("l."))
                .collect::<Vec<_>>()
                .join("\n")
        );
        assert!(dir.path().join("eq.pdf").is_file());
    }
}
