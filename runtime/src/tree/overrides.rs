//! Parameter overrides applied to the parsed tree, before validation: `tuck eval --planner ga` and
//! `tuck run --set PlanSpreading.stop_at=90` change what the tree says without touching its file, and the
//! value is checked exactly as if it had been written there (type, range, a planner's name).

use super::load::RawTree;
use super::syntax::{self, Arg, Ast, AstKind, Pos};
use crate::registry::Registry;

/// Set `param` to `value` on every node named `node` (`None`: on every node whose manifest declares
/// `param`).
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub node: Option<String>,
    pub param: String,
    pub value: Ast,
}

impl Override {
    /// `Node.param=value` or `param=value`, the value in the tree's own syntax (`"ga"`, `90.0`, `true`).
    pub fn parse(text: &str) -> Result<Override, String> {
        let (lhs, value) = text
            .split_once('=')
            .ok_or_else(|| format!("`{text}`: write Node.param=value or param=value"))?;
        let (node, param) = match lhs.trim().split_once('.') {
            Some((node, param)) => (Some(node.trim().to_string()), param.trim().to_string()),
            None => (None, lhs.trim().to_string()),
        };
        if param.is_empty() || node.as_deref() == Some("") {
            return Err(format!("`{text}`: write Node.param=value or param=value"));
        }
        let value = syntax::parse(value.trim())
            .map_err(|e| format!("`{text}`: the value is not RON: {}", e.message))?;
        Ok(Override { node, param, value })
    }

    /// The planner of every node that names one: `tuck eval --planner`.
    pub fn planner(name: &str) -> Override {
        Override {
            node: None,
            param: "planner".into(),
            value: Ast {
                pos: Pos::default(),
                kind: AstKind::Str(name.into()),
            },
        }
    }

    fn describe(&self) -> String {
        match &self.node {
            Some(node) => format!("{node}.{}", self.param),
            None => self.param.clone(),
        }
    }
}

/// `Node.param=value` as given (the value as the tree writes it), for the run log.
impl std::fmt::Display for Override {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.describe(), text(&self.value))
    }
}

/// Applies `o` to every tree of `raw`; an override that changes no node is an error (a misspelt node or
/// parameter must not run the tree unchanged).
pub fn apply(raw: &mut RawTree, registry: &Registry, o: &Override) -> Result<usize, String> {
    if let Some(node) = &o.node {
        let manifest = registry
            .manifest(node)
            .ok_or_else(|| format!("override {}: no node type `{node}`", o.describe()))?;
        if !manifest.params.iter().any(|p| p.name == o.param) {
            let known: Vec<&str> = manifest.params.iter().map(|p| p.name.as_str()).collect();
            return Err(format!(
                "override {}: `{node}` has no parameter `{}`; it has {}",
                o.describe(),
                o.param,
                known.join(", ")
            ));
        }
    }
    let mut changed = 0;
    for ast in raw.asts_mut() {
        changed += set(ast, registry, o);
    }
    if changed == 0 {
        return Err(format!(
            "override {}: the tree has no node it applies to",
            o.describe()
        ));
    }
    Ok(changed)
}

/// A value back as RON text (what an override's value looks like in the run log).
fn text(ast: &Ast) -> String {
    let list = |items: Vec<String>| items.join(", ");
    match &ast.kind {
        AstKind::Bool(b) => b.to_string(),
        AstKind::Int(i) => i.to_string(),
        AstKind::Float(x) => format!("{x:?}"),
        AstKind::Str(s) => format!("{s:?}"),
        AstKind::Ident(n) => n.clone(),
        AstKind::List(items) => format!("[{}]", list(items.iter().map(text).collect())),
        AstKind::Map(entries) => format!(
            "{{{}}}",
            list(
                entries
                    .iter()
                    .map(|(k, v)| format!("{}: {}", text(k), text(v)))
                    .collect()
            )
        ),
        AstKind::Call { name, args } => format!(
            "{name}({})",
            list(
                args.iter()
                    .map(|a| match &a.name {
                        Some((n, _)) => format!("{n}: {}", text(&a.value)),
                        None => text(&a.value),
                    })
                    .collect()
            )
        ),
    }
}

fn applies(name: &str, registry: &Registry, o: &Override) -> bool {
    match &o.node {
        Some(node) => name == node,
        None => registry
            .manifest(name)
            .is_some_and(|m| m.params.iter().any(|p| p.name == o.param)),
    }
}

