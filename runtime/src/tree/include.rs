//! Reading a tree file and the files it includes: top-level fields, include chains, plugins and initial
//! values gathered, every position kept with the file it came from.

use super::args::{check_key_name, expect_str, literal, named_args};
use super::load::{fail, place_from, RawDef, Scope, MAX_INCLUDE_DEPTH, TOP_FIELDS};
use super::syntax::{self, Ast, AstKind, Pos};
use super::text::read_tree_text;
use super::ErrorPolicy;
use crate::error::LoadError;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use tuck_api::Value;

/// What one file (with its includes) gives the file that includes it.
#[derive(Clone)]
pub(super) struct Included {
    pub(super) names: BTreeSet<String>,
    pub(super) blackboard: BTreeMap<String, (Value, Pos)>,
}

/// One file's top-level fields, its includes merged in.
pub(super) struct FileHeader {
    /// The position of the file's opening `(`.
    pub(super) pos: Pos,
    pub(super) main: Option<(String, Pos)>,
    pub(super) names: BTreeSet<String>,
    pub(super) blackboard: BTreeMap<String, (Value, Pos)>,
    pub(super) on_error: ErrorPolicy,
}

/// Reads a file and, depth first, what it includes.
#[derive(Default)]
pub(super) struct Reader {
    pub(super) trees: Vec<RawDef>,
    /// Where each tree name is defined, across files.
    pub(super) defined: BTreeMap<String, Pos>,
    pub(super) scopes: Vec<Scope>,
    pub(super) plugins: Vec<PathBuf>,
    pub(super) plugin_ids: BTreeSet<PathBuf>,
    /// Files read completely, by canonical path: a file included twice (a diamond) is read once.
    pub(super) done: BTreeMap<PathBuf, Included>,
    /// The include chain being read: canonical path, and the path as it was reached (for messages).
    pub(super) stack: Vec<(PathBuf, PathBuf)>,
}

impl Reader {
    pub(super) fn file(
        &mut self,
        text: &str,
        path: &Path,
        root: bool,
    ) -> Result<FileHeader, LoadError> {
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
    pub(super) fn include(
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
