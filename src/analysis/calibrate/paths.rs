//! YAML field paths of the calibrated parameters on the parsed machine file:
//! parsing `bearings[0].stiffness.x_x`, reading and writing a number there.

use super::*;

// ---------------------------------------------------------------------------
// Parameter paths on the YAML value tree
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, PartialEq)]
pub(super) enum Segment {
    Key(String),
    Index(usize),
}

pub(super) fn parse_path(path: &str) -> Result<Vec<Segment>, CalibrateError> {
    let err = |reason: String| CalibrateError::Path {
        path: path.to_string(),
        reason,
    };
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty() && out.is_empty() {
            return Err(err(
                "must start with a key (e.g. bearings[0].stiffness.x_x)".into(),
            ));
        }
        if !key.is_empty() {
            out.push(Segment::Key(key.to_string()));
        } else if rest.is_empty() {
            return Err(err("empty segment".into()));
        }
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| err(format!("unclosed '[' in {part:?}")))?;
            let index: usize = rest[1..close]
                .trim()
                .parse()
                .map_err(|_| err(format!("{:?} is not an index", &rest[1..close])))?;
            out.push(Segment::Index(index));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(err(format!("unexpected {rest:?} after an index")));
            }
        }
    }
    Ok(out)
}

pub(super) fn describe(value: &Value) -> String {
    match value {
        Value::Map(m) => {
            let keys: Vec<String> = m
                .keys()
                .filter_map(|k| k.as_str().map(str::to_string))
                .collect();
            format!("a mapping with keys {}", keys.join(", "))
        }
        Value::Seq(s) => format!("a list of {} entries", s.len()),
        other => other.kind().into(),
    }
}

pub(super) fn walk_mut<'a>(
    root: &'a mut Value,
    path: &str,
) -> Result<&'a mut Value, CalibrateError> {
    let segments = parse_path(path)?;
    let mut here = root;
    let mut at = String::new();
    for seg in segments {
        let err = |reason: String| CalibrateError::Path {
            path: path.to_string(),
            reason,
        };
        let found = describe(here);
        here = match (&seg, here) {
            (Segment::Key(k), Value::Map(m)) => m
                .get_mut(k.as_str())
                .ok_or_else(|| err(format!("no key {k:?} at {at:?} ({found})")))?,
            (Segment::Index(i), Value::Seq(s)) => {
                let n = s.len();
                s.get_mut(*i)
                    .ok_or_else(|| err(format!("index {i} out of range at {at:?} ({n} entries)")))?
            }
            (Segment::Key(k), _) => {
                return Err(err(format!("key {k:?} asked of {found} at {at:?}")))
            }
            (Segment::Index(i), _) => {
                return Err(err(format!("index [{i}] asked of {found} at {at:?}")))
            }
        };
        match seg {
            Segment::Key(k) if at.is_empty() => at = k,
            Segment::Key(k) => at = format!("{at}.{k}"),
            Segment::Index(i) => at = format!("{at}[{i}]"),
        }
    }
    Ok(here)
}

/// The number at `path` in a parsed machine file.
pub fn get_value(root: &Value, path: &str) -> Result<f64, CalibrateError> {
    let mut copy = root.clone();
    let v = walk_mut(&mut copy, path)?;
    v.as_f64().ok_or_else(|| CalibrateError::Path {
        path: path.to_string(),
        reason: format!("holds {}, not a number", describe(v)),
    })
}

/// Writes `value` at `path` (which must already hold a number).
pub fn set_value(root: &mut Value, path: &str, value: f64) -> Result<(), CalibrateError> {
    let v = walk_mut(root, path)?;
    if v.as_f64().is_none() {
        return Err(CalibrateError::Path {
            path: path.to_string(),
            reason: format!("holds {}, not a number", describe(v)),
        });
    }
    *v = Value::Float(value);
    Ok(())
}
