//! `--set key=value` overrides: dotted keys of the scene file, values parsed as TOML.

use crate::SceneError;
use toml::{Table, Value};

/// Deepest dotted key an override may name (scene keys are at most three levels deep).
pub const MAX_KEY_DEPTH: usize = 8;

/// Checks a dotted scene key (of `--set` or a sweep axis): non-empty parts, at most
/// [`MAX_KEY_DEPTH`] of them (a deeper key would build tables deep enough to overflow the stack).
///
/// # Errors
/// [`SceneError::Invalid`] naming the key.
pub fn check_key(key: &str) -> Result<(), SceneError> {
    let depth = key.split('.').count();
    if depth > MAX_KEY_DEPTH {
        let shown: String = key.chars().take(40).collect();
        return Err(SceneError::invalid(
            format!("{shown}…"),
            format!("a key of {depth} levels: scene keys have at most {MAX_KEY_DEPTH}"),
        ));
    }
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(SceneError::invalid(key, "empty key in override"));
    }
    Ok(())
}

/// Applies one `KEY=VALUE` override to a scene table. The value is parsed as a TOML value
/// (`8`, `1e-3`, `true`, `"text"`, `[{field="phi",n=3,amp=1e-6,phase=0.0}]`); a bare word
/// such as `noise` is taken as a string.
///
/// # Errors
/// [`SceneError::Invalid`] when the override is malformed or walks through a non-table.
pub fn apply_override(table: &mut Table, spec: &str) -> Result<(), SceneError> {
    let (key, raw) = spec.split_once('=').ok_or_else(|| {
        SceneError::invalid(
            spec,
            "an override must look like KEY=VALUE (e.g. params.B=8)",
        )
    })?;
    let key = key.trim();
    check_key(key)?;
    let raw = raw.trim();
    if raw.is_empty() {
        return Err(SceneError::invalid(
            key,
            "empty value: give a number, true or false, a quoted string or an array (KEY=VALUE)",
        ));
    }
    let value = match format!("v = {raw}").parse::<Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(Value::String(raw.into())),
        Err(e) => {
            if !raw.is_empty()
                && raw
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_-./".contains(c))
            {
                Value::String(raw.into())
            } else {
                return Err(SceneError::invalid(
                    key,
                    format!("value `{raw}` is not a TOML value: {}", e.message()),
                ));
            }
        }
    };
    let parts: Vec<&str> = key.split('.').map(str::trim).collect();
    let mut cur = table;
    for (i, p) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = cur
            .entry(p.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        cur = match entry {
            Value::Table(t) => t,
            _ => {
                return Err(SceneError::invalid(
                    parts[..=i].join("."),
                    "is not a table, cannot set a key inside it",
                ));
            }
        };
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn overrides_set_nested_values() {
        let mut t: Table = "[params]\nB = 1.0\n".parse().unwrap();
        apply_override(&mut t, "params.B=8").unwrap();
        apply_override(&mut t, "initial.kind=noise").unwrap();
        apply_override(
            &mut t,
            "initial.modes=[{field=\"phi\",n=3,amp=1e-6,phase=0.0}]",
        )
        .unwrap();
        assert_eq!(t["params"]["B"].as_integer(), Some(8));
        assert_eq!(t["initial"]["kind"].as_str(), Some("noise"));
        assert!(t["initial"]["modes"].is_array());
        assert!(apply_override(&mut t, "params.B").is_err());
        assert!(apply_override(&mut t, "params.B.x=1").is_err());
    }
}
