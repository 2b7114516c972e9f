//! Turns a tree file's syntax into a [`TreeFile`], checking every node against the registry. Each error names
//! `file:line:col` and what was expected there. A file may `include` others: their trees, plugins and
//! blackboard entries join its own, and every position keeps the file it came from.

use super::args::{
    binding, check_key_name, count, expect_str, fields, list, literal, named_args, optional_count,
    required,
};
use super::syntax::{self, Arg, Ast, AstKind, Pos};
use super::text::read_tree_text;
use super::{
    Binding, Control, ErrorPolicy, LeafSpec, NodeSpec, NodeSpecKind, TreeFile, CONTROL_NODES,
};
use crate::error::{LoadError, RunError};
use crate::registry::{closest, Registry};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use tuck_api::{Params, Value};

/// A parsed tree file, its includes read in, whose nodes are not checked yet: enough to know which plugins it
/// needs.
#[derive(Clone, Debug)]
pub struct RawTree {
    pub path: PathBuf,
    /// Of the file and everything it includes, each resolved against its own file's folder, each once.
    pub plugins: Vec<PathBuf>,
    main: (String, Pos),
    /// Every tree of the file and of its includes.
    trees: Vec<RawDef>,
    /// Per file read, the trees its SubTrees may call.
    scopes: Vec<Scope>,
    /// Initial values with the position of their key.
    blackboard: BTreeMap<String, (Value, Pos)>,
    on_error: ErrorPolicy,
}

#[derive(Clone, Debug)]
struct RawDef {
    name: String,
    pos: Pos,
    ast: Ast,
    /// Index into [`RawTree::scopes`]: the file that defines it.
    scope: usize,
}

/// The trees a file's SubTrees may call: its own and those of its includes, transitively.
#[derive(Clone, Debug)]
struct Scope {
    names: BTreeSet<String>,
    has_includes: bool,
}

const TOP_FIELDS: &[&str] = &[
    "main",
    "trees",
    "plugins",
    "blackboard",
    "on_error",
    "include",
];

/// Include chains longer than this are refused; cycles are caught anyway, this bounds the reader's recursion.
const MAX_INCLUDE_DEPTH: usize = 64;

/// Reads `path`, loads the plugins it (and its includes) list into `registry`, and validates it.
pub fn load(path: &Path, registry: &mut Registry) -> Result<TreeFile, RunError> {
    load_with(path, registry, &[])
}

/// [`load`] with parameter overrides applied to the parsed tree before validation (see
/// [`super::overrides`]): the file is never rewritten.
pub fn load_with(
    path: &Path,
    registry: &mut Registry,
    overrides: &[super::overrides::Override],
) -> Result<TreeFile, RunError> {
    let mut raw = read_header(path)?;
    for plugin in &raw.plugins {
        crate::plugin_loader::load_plugin(registry, plugin)?;
    }
    for o in overrides {
        super::overrides::apply(&mut raw, registry, o).map_err(|message| LoadError {
            file: path.to_path_buf(),
            pos: raw.main.1,
            message,
        })?;
    }
    Ok(validate(&raw, registry)?)
}

/// Reads and parses `path` and the files it includes: top-level fields checked, trees not yet.
pub fn read_header(path: &Path) -> Result<RawTree, LoadError> {
    let text = read_tree_text(path).map_err(|(pos, message)| LoadError {
        file: path.to_path_buf(),
        pos,
        message: format!("cannot read the tree file: {message}"),
    })?;
    parse_header(&text, path)
}

/// Parses tree-file `text` as if read from `path` (which names errors and anchors relative plugin and include
/// paths). Included files are read from disk.
pub fn parse_header(text: &str, path: &Path) -> Result<RawTree, LoadError> {
    let mut reader = Reader::default();
    // A path that is not on disk (text given directly) cannot be included again, so it needs no identity.
    let identity = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    reader.stack.push((identity, path.to_path_buf()));
    let root = reader.file(text, path, true)?;
    let Some(main) = root.main else {
        return Err(LoadError {
            file: path.to_path_buf(),
            pos: root.pos,
            message: "missing field `main`: the name of the tree to run".into(),
        });
    };
    Ok(RawTree {
        path: path.to_path_buf(),
        plugins: reader.plugins,
        main,
        trees: reader.trees,
        scopes: reader.scopes,
        blackboard: root.blackboard,
        on_error: root.on_error,
    })
}

/// A positioned error, in the file the position is in (`fallback` for one that knows none).
fn fail(pos: Pos, message: String, fallback: &Path) -> LoadError {
    LoadError {
        file: pos
            .file
            .map_or_else(|| fallback.to_path_buf(), Path::to_path_buf),
        pos,
        message,
    }
}

/// `there` as seen from an error at `here`: `line:col` in the same file, `file:line:col` in another.
pub(super) fn place_from(there: Pos, here: Pos) -> String {
    if there.file == here.file {
        there.to_string()
    } else {
        there.place()
    }
}

/// What one file (with its includes) gives the file that includes it.
#[derive(Clone)]
struct Included {
    names: BTreeSet<String>,
    blackboard: BTreeMap<String, (Value, Pos)>,
}

