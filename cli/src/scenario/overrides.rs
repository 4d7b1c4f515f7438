//! `--set KEY=VALUE` overrides, and naming where an error comes from: the line of its field in
//! the file, or the option that set it.

use std::str::FromStr;

use super::source::Source;
use super::{ReadFile, Scenario, ScenarioError, parse_reading};

/// Applies `--set KEY=VALUE` overrides to the TOML text. KEY is a dotted path into the
/// document (`simulation.dt`, `particle.0.mass`, `lattice.block.offset`); tables missing on the
/// way are created, and an index one past the end of an array of tables appends an entry.
/// VALUE is a TOML value (`0.005`, `"f32"`, `[1.0, 0.0]`, `true`); a bare word that is not
/// one (`f32`, `rk4`, `q16.16`) is taken as a string.
///
/// # Errors
///
/// A [`ScenarioError`] naming the key when it is malformed or names no table.
pub fn apply_overrides(text: &str, overrides: &[String]) -> Result<String, ScenarioError> {
    if overrides.is_empty() {
        return Ok(text.to_owned());
    }
    let mut doc = toml_edit::DocumentMut::from_str(text).map_err(|e| parse_error(text, e.message(), e.span()))?;
    for o in overrides {
        let usage = |message: String| ScenarioError { line: None, field: Some(format!("--set {o}")), message };
        let (key, value) = o.split_once('=').ok_or_else(|| usage("expected KEY=VALUE".into()))?;
        let value = value.trim();
        let bare = !value.is_empty() && value.chars().all(|c| c.is_ascii_alphanumeric() || "._+-".contains(c));
        let value = match toml_edit::Value::from_str(value) {
            Ok(v) => v,
            Err(_) if bare => toml_edit::Value::from(value),
            Err(e) => return Err(usage(format!("VALUE is not a TOML value: {}", e.to_string().trim()))),
        };
        let path: Vec<&str> = key.trim().split('.').collect();
        if path.iter().any(|p| p.is_empty()) {
            return Err(usage("malformed KEY".into()));
        }
        set_in(doc.as_table_mut(), &path, value).map_err(usage)?;
    }
    Ok(doc.to_string())
}

/// Sets `path` (relative to `table`) to `value`; an array of tables takes an index segment.
fn set_in(table: &mut dyn toml_edit::TableLike, path: &[&str], value: toml_edit::Value) -> Result<(), String> {
    match path {
        [] => Err("empty KEY".into()),
        [key] => {
            table.insert(key, toml_edit::Item::Value(value));
            Ok(())
        }
        [key, rest @ ..] => {
            if table.get(key).is_none() {
                let item = match rest.first() {
                    Some(index) if index.parse::<usize>().is_ok() => {
                        toml_edit::Item::ArrayOfTables(toml_edit::ArrayOfTables::new())
                    }
                    _ => toml_edit::Item::Table(toml_edit::Table::new()),
                };
                table.insert(key, item);
            }
            match table.get_mut(key) {
                Some(toml_edit::Item::ArrayOfTables(array)) => {
                    let (index, rest) = rest.split_first().ok_or_else(|| format!("\"{key}\" needs an index"))?;
                    let i: usize = index.parse().map_err(|_| format!("\"{index}\" must be an index into \"{key}\""))?;
                    let len = array.len();
                    if i == len {
                        array.push(toml_edit::Table::new());
                    }
                    let t = array.get_mut(i).ok_or_else(|| {
                        format!("index {i} out of range (\"{key}\" has {len} entries; {len} appends one)")
                    })?;
                    set_in(t, rest, value)
                }
                Some(toml_edit::Item::Table(t)) => set_in(t, rest, value),
                Some(toml_edit::Item::Value(toml_edit::Value::InlineTable(t))) => set_in(t, rest, value),
                _ => Err(format!("\"{key}\" is a value, not a table")),
            }
        }
    }
}

pub(super) fn parse_error(text: &str, message: &str, span: Option<std::ops::Range<usize>>) -> ScenarioError {
    let src = Source { text };
    let line = span.as_ref().map(|s| src.line(s.start));
    let field = line.and_then(|l| field_at(text, l));
    ScenarioError { line, field, message: message.trim().replace('\n', " ") }
}

/// Every key of `text` with the line it is on, by its dotted name as the validator names it
/// (`particle[0].mass`, `lattice.block.size`; a table's header line under the table's name),
/// from the spans of `toml_edit`'s parse. Empty when `text` is not TOML.
fn fields(text: &str) -> Vec<(String, usize)> {
    fn walk(table: &dyn toml_edit::TableLike, prefix: &str, src: &Source<'_>, out: &mut Vec<(String, usize)>) {
        for (key, item) in table.iter() {
            let name = if prefix.is_empty() { key.to_owned() } else { format!("{prefix}.{key}") };
            let key_line = table.key(key).and_then(toml_edit::Key::span).map(|s| src.line(s.start));
            match item {
                toml_edit::Item::Table(t) => {
                    if let Some(line) = t.span().map(|s| src.line(s.start)).or(key_line) {
                        out.push((name.clone(), line));
                    }
                    walk(t, &name, src, out);
                }
                toml_edit::Item::ArrayOfTables(array) => {
                    for (i, t) in array.iter().enumerate() {
                        let entry = format!("{name}[{i}]");
                        if let Some(line) = t.span().map(|s| src.line(s.start)) {
                            out.push((entry.clone(), line));
                        }
                        walk(t, &entry, src, out);
                    }
                }
                toml_edit::Item::Value(toml_edit::Value::InlineTable(t)) => {
                    if let Some(line) = key_line {
                        out.push((name.clone(), line));
                    }
                    walk(t, &name, src, out);
                }
                _ => {
                    if let Some(line) = key_line {
                        out.push((name, line));
                    }
                }
            }
        }
    }
    let Ok(doc) = toml_edit::Document::parse(text) else { return Vec::new() };
    let mut out = Vec::new();
    walk(doc.as_table(), "", &Source { text }, &mut out);
    out
}

