//! Reads the `.npz` shards `tuck sim datagen` writes (uncompressed zips of `.npy` arrays) into one
//! [`Dataset`] of transitions (S_k, o_k, S_{k+1}).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use tuck_api::{GridAction, GRID_SIZE};

const CELLS: usize = GRID_SIZE * GRID_SIZE;

/// One array of an `.npy` file: its dtype descriptor, shape and raw little-endian bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    pub descr: String,
    pub shape: Vec<usize>,
    pub data: Vec<u8>,
}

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

fn u16_at(b: &[u8], at: usize) -> Result<u16, String> {
    b.get(at..at + 2)
        .map(|s| u16::from_le_bytes([s[0], s[1]]))
        .ok_or_else(|| "truncated zip".to_string())
}

fn u32_at(b: &[u8], at: usize) -> Result<u32, String> {
    b.get(at..at + 4)
        .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
        .ok_or_else(|| "truncated zip".to_string())
}

/// The arrays of an uncompressed `.npz` (as `tuck sim datagen` and `numpy.savez` write them), by name
/// without `.npy`. Compressed members are refused.
pub fn read_npz(bytes: &[u8]) -> Result<BTreeMap<String, NpyArray>, String> {
    let mut out = BTreeMap::new();
    let mut at = 0;
    while u32_at(bytes, at).ok() == Some(0x0403_4b50) {
        let flags = u16_at(bytes, at + 6)?;
        let method = u16_at(bytes, at + 8)?;
        let size = u32_at(bytes, at + 18)? as usize;
        let name_len = u16_at(bytes, at + 26)? as usize;
        let extra_len = u16_at(bytes, at + 28)? as usize;
        let name_at = at + 30;
        let name = bytes
            .get(name_at..name_at + name_len)
            .map(|n| String::from_utf8_lossy(n).into_owned())
            .ok_or("truncated zip")?;
        if method != 0 {
            return Err(format!(
                "member {name} is compressed (method {method}); only stored .npz files are read"
            ));
        }
        if flags & 8 != 0 {
            return Err(format!(
                "member {name} has a trailing data descriptor; only plainly stored .npz files are read"
            ));
        }
        let data_at = name_at + name_len + extra_len;
        let data = bytes
            .get(data_at..data_at + size)
            .ok_or_else(|| format!("member {name} is truncated"))?;
        let key = name.strip_suffix(".npy").unwrap_or(&name).to_string();
        out.insert(key, read_npy(data).map_err(|e| format!("{name}: {e}"))?);
        at = data_at + size;
    }
    if out.is_empty() {
        return Err("not an .npz file (no zip members)".into());
    }
    Ok(out)
}

/// One `.npy` (format 1.x or 2.x, C order).
pub fn read_npy(b: &[u8]) -> Result<NpyArray, String> {
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err("not an .npy array".into());
    }
    let (header_len, start) = match b[6] {
        1 => (u16_at(b, 8)? as usize, 10),
        2 | 3 => (u32_at(b, 8)? as usize, 12),
        v => return Err(format!(".npy format version {v} is not supported")),
    };
    let header = b
        .get(start..start + header_len)
        .map(|h| String::from_utf8_lossy(h).into_owned())
        .ok_or("truncated .npy header")?;
    let field = |key: &str| -> Result<&str, String> {
        let k = header
            .find(&format!("'{key}':"))
            .ok_or_else(|| format!("header has no '{key}'"))?;
        Ok(header[k + key.len() + 3..].trim_start())
    };
    let descr = field("descr")?;
    let descr = descr
        .strip_prefix('\'')
        .and_then(|d| d.split('\'').next())
        .ok_or("bad descr")?
        .to_string();
    if field("fortran_order")?.starts_with("True") {
        return Err("Fortran-order arrays are not supported".into());
    }
    let shape = field("shape")?;
    let shape = shape
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or("bad shape")?;
    let shape: Vec<usize> = shape
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().map_err(|_| format!("bad shape entry `{s}`")))
        .collect::<Result<_, _>>()?;
    let item = match descr.as_str() {
        "|u1" | "|i1" | "|b1" => 1,
        "<f4" | "<i4" | "<u4" => 4,
        "<f8" | "<i8" | "<u8" => 8,
        d => return Err(format!("dtype {d} is not supported")),
    };
    let count: usize = shape.iter().product();
    let data = b
        .get(start + header_len..start + header_len + count * item)
        .ok_or_else(|| format!("array data is truncated: {count} items of {item} bytes"))?
        .to_vec();
    Ok(NpyArray { descr, shape, data })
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

    #[test]
    fn garbage_is_refused() {
        assert!(read_npz(b"PK\x05\x06 nothing").is_err());
        assert!(read_npy(b"\x93NUMPY\x09\x00").is_err());
    }
}
