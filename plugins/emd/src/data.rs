//! Reads the `.npz` shards `tuck sim datagen` writes (uncompressed zips of `.npy` arrays) into one
//! [`Dataset`] of transitions (S_k, o_k, S_{k+1}).

use std::path::{Path, PathBuf};

use tuck_api::{GridAction, GRID_SIZE};
use tuck_npz::{read_npz, NpyArray};

const CELLS: usize = GRID_SIZE * GRID_SIZE;

/// Transitions of one or more shards, in shard-name order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dataset {
    /// S_k, `len() × 64²` levels.
    pub before: Vec<u8>,
    pub action: Vec<GridAction>,
    /// S_{k+1}.
    pub after: Vec<u8>,
    /// 0: random, 1: final covering.
    pub kind: Vec<u8>,
}

impl Dataset {
    pub fn len(&self) -> usize {
        self.action.len()
    }

    pub fn is_empty(&self) -> bool {
        self.action.is_empty()
    }

    pub fn before(&self, i: usize) -> &[u8] {
        &self.before[i * CELLS..(i + 1) * CELLS]
    }

    pub fn after(&self, i: usize) -> &[u8] {
        &self.after[i * CELLS..(i + 1) * CELLS]
    }

    /// Every shard (`random_*.npz`, `final_*.npz`) in `dir`.
    pub fn load_dir(dir: &Path) -> Result<Dataset, String> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| format!("{}: {e}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                (name.starts_with("random_") || name.starts_with("final_"))
                    && name.ends_with(".npz")
            })
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(format!(
                "{} holds no random_*.npz or final_*.npz shards (make them with `tuck sim datagen --out {}`)",
                dir.display(),
                dir.display()
            ));
        }
        let mut all = Dataset::default();
        for f in &files {
            all.append(Dataset::load_shard(f)?);
        }
        Ok(all)
    }

    pub fn append(&mut self, other: Dataset) {
        self.before.extend(other.before);
        self.action.extend(other.action);
        self.after.extend(other.after);
        self.kind.extend(other.kind);
    }

    /// One shard.
    pub fn load_shard(path: &Path) -> Result<Dataset, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut arrays = read_npz(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        let err = |m: String| format!("{}: {m}", path.display());
        let mut take = |name: &str, descr: &str| -> Result<NpyArray, String> {
            let a = arrays
                .remove(name)
                .ok_or_else(|| err(format!("no array `{name}`")))?;
            if a.descr != descr {
                return Err(err(format!(
                    "array `{name}` is {}, expected {descr}",
                    a.descr
                )));
            }
            Ok(a)
        };
        let before = take("before", "|u1")?;
        let after = take("after", "|u1")?;
        let action = take("action", "<f4")?;
        let kind = take("kind", "|u1")?;
        let n = action.shape.first().copied().unwrap_or(0);
        let grid = [n, GRID_SIZE, GRID_SIZE];
        if before.shape != grid
            || after.shape != grid
            || action.shape != [n, 4]
            || kind.shape != [n]
        {
            return Err(err(format!(
                "shapes before {:?}, after {:?}, action {:?}, kind {:?} do not describe {n} transitions of \
                 {GRID_SIZE}×{GRID_SIZE} grids",
                before.shape, after.shape, action.shape, kind.shape
            )));
        }
        let action = action
            .data
            .chunks_exact(16)
            .map(|c| {
                let f = |k: usize| f32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
                [f(0), f(4), f(8), f(12)]
            })
            .collect();
        Ok(Dataset {
            before: before.data,
            action,
            after: after.data,
            kind: kind.data,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_folder_says_how_to_make_data() {
        let dir = std::env::temp_dir().join(format!("tuck-emd-empty-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = Dataset::load_dir(&dir).unwrap_err();
        assert!(e.contains("tuck sim datagen"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
