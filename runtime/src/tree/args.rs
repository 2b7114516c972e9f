//! A node's or file's arguments read off the syntax tree: named and positional fields, counts, strings,
//! literals, blackboard bindings and key names, and the "did you mean" for a near miss.

use super::syntax::{Arg, Ast, AstKind, Pos};
use super::validate::Fail;
use super::Binding;
use std::collections::BTreeMap;
use tuck_api::Value;

/// Maps the arguments of a control node (positional in `order`, or named) to field names.
pub(super) fn fields<'a>(
    args: &'a [Arg],
    order: &[&str],
    owner: &str,
) -> Result<BTreeMap<String, &'a Ast>, Fail> {
    let mut out: BTreeMap<String, &Ast> = BTreeMap::new();
    let mut positional = 0;
    for arg in args {
        let (name, at) = match &arg.name {
            Some((name, at)) => {
                if !order.contains(&name.as_str()) {
                    return Err((
                        *at,
                        format!(
                            "unknown field `{name}` of {owner}; expected {}",
                            order.join(", ")
                        ),
                    ));
                }
                (name.clone(), *at)
            }
            None => {
                let Some(name) = order.get(positional) else {
                    return Err((
                        arg.value.pos,
                        format!(
                            "too many arguments for {owner}; it takes {}",
                            order.join(", ")
                        ),
                    ));
                };
                positional += 1;
                (name.to_string(), arg.value.pos)
            }
        };
        if out.insert(name.clone(), &arg.value).is_some() {
            return Err((at, format!("`{name}` of {owner} is set twice")));
        }
    }
    Ok(out)
}

pub(super) fn named_args<'a>(
    args: &'a [Arg],
    allowed: &[&str],
    owner: &str,
) -> Result<BTreeMap<String, &'a Ast>, Fail> {
    if let Some(arg) = args.iter().find(|a| a.name.is_none()) {
        return Err((
            arg.value.pos,
            format!("fields of {owner} are named, like `main: \"recover\"`"),
        ));
    }
    fields(args, allowed, owner)
}

pub(super) fn required<'a>(
    f: &BTreeMap<String, &'a Ast>,
    name: &str,
    pos: Pos,
    owner: &str,
) -> Result<&'a Ast, Fail> {
    f.get(name)
        .copied()
        .ok_or_else(|| (pos, format!("{owner} is missing `{name}`")))
}

pub(super) fn count(v: &Ast, name: &str, min: usize, max: usize) -> Result<usize, Fail> {
    match v.kind {
        AstKind::Int(i) if i >= min as i64 && i <= max as i64 => Ok(i as usize),
        _ => Err((
            v.pos,
            format!(
                "`{name}` must be an integer in {min}..={max}, found {}",
                found(&v.kind)
            ),
        )),
    }
}

/// What a value is, with the value itself when it is a number (so "found 7", not "found an integer").
fn found(kind: &AstKind) -> String {
    match kind {
        AstKind::Int(i) => i.to_string(),
        AstKind::Float(x) => format!("{x:?}"),
        other => other.describe(),
    }
}

/// A Parallel threshold over `n` children: 1..=n as written, or -n..=-1 counted from the end (N + 1 + t,
/// as BehaviorTree.CPP: -1 all of them, -2 all but one).
pub(super) fn threshold(v: &Ast, name: &str, n: usize) -> Result<usize, Fail> {
    match v.kind {
        AstKind::Int(t) if t >= 1 && t <= n as i64 => Ok(t as usize),
        AstKind::Int(t) if t <= -1 && t >= -(n as i64) => Ok((n as i64 + 1 + t) as usize),
        _ => Err((
            v.pos,
            format!(
                "`{name}` must be an integer in 1..={n}, or -{n}..=-1 counted from the end (-1: all), found {}",
                found(&v.kind)
            ),
        )),
    }
}

pub(super) fn optional_count(
    f: &BTreeMap<String, &Ast>,
    name: &str,
    min: usize,
    max: usize,
) -> Result<Option<usize>, Fail> {
    f.get(name).map(|v| count(v, name, min, max)).transpose()
}

pub(super) fn expect_str(v: &Ast) -> Result<String, Fail> {
    match &v.kind {
        AstKind::Str(s) => Ok(s.clone()),
        other => Err((
            v.pos,
            format!("expected a string, found {}", other.describe()),
        )),
    }
}

/// A literal value as written in the tree (no blackboard references).
pub(super) fn literal(v: &Ast) -> Result<Value, Fail> {
    Ok(match &v.kind {
        AstKind::Bool(b) => Value::Bool(*b),
        AstKind::Int(i) => Value::Int(*i),
        AstKind::Float(x) => Value::Float(*x),
        AstKind::Str(s) => Value::Text(s.clone()),
        AstKind::List(items) => Value::List(items.iter().map(literal).collect::<Result<_, _>>()?),
        AstKind::Map(entries) => {
            let mut map = BTreeMap::new();
            for (k, value) in entries {
                map.insert(expect_str(k)?, literal(value)?);
            }
            Value::Map(map)
        }
        other => {
            return Err((
                v.pos,
                format!(
                    "expected a literal (bool, number, string, list or map), found {}",
                    other.describe()
                ),
            ))
        }
    })
}

/// `"{key}"` is a blackboard key; anything else a literal.
pub(super) fn binding(v: &Ast) -> Result<Binding, Fail> {
    if let AstKind::Str(s) = &v.kind {
        if let Some(inner) = s.strip_prefix('{').and_then(|rest| rest.strip_suffix('}')) {
            check_key_name(inner).map_err(|m| (v.pos, m))?;
            return Ok(Binding::Key(inner.to_string()));
        }
    }
    literal(v).map(Binding::Literal)
}

pub(super) fn check_key_name(key: &str) -> Result<(), String> {
    let mut chars = key.chars();
    let ok = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(format!(
            "bad blackboard key `{key}`: keys are identifiers like `rgb` or `quilt_mask`"
        ))
    }
}

pub(super) fn list<T: std::fmt::Display>(items: impl Iterator<Item = T>) -> String {
    let v: Vec<String> = items.map(|i| i.to_string()).collect();
    if v.is_empty() {
        "(none)".into()
    } else {
        v.join(", ")
    }
}
