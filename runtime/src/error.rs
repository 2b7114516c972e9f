//! The runtime's error families: a tree that must be fixed (`LoadError`), a plugin that can't be loaded
//! (`PluginError`), and a run that could not go on (`RunError`).

use crate::tree::syntax::Pos;
use std::fmt;
use std::path::PathBuf;
use thiserror::Error;

/// Something in a tree file must be fixed; `file:line:col: message`. Where `pos` knows its file (a node of
/// an included file, reported by code that only knows the main file) that file is shown.
#[derive(Clone, Debug, PartialEq, Error)]
pub struct LoadError {
    pub file: PathBuf,
    pub pos: Pos,
    pub message: String,
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = self.pos.file.unwrap_or(&self.file);
        write!(f, "{}:{}: {}", file.display(), self.pos, self.message)
    }
}

/// A plugin library could not be loaded or registered.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum PluginError {
    #[error("{path}: cannot open: {reason}")]
    Open { path: PathBuf, reason: String },
    #[error("{path}: not a tuck plugin: {reason}")]
    NotAPlugin { path: PathBuf, reason: String },
    #[error("{path}: refused: {reason}")]
    Incompatible { path: PathBuf, reason: String },
    #[error("{origin}: {kind} `{name}` is already registered by {owner}")]
    Duplicate {
        origin: String,
        kind: &'static str,
        name: String,
        owner: String,
    },
    #[error("{origin}: {reason}")]
    Register { origin: String, reason: String },
}

/// A run that could not start or go on.
#[derive(Debug, Error)]
pub enum RunError {
    #[error("{0}")]
    Load(#[from] LoadError),
    #[error("{0}")]
    Plugin(#[from] PluginError),
    #[error("{0}")]
    Backend(String),
    #[error("run log: {0}")]
    Log(String),
}
