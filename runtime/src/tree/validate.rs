//! Checking every node of a read tree file against the registry: leaves, control nodes, subtrees, their
//! arguments, then the whole-file checks (`checks.rs`). Each error names `file:line:col`.

use super::args::{
    binding, check_key_name, count, expect_str, fields, list, literal, optional_count, required,
    threshold,
};
use super::load::{fail, RawTree, Scope};
use super::syntax::{Arg, Ast, AstKind, Pos};
use super::{
    Binding, Control, LeafSpec, NodeSpec, NodeSpecKind, PreKind, Precondition, TreeFile,
    CONTROL_NODES,
};
use crate::error::LoadError;
use crate::registry::{closest, Registry};
use std::collections::{BTreeMap, BTreeSet};
use tuck_api::{Params, Value};

/// Checks every tree of `raw` (its includes' too) against the registry.
pub fn validate(raw: &RawTree, registry: &Registry) -> Result<TreeFile, LoadError> {
    let at = |pos: Pos, message: String| fail(pos, message, &raw.path);
    let mut trees = BTreeMap::new();
    let autoremap = std::cell::RefCell::new(BTreeSet::new());
    for def in &raw.trees {
        let Some(scope) = raw.scopes.get(def.scope) else {
            return Err(at(
                def.pos,
                format!("internal: no scope for tree \"{}\"", def.name),
            ));
        };
        let checker = Checker {
            registry,
            scope,
            autoremap: &autoremap,
        };
        trees.insert(
            def.name.clone(),
            checker.node(&def.ast).map_err(|(p, m)| at(p, m))?,
        );
    }
    if !trees.contains_key(&raw.main.0) {
        return Err(at(
            raw.main.1,
            format!(
                "main tree \"{}\" is not defined; trees: {}",
                raw.main.0,
                list(trees.keys())
            ),
        ));
    }
    super::checks::check_recursion(&trees).map_err(|(p, m)| at(p, m))?;
    super::checks::expand_autoremaps(&mut trees, &autoremap.borrow());
    super::checks::check_remaps(&trees).map_err(|(p, m)| at(p, m))?;
    let warnings = super::checks::check_types(&trees, &raw.main.0, &raw.blackboard, registry)
        .map_err(|(p, m)| at(p, m))?
        .into_iter()
        .map(|(p, m)| at(p, m).to_string())
        .collect();
    Ok(TreeFile {
        warnings,
        path: raw.path.clone(),
        main: raw.main.0.clone(),
        trees,
        plugins: raw.plugins.clone(),
        blackboard: raw
            .blackboard
            .iter()
            .map(|(k, (v, _))| (k.clone(), v.clone()))
            .collect(),
        on_error: raw.on_error,
    })
}

pub(super) type Fail = (Pos, String);

struct Checker<'a> {
    registry: &'a Registry,
    scope: &'a Scope,
    /// Positions of the SubTrees written with `autoremap: true`, filled in once every tree is built.
    autoremap: &'a std::cell::RefCell<BTreeSet<Pos>>,
}

