//! Overrides of a task: partial task files merged into its TOML, and a grid's axes of them.

use toml::{Table, Value};

/// A value's text in an entry's name: numbers as Rust prints them, a quantity table as its
/// keyword and number (`stand1.5`).
pub(crate) fn label_of(v: &Value) -> String {
    let text = match v {
        Value::Float(x) => format!("{x}"),
        Value::Integer(i) => i.to_string(),
        Value::String(s) => s.clone(),
        Value::Boolean(b) => b.to_string(),
        Value::Table(t) if t.len() == 1 => {
            let (k, v) = t.iter().next().unwrap();
            format!("{k}{}", label_of(v))
        }
        other => other.to_string(),
    };
    text.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._+-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Whether a table is one quantity (`{ stand = x }`, `{ weight = x }`, `{ robot = x }`,
/// `{ at_least = n }`), which an override replaces whole.
fn is_quantity(t: &Table) -> bool {
    t.len() == 1
        && t.keys()
            .all(|k| matches!(k.as_str(), "stand" | "weight" | "robot" | "at_least"))
}

/// The overrides with dotted keys split into nested tables.
pub(crate) fn normalised(over: &Table) -> Result<Table, String> {
    let mut out = Table::new();
    merge(&mut out, over)?;
    Ok(out)
}

/// Merges `over` into `into`: tables key by key (a dotted key is a path), anything else (and a
/// quantity table) replaces; a number in a path indexes an array (`search.stages.1.sigma0`).
pub fn merge(into: &mut Table, over: &Table) -> Result<(), String> {
    for (key, v) in over {
        let path: Vec<&str> = key.split('.').collect();
        if path.iter().any(|p| p.is_empty()) {
            return Err(format!("'{key}' is not a field path"));
        }
        let mut slot = Slot::Table(into);
        for (i, part) in path.iter().enumerate() {
            let last = i + 1 == path.len();
            slot = match slot {
                Slot::Table(t) => {
                    if last {
                        set_in(t, part, v)?;
                        break;
                    }
                    let child = t
                        .entry(part.to_string())
                        .or_insert_with(|| Value::Table(Table::new()));
                    Slot::of(child, &path[..=i])?
                }
                Slot::Array(a) => {
                    let n: usize = part.parse().map_err(|_| {
                        format!(
                            "'{key}': {} is a list; index it with a number",
                            path[..i].join(".")
                        )
                    })?;
                    let len = a.len();
                    let child = a.get_mut(n).ok_or_else(|| {
                        format!(
                            "'{key}': {} has {len} items, no item {n}",
                            path[..i].join(".")
                        )
                    })?;
                    if last {
                        *child = v.clone();
                        break;
                    }
                    Slot::of(child, &path[..=i])?
                }
            };
        }
    }
    Ok(())
}

enum Slot<'a> {
    Table(&'a mut Table),
    Array(&'a mut Vec<Value>),
}

impl<'a> Slot<'a> {
    fn of(v: &'a mut Value, path: &[&str]) -> Result<Self, String> {
        match v {
            Value::Table(t) => Ok(Slot::Table(t)),
            Value::Array(a) => Ok(Slot::Array(a)),
            other => Err(format!(
                "{} is a {} in the task, not a table: it has no fields to set",
                path.join("."),
                other.type_str()
            )),
        }
    }
}

fn set_in(t: &mut Table, key: &str, v: &Value) -> Result<(), String> {
    match (t.get_mut(key), v) {
        // `phases.0.duration = 1.0` (a table keyed by numbers) sets items of a list.
        (Some(Value::Array(items)), Value::Table(new))
            if !new.is_empty() && new.keys().all(|k| k.parse::<usize>().is_ok()) =>
        {
            let len = items.len();
            for (k, v) in new {
                let n: usize = k.parse().expect("checked");
                let item = items
                    .get_mut(n)
                    .ok_or_else(|| format!("{key} has {len} items, no item {n}"))?;
                match (item, v) {
                    (Value::Table(old), Value::Table(over)) if !is_quantity(over) => {
                        merge(old, over)?
                    }
                    (item, v) => *item = v.clone(),
                }
            }
            Ok(())
        }
        (Some(Value::Table(old)), Value::Table(new)) if !is_quantity(new) && !is_quantity(old) => {
            merge(old, new)
        }
        (_, Value::Table(new)) if !is_quantity(new) => {
            // A new table (or one replacing a value): its dotted keys split too.
            t.insert(key.to_string(), Value::Table(normalised(new)?));
            Ok(())
        }
        _ => {
            t.insert(key.to_string(), v.clone());
            Ok(())
        }
    }
}

/// The axes of a grid: each array in the (nested) `axes` table, with its dotted path.
pub(crate) fn axes(
    t: &Table,
    prefix: &str,
    out: &mut Vec<(String, Vec<Value>)>,
) -> Result<(), String> {
    for (k, v) in t {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Array(a) => {
                if a.is_empty() {
                    return Err(format!(
                        "axis '{path}' is empty: give it at least one value"
                    ));
                }
                out.push((path, a.clone()));
            }
            Value::Table(sub) => axes(sub, &path, out)?,
            other => {
                return Err(format!(
                    "axis '{path}' is a {}, not a list of values",
                    other.type_str()
                ));
            }
        }
    }
    Ok(())
}

/// One point of an axis: its label and its overrides.
pub(crate) fn point(axis: &str, i: usize, v: &Value) -> Result<(String, Table), String> {
    match v {
        Value::Table(t) if !is_quantity(t) => {
            let mut t = t.clone();
            let label = match t.remove("name") {
                Some(Value::String(s)) => s,
                Some(_) => return Err(format!("axis '{axis}': a point's name must be a string")),
                None => (i + 1).to_string(),
            };
            Ok((label_of(&Value::String(label)), normalised(&t)?))
        }
        _ => {
            let mut t = Table::new();
            t.insert(axis.to_string(), v.clone());
            Ok((label_of(v), normalised(&t)?))
        }
    }
}
