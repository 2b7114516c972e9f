//! Reads uncompressed NumPy `.npz` files (as `write` and `numpy.savez` make them) into raw arrays.

use std::collections::BTreeMap;

/// One array of an `.npy` file: its dtype descriptor, shape and raw little-endian bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    pub descr: String,
    pub shape: Vec<usize>,
    pub data: Vec<u8>,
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
    fn garbage_is_refused() {
        assert!(read_npz(b"PK\x05\x06 nothing").is_err());
        assert!(read_npy(b"\x93NUMPY\x09\x00").is_err());
    }

    #[test]
    fn it_reads_back_what_write_writes() {
        let dir = std::env::temp_dir().join(format!("tuck-npz-round-trip-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.npz");
        let bytes: Vec<u8> = (0..12).collect();
        let floats = [1.5f32, -2.0];
        crate::write(
            &path,
            &[
                crate::Array {
                    name: "u",
                    shape: vec![3, 4],
                    data: crate::Data::U8(&bytes),
                },
                crate::Array {
                    name: "f",
                    shape: vec![2],
                    data: crate::Data::F32(&floats),
                },
            ],
        )
        .unwrap();
        let arrays = read_npz(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(arrays["u"].shape, vec![3, 4]);
        assert_eq!(arrays["u"].data, bytes);
        assert_eq!(arrays["f"].descr, "<f4");
        assert_eq!(
            arrays["f"].data,
            [1.5f32.to_le_bytes(), (-2.0f32).to_le_bytes()].concat()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