/// One file's top-level fields, its includes merged in.
struct FileHeader {
    /// The position of the file's opening `(`.
    pos: Pos,
    main: Option<(String, Pos)>,
    names: BTreeSet<String>,
    blackboard: BTreeMap<String, (Value, Pos)>,
    on_error: ErrorPolicy,
}

/// Reads a file and, depth first, what it includes.
#[derive(Default)]
struct Reader {
    trees: Vec<RawDef>,
    /// Where each tree name is defined, across files.
    defined: BTreeMap<String, Pos>,
    scopes: Vec<Scope>,
    plugins: Vec<PathBuf>,
    plugin_ids: BTreeSet<PathBuf>,
    /// Files read completely, by canonical path: a file included twice (a diamond) is read once.
    done: BTreeMap<PathBuf, Included>,
    /// The include chain being read: canonical path, and the path as it was reached (for messages).
    stack: Vec<(PathBuf, PathBuf)>,
}

impl Reader {
    fn file(&mut self, text: &str, path: &Path, root: bool) -> Result<FileHeader, LoadError> {
        let at = |pos: Pos, message: String| fail(pos, message, path);
        let ast = syntax::parse_file(text, path).map_err(|e| at(e.pos, e.message))?;
        let AstKind::Call { name, args } = &ast.kind else {
            return Err(at(
                ast.pos,
                format!(
                    "expected the tree file's `( main: ..., trees: {{...}} )`, found {}",
                    ast.kind.describe()
                ),
            ));
        };
        if !name.is_empty() {
            return Err(at(
                ast.pos,
                format!("expected `(` to open the tree file, found `{name}(`"),
            ));
        }
        let fields = named_args(args, TOP_FIELDS, "the tree file").map_err(|(p, m)| at(p, m))?;
        // An included file's `main` is what runs it on its own; here it is checked and ignored.
        let main = match fields.get("main") {
            Some(v) => Some((expect_str(v).map_err(|(p, m)| at(p, m))?, v.pos)),
            None if root => {
                return Err(at(
                    ast.pos,
                    "missing field `main`: the name of the tree to run".into(),
                ))
            }
            None => None,
        };
        let base = path.parent().unwrap_or(Path::new("."));
        if let Some(v) = fields.get("plugins") {
            let AstKind::List(items) = &v.kind else {
                return Err(at(
                    v.pos,
                    format!(
                        "expected a list of plugin paths, found {}",
                        v.kind.describe()
                    ),
                ));
            };
            for item in items {
                let plugin = base.join(expect_str(item).map_err(|(p, m)| at(p, m))?);
                // Two files naming one library must not load it twice (its nodes would clash).
                let id = std::fs::canonicalize(&plugin).unwrap_or_else(|_| plugin.clone());
                if self.plugin_ids.insert(id) {
                    self.plugins.push(plugin);
                }
            }
        }
        // Includes are read before this file's trees, so a name this file redefines is reported here.
        let mut names = BTreeSet::new();
        let mut inherited: BTreeMap<String, (Value, Pos)> = BTreeMap::new();
        let mut has_includes = false;
        // Keys two includes set differently: an error unless this file sets them itself.
        let mut clashes: BTreeMap<String, (Pos, Pos)> = BTreeMap::new();
        if let Some(v) = fields.get("include") {
            let AstKind::List(items) = &v.kind else {
                return Err(at(
                    v.pos,
                    format!(
                        "expected a list of tree files to include, found {}",
                        v.kind.describe()
                    ),
                ));
            };
            for item in items {
                let rel = expect_str(item).map_err(|(p, m)| at(p, m))?;
                let child = self.include(base, &rel, item.pos, path)?;
                has_includes = true;
                names.extend(child.names);
                for (key, (value, pos)) in child.blackboard {
                    match inherited.get(&key) {
                        Some((other, other_pos)) if *other != value => {
                            clashes.entry(key).or_insert((pos, *other_pos));
                        }
                        Some(_) => {}
                        None => {
                            inherited.insert(key, (value, pos));
                        }
                    }
                }
            }
        }
        let scope = self.scopes.len();
        match fields.get("trees") {
            Some(Ast {
                kind: AstKind::Map(entries),
                ..
            }) => {
                for (key, value) in entries {
                    let name = expect_str(key).map_err(|(p, m)| at(p, m))?;
                    if let Some(first) = self.defined.get(&name) {
                        return Err(at(
                            key.pos,
                            format!(
                                "tree \"{name}\" is defined twice: here and at {}",
                                place_from(*first, key.pos)
                            ),
                        ));
                    }
                    self.defined.insert(name.clone(), key.pos);
                    names.insert(name.clone());
                    self.trees.push(RawDef {
                        name,
                        pos: key.pos,
                        ast: value.clone(),
                        scope,
                    });
                }
            }
            Some(other) => {
                return Err(at(
                    other.pos,
                    format!(
                        "expected a map of named trees, found {}",
                        other.kind.describe()
                    ),
                ))
            }
            None => {
                return Err(at(
                    ast.pos,
                    "missing field `trees`: a map from tree names to trees".into(),
                ))
            }
        }
        self.scopes.push(Scope {
            names: names.clone(),
            has_includes,
        });
        // This file's own initial values win over its includes'.
        let mut own = BTreeMap::new();
        if let Some(v) = fields.get("blackboard") {
            let AstKind::Map(entries) = &v.kind else {
                return Err(at(
                    v.pos,
                    format!(
                        "expected a map of initial blackboard values, found {}",
                        v.kind.describe()
                    ),
                ));
            };
            for (key, value) in entries {
                let name = expect_str(key).map_err(|(p, m)| at(p, m))?;
                check_key_name(&name).map_err(|m| at(key.pos, m))?;
                own.insert(name, (literal(value).map_err(|(p, m)| at(p, m))?, key.pos));
            }
        }
        if let Some((key, (pos, other))) = clashes.iter().find(|(k, _)| !own.contains_key(*k)) {
            return Err(at(
                *pos,
                format!(
                    "blackboard key `{key}` gets two initial values from included files, here and at {}; set it in {} to choose",
                    place_from(*other, *pos),
                    path.display()
                ),
            ));
        }
        let mut blackboard = inherited;
        blackboard.extend(own);
        // Checked in every file; only the including (top) file's policy applies.
        let on_error = match fields.get("on_error") {
            None => ErrorPolicy::FailNode,
            Some(v) => match expect_str(v).map_err(|(p, m)| at(p, m))?.as_str() {
                "fail_node" => ErrorPolicy::FailNode,
                "abort_tree" => ErrorPolicy::AbortTree,
                other => {
                    return Err(at(
                        v.pos,
                        format!("on_error is \"fail_node\" or \"abort_tree\", found \"{other}\""),
                    ))
                }
            },
        };
        Ok(FileHeader {
            pos: ast.pos,
            main,
            names,
            blackboard,
            on_error,
        })
    }

