//! Turns a tree file's syntax into a [`TreeFile`], checking every node against the registry. Each error names
//! `file:line:col` and what was expected there. A file may `include` others: their trees, plugins and
//! blackboard entries join its own, and every position keeps the file it came from.

use super::include::Reader;
use super::syntax::{Ast, Pos};
use super::text::read_tree_text;
use super::validate::validate;
use super::{ErrorPolicy, TreeFile};
use crate::error::{LoadError, RunError};
use crate::registry::Registry;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use tuck_api::Value;

/// A parsed tree file, its includes read in, whose nodes are not checked yet: enough to know which plugins it
/// needs.
#[derive(Clone, Debug)]
pub struct RawTree {
    pub path: PathBuf,
    /// Of the file and everything it includes, each resolved against its own file's folder, each once.
    pub plugins: Vec<PathBuf>,
    pub(super) main: (String, Pos),
    /// Every tree of the file and of its includes.
    pub(super) trees: Vec<RawDef>,
    /// Per file read, the trees its SubTrees may call.
    pub(super) scopes: Vec<Scope>,
    /// Initial values with the position of their key.
    pub(super) blackboard: BTreeMap<String, (Value, Pos)>,
    pub(super) on_error: ErrorPolicy,
}

#[derive(Clone, Debug)]
pub(super) struct RawDef {
    pub(super) name: String,
    pub(super) pos: Pos,
    pub(super) ast: Ast,
    /// Index into [`RawTree::scopes`]: the file that defines it.
    pub(super) scope: usize,
}

/// The trees a file's SubTrees may call: its own and those of its includes, transitively.
#[derive(Clone, Debug)]
pub(super) struct Scope {
    pub(super) names: BTreeSet<String>,
    pub(super) has_includes: bool,
}

pub(super) const TOP_FIELDS: &[&str] = &[
    "main",
    "trees",
    "plugins",
    "blackboard",
    "on_error",
    "include",
];

/// Include chains longer than this are refused; cycles are caught anyway, this bounds the reader's recursion.
pub(super) const MAX_INCLUDE_DEPTH: usize = 64;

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
pub(super) fn fail(pos: Pos, message: String, fallback: &Path) -> LoadError {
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