impl Checker<'_> {
    fn node(&self, ast: &Ast) -> Result<NodeSpec, Fail> {
        let (name, args): (&str, &[Arg]) = match &ast.kind {
            AstKind::Ident(name) => (name, &[]),
            AstKind::Call { name, args } if !name.is_empty() => (name, args),
            other => return Err((ast.pos, format!("expected a node like `Sequence([...])` or `Observe(rgb: \"{{rgb}}\")`, found {}", other.describe()))),
        };
        let pos = ast.pos;
        // `name: "…"` and the `_`-prefixed pre-conditions may sit on any node; they are the node's, not
        // arguments of its kind.
        let (attributes, rest): (Vec<&Arg>, Vec<&Arg>) = args.iter().partition(|a| {
            a.name
                .as_ref()
                .is_some_and(|(n, _)| n == "name" || n.starts_with('_'))
        });
        let (label, attributes): (Vec<&Arg>, Vec<&Arg>) = attributes
            .into_iter()
            .partition(|a| a.name.as_ref().is_some_and(|(n, _)| n == "name"));
        let pre = preconditions(&attributes)?;
        let label = match label.first() {
            Some(arg) => {
                let text = expect_str(&arg.value)?;
                if text.is_empty() || text.contains(['/', '[', ']', ':', '#']) {
                    return Err((
                        arg.value.pos,
                        format!("a node's name must be non-empty text without / [ ] : #, found \"{text}\""),
                    ));
                }
                Some(text)
            }
            None => None,
        };
        let owned: Vec<Arg> = rest.into_iter().cloned().collect();
        let args: &[Arg] = &owned;
        let kind = match name {
            "Sequence" | "Fallback" | "ReactiveSequence" | "ReactiveFallback"
            | "SequenceWithMemory" => {
                let control = match name {
                    "Sequence" => Control::Sequence,
                    "Fallback" => Control::Fallback,
                    "ReactiveSequence" => Control::ReactiveSequence,
                    "SequenceWithMemory" => Control::SequenceWithMemory,
                    _ => Control::ReactiveFallback,
                };
                let f = fields(args, &["children"], name)?;
                NodeSpecKind::Control(
                    control,
                    self.children(name, required(&f, "children", pos, name)?)?,
                )
            }
            "Parallel" => {
                let f = fields(args, &["children", "success", "failure"], name)?;
                let children = self.children(name, required(&f, "children", pos, name)?)?;
                let n = children.len();
                let threshold = |key: &str| f.get(key).map(|v| threshold(v, key, n)).transpose();
                let success = threshold("success")?.unwrap_or(n);
                let failure = threshold("failure")?.unwrap_or(1);
                NodeSpecKind::Control(Control::Parallel { success, failure }, children)
            }
            "Inverter" | "ForceSuccess" | "ForceFailure" => {
                let control = match name {
                    "Inverter" => Control::Inverter,
                    "ForceSuccess" => Control::ForceSuccess,
                    _ => Control::ForceFailure,
                };
                let f = fields(args, &["child"], name)?;
                NodeSpecKind::Control(control, vec![self.node(required(&f, "child", pos, name)?)?])
            }
            "Retry" | "RetryUntilSuccess" | "Repeat" => {
                let count_name = if name == "Repeat" {
                    "times"
                } else {
                    "attempts"
                };
                let f = fields(args, &[count_name, "child"], name)?;
                let count = count(
                    required(&f, count_name, pos, name)?,
                    count_name,
                    1,
                    u32::MAX as usize,
                )? as u32;
                let control = if name == "Repeat" {
                    Control::Repeat { times: count }
                } else {
                    Control::Retry { attempts: count }
                };
                NodeSpecKind::Control(control, vec![self.node(required(&f, "child", pos, name)?)?])
            }
            "Timeout" => {
                let f = fields(args, &["seconds", "child"], name)?;
                let v = required(&f, "seconds", pos, name)?;
                let seconds = match v.kind {
                    AstKind::Int(i) if i > 0 => i as f64,
                    AstKind::Float(x) if x > 0.0 && x.is_finite() => x,
                    _ => {
                        return Err((
                            v.pos,
                            format!(
                                "Timeout's `seconds` must be a positive number, found {}",
                                v.kind.describe()
                            ),
                        ))
                    }
                };
                NodeSpecKind::Control(
                    Control::Timeout { seconds },
                    vec![self.node(required(&f, "child", pos, name)?)?],
                )
            }
            "While" => {
                let f = fields(args, &["condition", "body", "max_iterations"], name)?;
                let condition = self.node(required(&f, "condition", pos, name)?)?;
                let body = self.node(required(&f, "body", pos, name)?)?;
                let max_iterations =
                    optional_count(&f, "max_iterations", 1, u32::MAX as usize)?.map(|n| n as u32);
                NodeSpecKind::Control(Control::While { max_iterations }, vec![condition, body])
            }
            "IfThenElse" | "WhileDoElse" => {
                let f = fields(args, &["children"], name)?;
                let children = self.children(name, required(&f, "children", pos, name)?)?;
                if !(2..=3).contains(&children.len()) {
                    return Err((
                        pos,
                        format!(
                            "{name} takes [condition, then, else] or [condition, then], found {} children",
                            children.len()
                        ),
                    ));
                }
                let control = if name == "IfThenElse" {
                    Control::IfThenElse
                } else {
                    Control::WhileDoElse
                };
                NodeSpecKind::Control(control, children)
            }
            "TryCatch" => {
                let f = fields(args, &["try", "catch", "catch_on_halt"], name)?;
                let attempt = self.node(required(&f, "try", pos, name)?)?;
                let catch = self.node(required(&f, "catch", pos, name)?)?;
                let catch_on_halt = match f.get("catch_on_halt").map(|v| &v.kind) {
                    None => false,
                    Some(AstKind::Bool(b)) => *b,
                    Some(other) => {
                        return Err((
                            f["catch_on_halt"].pos,
                            format!(
                                "TryCatch's `catch_on_halt` must be true or false, found {}",
                                other.describe()
                            ),
                        ))
                    }
                };
                NodeSpecKind::Control(Control::TryCatch { catch_on_halt }, vec![attempt, catch])
            }
            "SubTree" => self.subtree(args, pos)?,
            _ => NodeSpecKind::Leaf(self.leaf(name, args, pos)?),
        };
        Ok(NodeSpec {
            pos,
            name: label,
            pre,
            kind,
        })
    }

    fn children(&self, parent: &str, ast: &Ast) -> Result<Vec<NodeSpec>, Fail> {
        let AstKind::List(items) = &ast.kind else {
            return Err((
                ast.pos,
                format!(
                    "{parent} expects a list of children `[...]`, found {}",
                    ast.kind.describe()
                ),
            ));
        };
        if items.is_empty() {
            return Err((
                ast.pos,
                format!("empty composite: {parent} needs at least one child"),
            ));
        }
        let children: Vec<NodeSpec> = items
            .iter()
            .map(|item| self.node(item))
            .collect::<Result<_, _>>()?;
        // A name is a path segment: two siblings with one name would log as one node.
        let mut seen: BTreeMap<&str, Pos> = BTreeMap::new();
        for c in &children {
            if let Some(name) = &c.name {
                if let Some(first) = seen.insert(name, c.pos) {
                    return Err((
                        c.pos,
                        format!(
                            "two children of {parent} are named \"{name}\" (the first {})",
                            super::load::place_from(first, c.pos)
                        ),
                    ));
                }
            }
        }
        Ok(children)
    }

    fn subtree(&self, args: &[Arg], pos: Pos) -> Result<NodeSpecKind, Fail> {
        let f = fields(args, &["id", "remap", "autoremap"], "SubTree")?;
        let id_ast = required(&f, "id", pos, "SubTree")?;
        let id = expect_str(id_ast)?;
        if !self.scope.names.contains(&id) {
            let known = if self.scope.has_includes {
                "trees in this file and its includes"
            } else {
                "trees in this file"
            };
            return Err((
                id_ast.pos,
                format!(
                    "unknown subtree \"{id}\"; {known}: {}",
                    list(self.scope.names.iter())
                ),
            ));
        }
        let mut remap = BTreeMap::new();
        if let Some(m) = f.get("remap") {
            let AstKind::Map(entries) = &m.kind else {
                return Err((
                    m.pos,
                    format!(
                        "remap expects a map {{\"inner_key\": \"{{outer_key}}\"}}, found {}",
                        m.kind.describe()
                    ),
                ));
            };
            for (key, value) in entries {
                let inner = expect_str(key)?;
                check_key_name(&inner).map_err(|m| (key.pos, m))?;
                remap.insert(inner, binding(value)?);
            }
        }
        if let Some(a) = f.get("autoremap") {
            match a.kind {
                AstKind::Bool(true) => {
                    self.autoremap.borrow_mut().insert(pos);
                }
                AstKind::Bool(false) => {}
                ref other => {
                    return Err((
                        a.pos,
                        format!(
                            "autoremap expects true or false, found {}",
                            other.describe()
                        ),
                    ))
                }
            }
        }
        Ok(NodeSpecKind::SubTree { id, remap })
    }

    fn leaf(&self, name: &str, args: &[Arg], pos: Pos) -> Result<LeafSpec, Fail> {
        let Some(manifest) = self.registry.manifest(name) else {
            let hint = closest(
                name,
                self.registry
                    .nodes
                    .keys()
                    .map(String::as_str)
                    .chain(CONTROL_NODES.iter().copied()),
            );
            return Err((
                pos,
                format!("unknown node `{name}`{hint}; `tuck nodes` lists every registered node"),
            ));
        };
        let mut spec = LeafSpec {
            name: name.to_string(),
            params: Params::default(),
            inputs: BTreeMap::new(),
            outputs: BTreeMap::new(),
        };
        for arg in args {
            let Some((arg_name, arg_pos)) = &arg.name else {
                return Err((
                    arg.value.pos,
                    format!("arguments of {name} are named, like `{name}(port: \"{{key}}\")`"),
                ));
            };
            let (arg_name, arg_pos) = (arg_name.as_str(), *arg_pos);
            let v = &arg.value;
            let already = spec.inputs.contains_key(arg_name)
                || spec.outputs.contains_key(arg_name)
                || spec.params.values.contains_key(arg_name);
            if already {
                return Err((arg_pos, format!("`{arg_name}` is set twice")));
            }
            if let Some(port) = manifest.find_input(arg_name) {
                let b = binding(v)?;
                if let Binding::Literal(value) = &b {
                    if !port.ty.has_literal() {
                        return Err((v.pos, format!("wrong literal type for input `{arg_name}` of {name}: it takes {}, which only comes from the blackboard (write \"{{key}}\")", port.ty)));
                    }
                    let coerced = value.clone().coerce(port.ty).ok_or_else(|| {
                        (v.pos, format!("wrong literal type for input `{arg_name}` of {name}: expected {}, found {}", port.ty, value.ty()))
                    })?;
                    spec.inputs
                        .insert(arg_name.to_string(), Binding::Literal(coerced));
                } else {
                    spec.inputs.insert(arg_name.to_string(), b);
                }
            } else if manifest.find_output(arg_name).is_some() {
                match binding(v)? {
                    Binding::Key(key) => {
                        spec.outputs.insert(arg_name.to_string(), key);
                    }
                    Binding::Literal(_) => {
                        return Err((v.pos, format!("a literal on output port `{arg_name}` of {name}: outputs name a blackboard key, like \"{{{arg_name}}}\"")));
                    }
                }
            } else if let Some(param) = manifest.find_param(arg_name) {
                if matches!(binding(v)?, Binding::Key(_)) {
                    return Err((v.pos, format!("parameter `{arg_name}` of {name} takes a literal, not a blackboard key (parameters are fixed when the tree loads)")));
                }
                let value = literal(v)?;
                param.check(&value).map_err(|e| {
                    let hint = match &value {
                        Value::Text(word) => {
                            closest(word, param.choices.iter().map(String::as_str))
                        }
                        _ => String::new(),
                    };
                    (
                        v.pos,
                        format!("parameter `{arg_name}` of {name}: {e}{hint}"),
                    )
                })?;
                if let (Some(kind), Value::Text(word)) = (param.refers, &value) {
                    self.registry
                        .check_reference(kind, word)
                        .map_err(|e| (v.pos, format!("parameter `{arg_name}` of {name}: {e}")))?;
                }
                let value = value.coerce(param.ty).ok_or_else(|| {
                    (
                        v.pos,
                        format!("parameter `{arg_name}` of {name}: expected {}", param.ty),
                    )
                })?;
                spec.params.values.insert(arg_name.to_string(), value);
            } else {
                let mut expected: Vec<String> = Vec::new();
                expected.extend(manifest.inputs.iter().map(|p| format!("input {}", p.name)));
                expected.extend(
                    manifest
                        .outputs
                        .iter()
                        .map(|p| format!("output {}", p.name)),
                );
                expected.extend(
                    manifest
                        .params
                        .iter()
                        .map(|p| format!("parameter {}", p.name)),
                );
                let expected = if expected.is_empty() {
                    "it takes none".to_string()
                } else {
                    format!("expected one of: {}", expected.join(", "))
                };
                let hint = closest(
                    arg_name,
                    manifest
                        .inputs
                        .iter()
                        .chain(&manifest.outputs)
                        .map(|p| p.name.as_str())
                        .chain(manifest.params.iter().map(|p| p.name.as_str())),
                );
                return Err((
                    arg_pos,
                    format!("unknown port or parameter `{arg_name}` for {name}{hint}; {expected}"),
                ));
            }
        }
        for port in manifest.inputs.iter().filter(|p| p.required) {
            if !spec.inputs.contains_key(&port.name) {
                return Err((
                    pos,
                    format!(
                        "missing required port `{}` ({}: {}) of {name}",
                        port.name, port.ty, port.doc
                    ),
                ));
            }
        }
        for param in &manifest.params {
            if spec.params.values.contains_key(&param.name) {
                continue;
            }
            match &param.default {
                Some(default) => {
                    // A default is the plugin's word, but it must name something this registry has too.
                    if let (Some(kind), Value::Text(word)) = (param.refers, default) {
                        self.registry.check_reference(kind, word).map_err(|e| {
                            (
                                pos,
                                format!("parameter `{}` of {name} (default): {e}", param.name),
                            )
                        })?;
                    }
                    spec.params
                        .values
                        .insert(param.name.clone(), default.clone());
                }
                None => {
                    return Err((
                        pos,
                        format!(
                            "missing required parameter `{}` ({}: {}) of {name}",
                            param.name, param.ty, param.doc
                        ),
                    ))
                }
            }
        }
        Ok(spec)
    }
}