    /// Reads the file that the include entry `rel` (at `pos` in `includer`) names.
    fn include(
        &mut self,
        base: &Path,
        rel: &str,
        pos: Pos,
        includer: &Path,
    ) -> Result<Included, LoadError> {
        let target = base.join(rel);
        let unreadable = |reason: String| {
            fail(
                pos,
                format!(
                    "cannot read included file \"{rel}\" (tried {}): {reason}",
                    target.display()
                ),
                includer,
            )
        };
        let canonical = std::fs::canonicalize(&target).map_err(|e| unreadable(e.to_string()))?;
        if let Some(start) = self.stack.iter().position(|(c, _)| *c == canonical) {
            let chain: Vec<String> = self.stack[start..]
                .iter()
                .map(|(_, shown)| shown.display().to_string())
                .chain([target.display().to_string()])
                .collect();
            return Err(fail(
                pos,
                format!("include cycle: {}", chain.join(" → ")),
                includer,
            ));
        }
        if let Some(done) = self.done.get(&canonical) {
            return Ok(done.clone());
        }
        if self.stack.len() > MAX_INCLUDE_DEPTH {
            return Err(fail(
                pos,
                format!("includes nested more than {MAX_INCLUDE_DEPTH} deep"),
                includer,
            ));
        }
        let text = read_tree_text(&canonical).map_err(|(at, reason)| {
            if at == Pos::default() {
                unreadable(reason)
            } else {
                // Bad bytes are the included file's to fix: point there.
                LoadError {
                    file: target.clone(),
                    pos: at,
                    message: reason,
                }
            }
        })?;
        self.stack.push((canonical.clone(), target.clone()));
        let header = self.file(&text, &target, false)?;
        self.stack.pop();
        let included = Included {
            names: header.names,
            blackboard: header.blackboard,
        };
        self.done.insert(canonical, included.clone());
        Ok(included)
    }
}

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
        let kind = match name {
            "Sequence" | "Fallback" | "ReactiveSequence" | "ReactiveFallback" => {
                let control = match name {
                    "Sequence" => Control::Sequence,
                    "Fallback" => Control::Fallback,
                    "ReactiveSequence" => Control::ReactiveSequence,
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
                let success = optional_count(&f, "success", 1, n)?.unwrap_or(n);
                let failure = optional_count(&f, "failure", 1, n)?.unwrap_or(1);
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
            "SubTree" => self.subtree(args, pos)?,
            _ => NodeSpecKind::Leaf(self.leaf(name, args, pos)?),
        };
        Ok(NodeSpec { pos, kind })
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
        items.iter().map(|item| self.node(item)).collect()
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

impl RawTree {
    /// Every tree's body, included trees too: what overrides edit.
    pub(super) fn asts_mut(&mut self) -> impl Iterator<Item = &mut Ast> {
        self.trees.iter_mut().map(|d| &mut d.ast)
    }

    /// Positions aren't needed past validation, but tests check the header's pieces. Included trees count.
    pub fn tree_names(&self) -> Vec<&str> {
        self.trees.iter().map(|d| d.name.as_str()).collect()
    }
}