fn set(ast: &mut Ast, registry: &Registry, o: &Override) -> usize {
    let pos = ast.pos;
    // A node written bare (`Wait`) takes the parameter as its one argument.
    if let AstKind::Ident(name) = &ast.kind {
        if applies(name, registry, o) {
            ast.kind = AstKind::Call {
                name: name.clone(),
                args: Vec::new(),
            };
        }
    }
    let mut changed = 0;
    if let AstKind::Call { name, args } = &mut ast.kind {
        let applies = applies(name, registry, o);
        // The children first: a leaf's own arguments are values, never nodes, so nothing is set twice.
        for arg in args.iter_mut() {
            changed += set(&mut arg.value, registry, o);
        }
        if applies {
            let mut value = o.value.clone();
            value.pos = pos;
            match args
                .iter_mut()
                .find(|a| a.name.as_ref().is_some_and(|(n, _)| *n == o.param))
            {
                Some(arg) => arg.value = value,
                None => args.push(Arg {
                    name: Some((o.param.clone(), pos)),
                    value,
                }),
            }
            changed += 1;
        }
    } else if let AstKind::List(items) = &mut ast.kind {
        for item in items {
            changed += set(item, registry, o);
        }
    }
    changed
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::{parse_header, validate, NodeSpecKind, TreeFile};
    use std::path::Path;
    use tuck_api::Value;

    const TREE: &str = r#"(main: "m", trees: { "m": Sequence([Wait(seconds: 1.0), Wait, LogMessage(message: "hi")]) })"#;

    fn load(overrides: &[&str]) -> Result<TreeFile, String> {
        let registry = Registry::with_core();
        let mut raw = parse_header(TREE, Path::new("t.ron")).unwrap();
        for o in overrides {
            apply(&mut raw, &registry, &Override::parse(o)?)?;
        }
        validate(&raw, &registry).map_err(|e| e.to_string())
    }

    fn waits(tree: &TreeFile) -> Vec<Value> {
        let NodeSpecKind::Control(_, children) = &tree.trees["m"].kind else {
            panic!("a sequence")
        };
        children
            .iter()
            .filter_map(|c| match &c.kind {
                NodeSpecKind::Leaf(l) if l.name == "Wait" => {
                    l.params.values.get("seconds").cloned()
                }
                _ => None,
            })
            .collect()
    }

    #[test]
    fn an_override_sets_the_parameter_of_every_node_of_its_type_written_or_not() {
        let tree = load(&["Wait.seconds=2.5"]).unwrap();
        assert_eq!(waits(&tree), vec![Value::Float(2.5), Value::Float(2.5)]);
        // By parameter alone: every node that declares it.
        let tree = load(&["seconds=0.5"]).unwrap();
        assert_eq!(waits(&tree), vec![Value::Float(0.5), Value::Float(0.5)]);
        assert_eq!(
            waits(&load(&[]).unwrap()),
            vec![Value::Float(1.0), Value::Float(1.0)]
        );
    }

    #[test]
    fn a_bad_override_is_an_error_naming_it_not_a_tree_run_unchanged() {
        let e = load(&["Wiat.seconds=2.0"]).unwrap_err();
        assert!(e.contains("no node type `Wiat`"), "{e}");
        let e = load(&["Wait.secs=2.0"]).unwrap_err();
        assert!(
            e.contains("`Wait` has no parameter `secs`; it has seconds"),
            "{e}"
        );
        let e = load(&["planner=\"ga\""]).unwrap_err();
        assert!(e.contains("the tree has no node it applies to"), "{e}");
        // The value is checked as if the tree had written it.
        let e = load(&["Wait.seconds=\"long\""]).unwrap_err();
        assert!(e.contains("seconds"), "{e}");
        for text in ["Wait.seconds", "=1", ".seconds=1", "Wait.seconds=(("] {
            assert!(Override::parse(text).is_err(), "{text}");
        }
        // What the run log records.
        let o = Override::parse(r#"PlanSpreading.options={"x": [1, 2.5]}"#).unwrap();
        assert_eq!(o.to_string(), r#"PlanSpreading.options={"x": [1, 2.5]}"#);
        assert_eq!(Override::planner("pso").to_string(), r#"planner="pso""#);
    }
}
