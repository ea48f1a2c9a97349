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

/// A number for a message: at most 17 significant digits, in exponent form outside
/// `[1e-5, 1e15)` (`1e300`, not its 301 digits), `inf` and `NaN` as they are.
pub(super) fn shown(v: f64) -> String {
    crate::numbers::Shown::shown(&v)
}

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

    /// The file offset of byte `inner` of the decoded value of a string whose TOML token spans
    /// `value`: skips the opening quotes (and the newline TOML trims after `"""`), and walks
    /// escape sequences and line-ending backslashes so that expression errors point at the
    /// right character.
    pub fn offset_in_string(&self, value: &Range<usize>, inner: usize) -> usize {
        let token = self.text.get(value.clone()).unwrap_or("");
        let (quote, literal, multiline) = if token.starts_with("\"\"\"") {
            (3, false, true)
        } else if token.starts_with("'''") {
            (3, true, true)
        } else if token.starts_with('"') {
            (1, false, false)
        } else if token.starts_with('\'') {
            (1, true, false)
        } else {
            return value.start + inner;
        };
        let bytes = token.as_bytes();
        let mut raw = quote;
        if multiline {
            if bytes[raw..].starts_with(b"\r\n") {
                raw += 2;
            } else if bytes[raw..].starts_with(b"\n") {
                raw += 1;
            }
        }
        let mut decoded = 0;
        while raw < bytes.len() {
            let rest = &token[raw..];
            let Some(c) = rest.chars().next() else { break };
            let after = &rest[c.len_utf8()..];
            if multiline && !literal && c == '\\' && ends_line(after) {
                // A line-ending backslash removes itself and the white space (newlines
                // included) that follows. It decodes to nothing, so it is skipped even once
                // `inner` is reached: byte `inner` is the first character after it.
                let skipped = after.len() - after.trim_start().len();
                raw += 1 + skipped;
                continue;
            }
            if decoded >= inner {
                break;
            }
            if literal || c != '\\' {
                raw += c.len_utf8();
                decoded += c.len_utf8();
            } else if let Some(digits) = match after.as_bytes().first() {
                Some(b'u') => Some(4),
                Some(b'U') => Some(8),
                _ => None,
            } {
                let hex = after.get(1..1 + digits).unwrap_or("");
                let width = u32::from_str_radix(hex, 16)
                    .ok()
                    .and_then(char::from_u32)
                    .map_or(1, |ch| ch.len_utf8());
                raw += 2 + digits;
                decoded += width;
            } else {
                raw += 2;
                decoded += 1;
            }
        }
        value.start + raw
    }
}

/// Whether only white space separates the start of `after` from the end of its line (the text
/// after a backslash in a multi-line basic string: a line-ending backslash).
fn ends_line(after: &str) -> bool {
    after
        .find('\n')
        .is_some_and(|k| after[..k].trim_end_matches('\r').trim().is_empty())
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
