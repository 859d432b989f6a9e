//! A small TOML emitter for the crate's own files (the workspace's `toml` is parse-only).
//!
//! Input is a `serde_json::Value` object. Scalars and arrays of scalars are written inline, objects as
//! `[table]`s, arrays of objects as `[[array]]`s. Floats are written in Rust's shortest round-trip form (`5.0`,
//! `0.1`), integers as integers, so that a file reads back to the same values.

use serde::Serialize;
use serde_json::Value;

use crate::error::{Result, SimError};

/// Any serialisable value (one that serialises as an object) as TOML text; `what` names it in errors.
pub fn to_toml<T: Serialize>(what: &str, value: &T) -> Result<String> {
    let v = serde_json::to_value(value).map_err(|source| SimError::Serialize {
        what: what.into(),
        source,
    })?;
    let mut out = String::new();
    emit_table(&mut out, "", &v);
    Ok(out)
}

fn quote(s: &str) -> String {
    let mut o = String::with_capacity(s.len() + 2);
    o.push('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            '\t' => o.push_str("\\t"),
            c if (c as u32) < 0x20 => o.push_str(&format!("\\u{:04X}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

fn key(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        k.to_string()
    } else {
        quote(k)
    }
}

fn is_table_array(v: &Value) -> bool {
    matches!(v, Value::Array(a) if !a.is_empty() && a.iter().all(Value::is_object))
}

fn inline(v: &Value) -> String {
    match v {
        Value::Null => "\"\"".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.to_string()
            } else if let Some(u) = n.as_u64() {
                u.to_string()
            } else {
                let f = n.as_f64().unwrap_or(f64::NAN);
                let s = format!("{f:?}");
                if s.contains(['.', 'e', 'E', 'n', 'i']) {
                    s
                } else {
                    format!("{s}.0")
                }
            }
        }
        Value::String(s) => quote(s),
        Value::Array(a) => {
            let items: Vec<String> = a.iter().map(inline).collect();
            format!("[{}]", items.join(", "))
        }
        Value::Object(m) => {
            let items: Vec<String> = m
                .iter()
                .map(|(k, v)| format!("{} = {}", key(k), inline(v)))
                .collect();
            format!("{{ {} }}", items.join(", "))
        }
    }
}

/// Appends the TOML of object `v` whose table path is `prefix` (empty at the root).
pub(crate) fn emit_table(out: &mut String, prefix: &str, v: &Value) {
    let Value::Object(map) = v else {
        return;
    };
    for (k, val) in map {
        if !val.is_object() && !is_table_array(val) {
            out.push_str(&format!("{} = {}\n", key(k), inline(val)));
        }
    }
    for (k, val) in map {
        let path = if prefix.is_empty() {
            key(k)
        } else {
            format!("{prefix}.{}", key(k))
        };
        if val.is_object() {
            out.push_str(&format!("\n[{path}]\n"));
            emit_table(out, &path, val);
        } else if let Value::Array(items) = val
            && is_table_array(val)
        {
            for item in items {
                out.push_str(&format!("\n[[{path}]]\n"));
                emit_table(out, &path, item);
            }
        }
    }
}
