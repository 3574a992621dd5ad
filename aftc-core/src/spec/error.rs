//! Located errors of a spec file: which file, line, column and field, and what was
//! expected.

use core::ops::Range;

/// An error in a spec file, located down to the byte.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}:{col}: {field}: {message}")]
pub struct SpecError {
    /// The file's name as given to the loader.
    pub file: String,
    /// 1-based line of the culprit.
    pub line: usize,
    /// 1-based column (in characters) of the culprit.
    pub col: usize,
    /// The dotted path of the field, e.g. `controller.signals.s_l.body`.
    pub field: String,
    /// What is wrong and what was expected.
    pub message: String,
    /// The culprit's byte range in the file.
    pub span: Range<usize>,
}

/// The source text of a spec with its file name: turns byte spans into [`SpecError`]s.
#[derive(Clone, Debug)]
pub struct Source {
    /// The file's name (for messages).
    pub file: String,
    /// The whole text.
    pub text: String,
}

impl Source {
    /// Line and column (1-based, columns in characters) of byte `at`.
    #[must_use]
    pub fn line_col(&self, at: usize) -> (usize, usize) {
        let at = at.min(self.text.len());
        let before = &self.text[..floor_char(&self.text, at)];
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, col)
    }

    /// An error at `span` in field `field`.
    #[must_use]
    pub fn error(&self, span: Range<usize>, field: &str, message: impl Into<String>) -> SpecError {
        let (line, col) = self.line_col(span.start);
        SpecError {
            file: self.file.clone(),
            line,
            col,
            field: field.to_string(),
            message: message.into(),
            span,
        }
    }
}

fn floor_char(s: &str, mut at: usize) -> usize {
    while at > 0 && !s.is_char_boundary(at) {
        at -= 1;
    }
    at
}

/// Edit distance of two short names (for "did you mean" hints).
#[must_use]
pub fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// ` (did you mean `x`?)` for the closest of `names` to `name`, if one is close.
#[must_use]
pub fn suggest<'a>(name: &str, names: impl Iterator<Item = &'a str>) -> String {
    let best = names
        .map(|n| (distance(name, n), n))
        .filter(|&(d, _)| d <= 2)
        .min();
    best.map_or(String::new(), |(_, n)| format!(" (did you mean `{n}`?)"))
}
