//! TOML reader errors in the problem's terms: the place, the table a missing key belongs to,
//! and TOML's words (table, array) instead of serde's (map, sequence).

use super::error::{ProblemError, SourceFile};
use std::ops::Range;
use toml::Spanned;

/// The top-level keys that are tables, for the message when one is missing.
const TOP_LEVEL_TABLES: [&str; 3] = ["controls", "initial", "final"];

/// Turns a TOML parse or schema error into a located error.
pub(super) fn toml_error(src: &SourceFile, e: toml::de::Error) -> ProblemError {
    let message = plain_words(e.message().trim());
    let span = e.span();
    if let Some(key) = missing_key(&message) {
        // The span of a missing key is its table: the header `[mechanics]`, the `{` of an inline
        // table, the first key of a dotted or implicit table, or nothing at the top level.
        let table = span
            .as_ref()
            .filter(|s| !s.is_empty())
            .and_then(|s| table_path(&src.text, s));
        return match (table, span) {
            (Some(table), Some(span)) => src.error(span, format!("missing key `{key}` in {table}")),
            (None, Some(span)) if !span.is_empty() => {
                src.error(span, format!("missing key `{key}` in this table"))
            }
            _ if TOP_LEVEL_TABLES.contains(&key) => src.error_without_location(format!(
                "missing table [{key}]; every problem has [controls], [initial] and [final]"
            )),
            _ => src.error_without_location(format!("missing key `{key}` at the top level")),
        };
    }
    match span {
        Some(span) => {
            let message = name_the_value(&src.text[span.clone()], message);
            src.error(span, message)
        }
        None => src.error_without_location(message),
    }
}

/// serde's words for two TOML values it does not name: a date-time (which it sees as a table)
/// and an integer beyond `i64` (which it sees `as i128`).
fn name_the_value(value: &str, message: String) -> String {
    let value = value.trim();
    if let Some(rest) = message.strip_prefix("invalid type: table,") {
        if value.parse::<toml::value::Datetime>().is_ok() {
            return format!("invalid type: date-time `{value}`,{rest}");
        }
    }
    if let Some((head, rest)) = message.split_once(" as i128,") {
        return format!("{head} is too large for a TOML integer (at most 9223372036854775807 in magnitude; write a float such as 1e30),{rest}");
    }
    message
}

/// The key of serde's ``missing field `key` `` message.
fn missing_key(message: &str) -> Option<&str> {
    message
        .strip_prefix("missing field `")
        .and_then(|rest| rest.strip_suffix('`'))
}

/// serde's words for TOML's: a map is a table and a sequence an array.
fn plain_words(message: &str) -> String {
    let mut m = message.to_string();
    for (serde, toml) in [
        ("invalid type: map,", "invalid type: table,"),
        ("invalid type: sequence,", "invalid type: array,"),
    ] {
        if let Some(rest) = m.strip_prefix(serde) {
            m = format!("{toml}{rest}");
        }
    }
    for (serde, toml) in [
        ("expected a map", "expected a table"),
        ("expected a sequence", "expected an array"),
    ] {
        if let Some(head) = m.strip_suffix(serde) {
            m = format!("{head}{toml}");
        }
    }
    m
}

/// One step of a path into the document.
enum Step {
    Key(String),
    Index(usize),
}

/// The path of the table (or array-of-tables entry) whose span is `span`, as the file would
/// name it: `[mechanics]`, `[reference]`, `reference.subsystems[1]`, `controls.u`.
fn table_path(text: &str, span: &Range<usize>) -> Option<String> {
    fn find(value: &Spanned<toml::de::DeValue>, span: &Range<usize>, path: &mut Vec<Step>) -> bool {
        match value.get_ref() {
            toml::de::DeValue::Table(table) => {
                for (key, child) in table.iter() {
                    path.push(Step::Key(key.get_ref().to_string()));
                    if find(child, span, path) {
                        return true;
                    }
                    path.pop();
                }
                value.span() == *span
            }
            toml::de::DeValue::Array(array) => {
                for (k, child) in array.iter().enumerate() {
                    path.push(Step::Index(k));
                    if find(child, span, path) {
                        return true;
                    }
                    path.pop();
                }
                false
            }
            _ => false,
        }
    }
    let root = toml::de::DeTable::parse(text).ok()?;
    let root = Spanned::new(root.span(), toml::de::DeValue::Table(root.into_inner()));
    let mut path = Vec::new();
    if !find(&root, span, &mut path) || path.is_empty() {
        return None;
    }
    let bare = |k: &str| {
        !k.is_empty()
            && k.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    };
    let mut name = String::new();
    for step in &path {
        match step {
            Step::Key(k) if bare(k) => {
                if !name.is_empty() {
                    name.push('.');
                }
                name.push_str(k);
            }
            Step::Key(k) => {
                if !name.is_empty() {
                    name.push('.');
                }
                name.push_str(&format!("{k:?}"));
            }
            Step::Index(i) => name.push_str(&format!("[{i}]")),
        }
    }
    let inline = text[span.clone()].starts_with('{');
    let indexed = path.iter().any(|s| matches!(s, Step::Index(_)));
    Some(if inline || indexed {
        name
    } else {
        format!("[{name}]")
    })
}