/// The pre-condition attributes of a node, in the order they are checked (`_failure_if`, `_success_if`,
/// `_skip_if`, `_while`), each `"{key}"` or `"!{key}"`.
fn preconditions(attributes: &[&Arg]) -> Result<Vec<Precondition>, Fail> {
    let mut found: BTreeMap<usize, Precondition> = BTreeMap::new();
    for arg in attributes {
        let Some((name, at)) = &arg.name else {
            continue;
        };
        let Some(order) = PreKind::ALL.iter().position(|k| k.attribute() == name) else {
            return Err((
                *at,
                format!(
                    "unknown attribute `{name}`{}; a node's attributes are name, {}",
                    closest(name, PreKind::ALL.iter().map(|k| k.attribute())),
                    list(PreKind::ALL.iter().map(|k| k.attribute()))
                ),
            ));
        };
        let text = expect_str(&arg.value)?;
        let (negated, braced) = match text.strip_prefix('!') {
            Some(rest) => (true, rest),
            None => (false, text.as_str()),
        };
        let Some(key) = braced.strip_prefix('{').and_then(|r| r.strip_suffix('}')) else {
            return Err((
                arg.value.pos,
                format!("`{name}` takes a blackboard key holding a bool, \"{{key}}\" or \"!{{key}}\", found \"{text}\""),
            ));
        };
        check_key_name(key).map_err(|m| (arg.value.pos, m))?;
        let kind = PreKind::ALL[order];
        if found
            .insert(
                order,
                Precondition {
                    kind,
                    key: key.to_string(),
                    negated,
                },
            )
            .is_some()
        {
            return Err((*at, format!("`{name}` is set twice")));
        }
    }
    Ok(found.into_values().collect())
}
