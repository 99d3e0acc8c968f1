//! # orrery-fmu
//!
//! FMI 2.0 Model Exchange and Co-Simulation for any orrery model, without a
//! Rust toolchain on the exporting or the importing machine.
//!
//! One prebuilt generic library (this crate as a `cdylib`, built by
//! `cargo build --release -p orrery-fmu`) exports the FMI 2.0 C API
//! ([`ffi`]). At `fmi2Instantiate` it reads the model declaration from the
//! FMU's `resources/model.gear`, compiles it with the orrery compiler and
//! evaluates it with the interpreted model
//! ([`orrery_compiler::interpret::InterpretedModel`]: the same DAG the
//! generated Rust is emitted from). Exporting an FMU ([`package`], feature
//! `export`; the `orrery fmu` command) therefore only writes a zip: the
//! library copied under the model's identifier, `modelDescription.xml`
//! ([`xml`]), the declaration and its equation listing.
//!
//! * [`structure`] — value references and the symbolic sparsity of
//!   ∂(ẋ, y)/∂(x, u), shared by the XML writer and the binary, so the
//!   `ModelStructure` the XML announces is what the binary computes.
//! * [`instance`] — one instance as safe Rust: the FMI state machine,
//!   variable access, ME's continuous-time interface, Co-Simulation steps
//!   with orrery's Rodas4 (adaptive inside each communication step),
//!   directional derivatives from the analytic derivatives, FMU states.
//! * [`ffi`] — the C boundary, the only module with `unsafe` code: pointer
//!   checks, no panic crossing it, every failure logged through the host's
//!   logger.
#![deny(unsafe_code)]

#[allow(unsafe_code)]
pub mod ffi;
pub mod instance;
#[cfg(feature = "export")]
pub mod package;
pub mod structure;
pub mod xml;

pub use instance::{FmiError, Instance, Kind};
pub use structure::Structure;
pub use xml::Interfaces;

/// The GUID of an FMU of the model declared by `source`: a hash of the
/// declaration and of this crate's version, so a binary refuses a
/// `modelDescription.xml` written for another declaration (or by an
/// incompatible exporter), and the same model always gets the same GUID.
pub fn guid(source: &str) -> String {
    // Two FNV-1a 64-bit hashes with different offsets: 128 bits.
    let hash = |offset: u64| {
        let mut h = offset;
        for b in env!("CARGO_PKG_VERSION")
            .bytes()
            .chain([0])
            .chain(source.bytes())
        {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h
    };
    let a = hash(0xcbf2_9ce4_8422_2325);
    let b = hash(0x8422_2325_cbf2_9ce4);
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// The directory of a `file:` URI (`file:///abs/path`, `file:/abs/path`,
/// `file://localhost/abs/path`), percent-decoded; `None` for anything
/// else (another scheme, a remote host, bad escapes, not UTF-8).
pub fn file_uri_path(uri: &str) -> Option<std::path::PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let path = if let Some(after) = rest.strip_prefix("//") {
        // An authority: empty or localhost.
        let slash = after.find('/')?;
        let (host, path) = after.split_at(slash);
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return None;
        }
        path
    } else {
        rest
    };
    if !path.starts_with('/') {
        return None;
    }
    let bytes = path.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = path.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok().map(std::path::PathBuf::from)
}

/// The model identifier of a model called `name`: the name itself when it
/// is a C identifier (it names the binary and, in static linking, prefixes
/// the C functions), else `None`.
pub fn model_identifier(name: &str) -> Option<&str> {
    let mut chars = name.chars();
    let first = chars.next()?;
    ((first.is_ascii_alphabetic() || first == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_'))
    .then_some(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris() {
        let p = |s: &str| file_uri_path(s).map(|p| p.display().to_string());
        assert_eq!(p("file:///tmp/a%20b/res").as_deref(), Some("/tmp/a b/res"));
        assert_eq!(p("file:/tmp/x").as_deref(), Some("/tmp/x"));
        assert_eq!(p("file://localhost/tmp/x").as_deref(), Some("/tmp/x"));
        assert_eq!(p("file://server/tmp/x"), None);
        assert_eq!(p("http://x/y"), None);
        assert_eq!(p("file:///bad%zz"), None);
        assert_eq!(p("file:relative"), None);
    }

    #[test]
    fn guid_is_deterministic_and_depends_on_the_source() {
        let a = guid("model A;");
        assert_eq!(a, guid("model A;"));
        assert_ne!(a, guid("model B;"));
        assert_eq!(a.len(), 38);
        assert!(a.starts_with('{') && a.ends_with('}'));
    }

    #[test]
    fn identifiers() {
        assert_eq!(model_identifier("NineSpeed"), Some("NineSpeed"));
        assert_eq!(model_identifier("_x1"), Some("_x1"));
        assert_eq!(model_identifier("1x"), None);
        assert_eq!(model_identifier("a-b"), None);
        assert_eq!(model_identifier(""), None);
    }
}
