//! The updated machine file: the value tree written back as YAML with every
//! calibrated value marked by a comment.

use super::*;

// ---------------------------------------------------------------------------
// The updated machine file
// ---------------------------------------------------------------------------

pub(super) fn scalar(v: &Value) -> String {
    match v {
        Value::String(s) if plain(s) => s.clone(),
        Value::String(s) => double_quoted(s),
        Value::Map(m) if m.is_empty() => "{}".into(),
        Value::Seq(s) if s.is_empty() => "[]".into(),
        other => other.scalar_text().unwrap_or_default(),
    }
}

/// `s` as a YAML double-quoted scalar: `"` and `\` escaped, control characters as
/// `\uXXXX` (YAML's double-quoted style accepts JSON's escapes).
pub(super) fn double_quoted(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A string YAML reads back as the same string without quotes.
pub(super) fn plain(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ' ')
        && !s.ends_with(' ')
        && !matches!(
            s.to_ascii_lowercase().as_str(),
            "true" | "false" | "null" | "yes" | "no" | "on" | "off" | "y" | "n" | "nan" | "inf"
        )
}

pub(super) fn is_leaf(v: &Value) -> bool {
    match v {
        Value::Map(m) => m.is_empty(),
        Value::Seq(s) => s.is_empty(),
        _ => true,
    }
}

pub(super) fn emit(
    v: &Value,
    path: &str,
    indent: usize,
    marks: &[(String, String)],
    out: &mut String,
) {
    let pad = " ".repeat(indent);
    let mark = |p: &str| {
        marks
            .iter()
            .find(|(mp, _)| mp == p)
            .map(|(_, c)| format!("  # {c}"))
            .unwrap_or_default()
    };
    match v {
        Value::Map(m) => {
            for (k, val) in m {
                let key = scalar(k);
                let name = k.as_str().map_or_else(|| key.clone(), str::to_string);
                let sub = if path.is_empty() {
                    name
                } else {
                    format!("{path}.{name}")
                };
                if is_leaf(val) {
                    out.push_str(&format!("{pad}{key}: {}{}\n", scalar(val), mark(&sub)));
                } else {
                    out.push_str(&format!("{pad}{key}:\n"));
                    emit(val, &sub, indent + 2, marks, out);
                }
            }
        }
        Value::Seq(s) => {
            for (i, val) in s.iter().enumerate() {
                let sub = format!("{path}[{i}]");
                if is_leaf(val) {
                    out.push_str(&format!("{pad}- {}{}\n", scalar(val), mark(&sub)));
                } else {
                    let mut inner = String::new();
                    emit(val, &sub, indent + 2, marks, &mut inner);
                    // First line of the block goes after the dash.
                    let trimmed = inner.trim_start_matches(' ');
                    out.push_str(&format!("{pad}- {trimmed}"));
                }
            }
        }
        other => out.push_str(&format!("{pad}{}{}\n", scalar(other), mark(path))),
    }
}

/// The machine file with the fitted values written in, each marked by a comment
/// giving the value it replaced, its bounds and its identifiability; `header` lines
/// are written first as comments.
pub fn updated_machine_file(
    problem: &Problem,
    fit: &Fit,
    header: &[String],
) -> Result<String, CalibrateError> {
    let values: Vec<f64> = fit.parameters.iter().map(|p| p.value).collect();
    let tree = problem.tree_at(&values)?;
    let mut marks = Vec::new();
    for p in &fit.parameters {
        let was = get_value(&problem.base, &p.path).unwrap_or(f64::NAN);
        let note = format!(
            "calibrated (was {was}, bounds [{}, {}]{}{})",
            p.lower,
            p.upper,
            if p.at_bound { ", AT BOUND" } else { "" },
            if p.identifiable {
                ""
            } else {
                ", UNIDENTIFIABLE"
            }
        );
        for path in std::iter::once(&p.path).chain(&p.also) {
            marks.push((path.clone(), note.clone()));
        }
    }
    let mut out = String::new();
    for h in header {
        out.push_str(&format!("# {h}\n"));
    }
    emit(&tree, "", 0, &marks, &mut out);
    // The written file must load as the model that was fitted.
    Model::from_yaml_str(&out, &problem.file).map_err(|e| CalibrateError::Model {
        values: format!("{values:?}"),
        message: format!("the updated file does not load: {e}"),
    })?;
    Ok(out)
}