/// The dotted name of the innermost key on `line` (1-based).
fn field_at(text: &str, line: usize) -> Option<String> {
    fields(text).into_iter().filter(|(_, l)| *l == line).map(|(name, _)| name).max_by_key(String::len)
}

/// The line of the field called `name`.
fn line_of(text: &str, name: &str) -> Option<usize> {
    fields(text).into_iter().find(|(n, _)| n == name).map(|(_, line)| line)
}

/// Parses and validates `text` after applying `overrides` (as [`apply_overrides`]). Errors
/// name lines of the original text: a field set by `--set` is reported as that option, and
/// any other field at its line in the original (the overrides may have shifted lines).
///
/// Files it names are read with `read`.
///
/// # Errors
///
/// As [`parse_reading`] and [`apply_overrides`].
pub fn parse_with_overrides(
    text: &str,
    overrides: &[String],
    default_name: &str,
    read: ReadFile<'_>,
) -> Result<Scenario, ScenarioError> {
    if overrides.is_empty() {
        return parse_reading(text, default_name, read);
    }
    let modified = apply_overrides(text, overrides)?;
    parse_reading(&modified, default_name, read).map_err(|e| locate(text, overrides, e))
}

/// Names where an error of a scenario built from `text` and `overrides` comes from: a field
/// set or created by `--set` is reported as that option, any other at its line in `text` (the
/// line of its table for a lattice node's field). Errors that already have a line are kept.
pub fn locate(text: &str, overrides: &[String], mut e: ScenarioError) -> ScenarioError {
    if e.line.is_some() && overrides.is_empty() {
        return e;
    }
    let Some(field) = e.field.clone() else { return e };
    let key_of = |o: &String| o.split_once('=').map(|(k, _)| bracketed(k.trim()));
    let exact = overrides.iter().find(|o| key_of(o).is_some_and(|k| k == field));
    // a table that --set created: its errors are the option's
    let created = overrides.iter().find(|o| {
        key_of(o).is_some_and(|k| k.starts_with(&format!("{field}.")) || k.starts_with(&format!("{field}[")))
    });
    let created = created.filter(|_| !text.contains(&format!("[{field}]")) && !text.contains(&format!("[[{field}]]")));
    if let Some(o) = exact.or(created) {
        e.line = None;
        e.field = Some(format!("--set {o}"));
        return e;
    }
    e.line = line_of(text, &field).or_else(|| {
        // a lattice node's field, or a field left at its default: the line of its table
        let table = if field.starts_with("lattice node") { "lattice" } else { field.split('.').next()? };
        line_of(text, table)
    });
    e
}

/// `particle.0.mass` as the validator names it, `particle[0].mass`.
fn bracketed(key: &str) -> String {
    let mut out = String::new();
    for part in key.split('.') {
        if !out.is_empty() && part.parse::<usize>().is_ok() {
            out.push_str(&format!("[{part}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(part);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "[simulation]\ndt = 0.1\n\n[[particle]]\nposition = [1.0]\nmass = 1.0\n\n[[particle]]\nmass = 2.0\n\n[lattice]\nblock = { size = 3, offset = [0.0] }\n";

    #[test]
    fn fields_come_from_the_spans() {
        assert_eq!(line_of(TEXT, "simulation.dt"), Some(2));
        assert_eq!(line_of(TEXT, "particle[0]"), Some(4));
        assert_eq!(line_of(TEXT, "particle[1].mass"), Some(9));
        assert_eq!(line_of(TEXT, "lattice.block.size"), Some(12));
        assert_eq!(field_at(TEXT, 6).as_deref(), Some("particle[0].mass"));
        assert_eq!(field_at(TEXT, 12).as_deref(), Some("lattice.block.offset"));
        assert_eq!(field_at(TEXT, 3), None);
        assert!(fields("[[broken").is_empty());
    }

    #[test]
    fn errors_are_located_at_their_line_or_option() {
        let e = |field: &str| ScenarioError { line: None, field: Some(field.to_owned()), message: "bad".into() };
        assert_eq!(locate(TEXT, &[], e("particle[1].mass")).line, Some(9));
        // a field left at its default: the line of its table
        assert_eq!(locate(TEXT, &[], e("particle[1].velocity")).line, Some(8));
        assert_eq!(locate(TEXT, &[], e("lattice node 7 position")).line, Some(11));
        let set = ["particle.1.mass=3".to_owned()];
        let located = locate(TEXT, &set, e("particle[1].mass"));
        assert_eq!((located.line, located.field.as_deref()), (None, Some("--set particle.1.mass=3")));
    }
}
