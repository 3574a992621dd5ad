//! Spec errors as miette diagnostics: the message with the offending line of the file
//! underlined.

use aftc_core::spec::SpecError;
use miette::{Diagnostic, NamedSource, SourceSpan};

/// A [`SpecError`] with its source, for display.
#[derive(Debug, thiserror::Error, Diagnostic)]
#[error("{file}:{line}:{col}: {field}: {message}")]
pub struct SpecDiagnostic {
    file: String,
    line: usize,
    col: usize,
    field: String,
    message: String,
    #[source_code]
    src: NamedSource<String>,
    #[label("here")]
    span: SourceSpan,
}

impl SpecDiagnostic {
    /// Wraps `e`, whose file's text is `text`.
    #[must_use]
    pub fn new(e: SpecError, text: &str) -> Self {
        let len = e.span.end.saturating_sub(e.span.start).max(1);
        let start = e.span.start.min(text.len());
        SpecDiagnostic {
            src: NamedSource::new(e.file.clone(), text.to_string()),
            span: (start, len.min(text.len().saturating_sub(start).max(1))).into(),
            file: e.file,
            line: e.line,
            col: e.col,
            field: e.field,
            message: e.message,
        }
    }
}

/// Loads a spec file (or the embedded paper spec when `path` is `None`) with errors as
/// diagnostics.
///
/// # Errors
/// The spec's first error, with its source.
pub fn load_spec(path: Option<&std::path::Path>) -> miette::Result<aftc_core::spec::Spec> {
    let (text, file) = match path {
        None => (
            aftc_core::spec::LI2023.to_string(),
            "li2023.toml (embedded)".to_string(),
        ),
        Some(p) => {
            let t = std::fs::read_to_string(p)
                .map_err(|e| miette::miette!("cannot read spec file `{}`: {e}", p.display()))?;
            (t, p.display().to_string())
        }
    };
    aftc_core::spec::Spec::parse(&text, &file).map_err(|e| SpecDiagnostic::new(e, &text).into())
}
