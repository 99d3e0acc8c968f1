//! Writing an `.fmu` (feature `export`): the zip of
//!
//! ```text
//! modelDescription.xml
//! binaries/linux64/<modelIdentifier>.so   the generic library, renamed
//! resources/model.gear                    the declaration it compiles
//! documentation/index.html                what the FMU is, its interface
//! documentation/listing.txt               the equation listing
//! ```
//!
//! built in memory ([`fmu_bytes`]). Writing it is the caller's: `orrery fmu`
//! writes all or nothing through the command line's output module
//! (`src/cli/output.rs`: a temporary next to the target under a lock file,
//! renamed when complete, and a killed export's temporary removed by the
//! next command writing into that directory).

use crate::structure::Structure;
use crate::xml::{self, Experiment, Interfaces, escape};
use orrery_compiler::Compiled;
use std::collections::BTreeMap;
use std::fmt;
use std::io::Write;
use std::path::Path;

/// Why an FMU could not be written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExportError(pub String);

impl fmt::Display for ExportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ExportError {}

/// What to export.
#[derive(Clone, Copy)]
pub struct Export<'a> {
    /// The model.
    pub compiled: &'a Compiled,
    /// The generic FMU library (`liborrery_fmu.so`), as bytes.
    pub library: &'a [u8],
    /// Model Exchange, Co-Simulation or both.
    pub interfaces: Interfaces,
    /// The `DefaultExperiment`.
    pub experiment: Experiment,
}

/// Checks that `bytes` look like the generic library for linux64: a 64-bit
/// ELF file that contains the FMI entry points.
pub fn check_library(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let elf64 = bytes.len() > 5 && bytes[..4] == *b"\x7fELF" && bytes[4] == 2;
    if !elf64 {
        return Err(ExportError(format!(
            "`{}` is not a 64-bit ELF shared library (binaries/linux64 needs one)",
            path.display()
        )));
    }
    let needle = b"fmi2Instantiate";
    if !bytes.windows(needle.len()).any(|w| w == needle) {
        return Err(ExportError(format!(
            "`{}` does not export fmi2Instantiate: not the orrery FMU library \
             (build it with `cargo build --release -p orrery-fmu`)",
            path.display()
        )));
    }
    Ok(())
}

/// Every FMI variable name must be unique; the names come from the
/// declaration, so a clash (an output named like a state's `der(…)`, a
/// parameter named like an output) is reported with both roles.
fn check_names(c: &Compiled) -> Result<(), ExportError> {
    let d = c.description();
    let mut seen: BTreeMap<String, &str> = BTreeMap::new();
    let mut clash = Vec::new();
    let names = d
        .states
        .iter()
        .map(|v| (v.name.clone(), "state"))
        .chain(
            d.states
                .iter()
                .map(|v| (format!("der({})", v.name), "state derivative")),
        )
        .chain(d.inputs.iter().map(|v| (v.name.clone(), "input")))
        .chain(d.outputs.iter().map(|v| (v.name.clone(), "output")))
        .chain(d.params.iter().map(|v| (v.name.clone(), "parameter")));
    for (name, role) in names {
        if let Some(first) = seen.insert(name.clone(), role) {
            clash.push(format!("`{name}` ({first} and {role})"));
        }
    }
    if clash.is_empty() {
        Ok(())
    } else {
        Err(ExportError(format!(
            "model `{}`: FMI variable names must be unique, but {} occur twice",
            d.name,
            clash.join(", ")
        )))
    }
}

