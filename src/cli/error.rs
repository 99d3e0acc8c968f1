//! The one error type of the command line: a message for people, printed to
//! stderr, and exit status 1.

use std::fmt;
use std::io::Write;

/// A failed command.
#[derive(Debug)]
pub struct CliError {
    /// Text printed before the message (rendered diagnostics), verbatim.
    detail: String,
    /// One line saying what went wrong, printed as `error: …`.
    message: String,
    /// The error it came from (its own causes are printed as `caused by:`).
    source: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
}

impl CliError {
    /// An error with a one-line message.
    pub fn new(message: impl Into<String>) -> Self {
        CliError {
            detail: String::new(),
            message: message.into(),
            source: None,
        }
    }

    /// An error whose `detail` (e.g. rendered diagnostics with carets) is
    /// printed first, then `error: message`.
    pub fn with_detail(detail: impl Into<String>, message: impl Into<String>) -> Self {
        CliError {
            detail: detail.into(),
            message: message.into(),
            source: None,
        }
    }

    /// `context: error`, keeping `error` (and its causes) as the source.
    pub fn caused(context: &str, error: impl std::error::Error + Send + Sync + 'static) -> Self {
        CliError {
            detail: String::new(),
            message: format!("{context}: {error}"),
            source: Some(Box::new(error)),
        }
    }

    /// Writes the error to stderr (ignoring a closed stderr): the message,
    /// then every cause below the one already in the message.
    pub fn report(&self) {
        let mut err = std::io::stderr().lock();
        let _ = err.write_all(self.detail.as_bytes());
        if !self.detail.is_empty() && !self.detail.ends_with('\n') {
            let _ = writeln!(err);
        }
        let _ = writeln!(err, "error: {}", self.message);
        let mut cause = self.source.as_ref().and_then(|s| s.source());
        while let Some(c) = cause {
            let _ = writeln!(err, "  caused by: {c}");
            cause = c.source();
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", self.detail, self.message)
    }
}

impl std::error::Error for CliError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_deref()
            .map(|s| s as &(dyn std::error::Error + 'static))
    }
}
