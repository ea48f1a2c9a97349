//! Problem-file errors, located by file, line and column.

use std::fmt;
use std::ops::Range;

/// An error in a problem file. Displays as `path:line:column: message`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ProblemError {
    /// The file, as the user named it.
    pub path: String,
    /// 1-based line and column, when the error has a place in the file.
    pub location: Option<(usize, usize)>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for ProblemError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.location {
            Some((line, column)) => write!(f, "{}:{line}:{column}: {}", self.path, self.message),
            None => write!(f, "{}: {}", self.path, self.message),
        }
    }
}

impl std::error::Error for ProblemError {}

/// The text of a problem file, to turn byte offsets into lines and columns.
#[derive(Clone, Debug)]
pub struct SourceFile {
    /// The path, as given.
    pub path: String,
    /// The whole text.
    pub text: String,
}

impl SourceFile {
    /// 1-based (line, column in characters) of a byte offset.
    pub fn line_column(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
        let column = self.text[line_start..offset].chars().count() + 1;
        (line, column)
    }

    /// An error at a byte span of the file.
    pub fn error(&self, span: Range<usize>, message: impl Into<String>) -> ProblemError {
        ProblemError {
            path: self.path.clone(),
            location: Some(self.line_column(span.start)),
            message: message.into(),
        }
    }

    /// An error about the file as a whole.
    pub fn error_without_location(&self, message: impl Into<String>) -> ProblemError {
        ProblemError {
            path: self.path.clone(),
            location: None,
            message: message.into(),
        }
    }

    /// The file offset of byte `inner` of a string value whose TOML token spans `value`:
    /// skips the opening quote(s) so that expression errors point inside the string.
    pub fn offset_in_string(&self, value: &Range<usize>, inner: usize) -> usize {
        let token = self.text.get(value.clone()).unwrap_or("");
        let quote = if token.starts_with("\"\"\"") || token.starts_with("'''") {
            3
        } else if token.starts_with('"') || token.starts_with('\'') {
            1
        } else {
            0
        };
        value.start + quote + inner
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_become_lines_and_columns() {
        let src = SourceFile {
            path: "p.toml".into(),
            text: "a = 1\nb = \"x + y\"\n".into(),
        };
        assert_eq!(src.line_column(0), (1, 1));
        assert_eq!(src.line_column(6), (2, 1));
        let value = 10..17;
        assert_eq!(src.line_column(src.offset_in_string(&value, 4)), (2, 10));
        let e = src.error(6..7, "bad");
        assert_eq!(e.to_string(), "p.toml:2:1: bad");
    }
}