/// The documentation page.
fn index_html(c: &Compiled, s: &Structure, identifier: &str, interfaces: Interfaces) -> String {
    let d = c.description();
    let l = s.layout;
    let kinds = match interfaces {
        Interfaces::ModelExchange => "Model Exchange",
        Interfaces::CoSimulation => "Co-Simulation",
        Interfaces::Both => "Model Exchange and Co-Simulation",
    };
    let mut inputs = String::new();
    for v in &d.inputs {
        inputs.push_str(&format!(
            "<li><code>{}</code> [{}]: {}</li>\n",
            escape(&v.name),
            escape(&xml::fmi_unit(v.unit)),
            escape(&v.doc)
        ));
    }
    let load = if d.vehicle.is_some() {
        "The load side is the vehicle of the declaration (prop shafts, wheels with tires, body): \
         the FMU is a whole vehicle driveline driven by the throttle and the clutch pressure \
         commands; its outputs include the vehicle speed and every shaft and wheel quantity."
    } else if !d.rig_loads.is_empty() {
        "The load side is the declaration's viscous test-rig load."
    } else {
        "The declaration has no load on the output."
    };
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{name}</title></head><body>\n\
         <h1>{name}</h1>\n<p>{doc}</p>\n\
         <p>FMI 2.0 {kinds} FMU (<code>{id}</code>) exported by orrery-fmu {ver}: {n} continuous \
         states, {m} inputs, {o} outputs, {p} parameters. The binary compiles \
         <code>resources/model.gear</code> at instantiation and evaluates its equations with the \
         analytic Jacobian; Co-Simulation integrates with Rodas4 (adaptive inside each \
         communication step, relative tolerance from fmi2SetupExperiment, default 1e-6, absolute \
         tolerance = relative × each state's nominal). Inputs may be interpolated linearly \
         (fmi2SetRealInputDerivatives).</p>\n\
         <p>{load}</p>\n<h2>Inputs</h2>\n<ul>\n{inputs}</ul>\n\
         <p>States start at 0 (set their start values for another operating point). Parameters \
         marked tunable may change between steps; the others are structural.</p>\n\
         <h2>Equations</h2>\n<pre>{listing}</pre>\n</body></html>\n",
        name = escape(&d.name),
        doc = escape(&c.docs.join(" ")),
        id = escape(identifier),
        ver = env!("CARGO_PKG_VERSION"),
        n = l.n,
        m = l.m,
        o = l.outputs,
        p = l.params,
        listing = escape(&c.listing()),
    )
}

/// The `.fmu` archive as bytes.
pub fn fmu_bytes(e: &Export<'_>) -> Result<Vec<u8>, ExportError> {
    let c = e.compiled;
    check_names(c)?;
    let name = c.equations.name.clone();
    let identifier = crate::model_identifier(&name).ok_or_else(|| {
        ExportError(format!(
            "model name `{name}` is not a C identifier, which FMI needs as modelIdentifier"
        ))
    })?;
    let s = Structure::new(c);
    if s.rhs_reads_input_rates && e.interfaces.me() {
        return Err(ExportError(format!(
            "model `{name}`: its derivatives read input rates du/dt, which Model Exchange \
             cannot pass; export Co-Simulation only (--kind cs)"
        )));
    }
    let guid = crate::guid(&c.source);
    let md = xml::model_description(c, &s, identifier, &guid, e.interfaces, &e.experiment);
    let files: Vec<(String, Vec<u8>, u32)> = vec![
        ("modelDescription.xml".into(), md.into_bytes(), 0o644),
        (
            format!("binaries/linux64/{identifier}.so"),
            e.library.to_vec(),
            0o755,
        ),
        (
            "resources/model.gear".into(),
            c.source.clone().into_bytes(),
            0o644,
        ),
        (
            "documentation/index.html".into(),
            index_html(c, &s, identifier, e.interfaces).into_bytes(),
            0o644,
        ),
        (
            "documentation/listing.txt".into(),
            c.listing().into_bytes(),
            0o644,
        ),
    ];
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let zerr = |err: zip::result::ZipError| ExportError(format!("cannot build the zip: {err}"));
    for (path, data, mode) in files {
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(mode);
        zip.start_file(path.as_str(), opts).map_err(zerr)?;
        zip.write_all(&data)
            .map_err(|err| ExportError(format!("cannot build the zip: {path}: {err}")))?;
    }
    Ok(zip.finish().map_err(zerr)?.into_inner())
}
