//! Writes NumPy `.npz` files (a zip of `.npy` arrays, stored uncompressed) so datasets and physics checks are
//! read with `numpy.load` and nothing else.

use std::io::Write;
use std::path::Path;

/// An array to store: a name (without `.npy`), a shape, and little-endian data of one dtype.
pub struct Array<'a> {
    pub name: &'a str,
    pub shape: Vec<usize>,
    pub data: Data<'a>,
}

pub enum Data<'a> {
    F32(&'a [f32]),
    F64(&'a [f64]),
    U8(&'a [u8]),
    I32(&'a [i32]),
}

impl Data<'_> {
    fn descr(&self) -> &'static str {
        match self {
            Data::F32(_) => "<f4",
            Data::F64(_) => "<f8",
            Data::U8(_) => "|u1",
            Data::I32(_) => "<i4",
        }
    }

    fn len(&self) -> usize {
        match self {
            Data::F32(d) => d.len(),
            Data::F64(d) => d.len(),
            Data::U8(d) => d.len(),
            Data::I32(d) => d.len(),
        }
    }

    fn bytes(&self) -> Vec<u8> {
        match self {
            Data::F32(d) => d.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Data::F64(d) => d.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Data::U8(d) => d.to_vec(),
            Data::I32(d) => d.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }
}

/// The `.npy` (format 1.0) encoding of one array.
pub fn npy(array: &Array) -> Result<Vec<u8>, String> {
    let count: usize = array.shape.iter().product();
    if count != array.data.len() {
        return Err(format!(
            "array `{}`: shape {:?} needs {count} values, got {}",
            array.name,
            array.shape,
            array.data.len()
        ));
    }
    let shape = match array.shape.len() {
        1 => format!("({},)", array.shape[0]),
        _ => format!(
            "({})",
            array
                .shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
        array.data.descr()
    );
    // Magic (6) + version (2) + header length (2) + header, padded with spaces to 64 bytes, ending in \n.
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + array.data.len() * 8);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(&array.data.bytes());
    Ok(out)
}

/// Writes `arrays` to `path` as an uncompressed zip (written to a temporary name, then renamed, so a killed
/// writer never leaves a truncated file under the final name).
pub fn write(path: &Path, arrays: &[Array]) -> std::io::Result<()> {
    let mut zip = Vec::new();
    let mut central = Vec::new();
    for array in arrays {
        let data = npy(array).map_err(std::io::Error::other)?;
        let name = format!("{}.npy", array.name);
        let crc = crc32fast::hash(&data);
        let offset = zip.len() as u32;
        let size = u32::try_from(data.len())
            .map_err(|_| std::io::Error::other("array larger than 4 GiB"))?;
        let local = |out: &mut Vec<u8>, signature: u32, central: bool| {
            out.extend_from_slice(&signature.to_le_bytes());
            if central {
                out.extend_from_slice(&20u16.to_le_bytes()); // made by
            }
            out.extend_from_slice(&20u16.to_le_bytes()); // version needed
            out.extend_from_slice(&0u16.to_le_bytes()); // flags
            out.extend_from_slice(&0u16.to_le_bytes()); // method: stored
            out.extend_from_slice(&0u16.to_le_bytes()); // time
            out.extend_from_slice(&0x21u16.to_le_bytes()); // date: 1980-01-01
            out.extend_from_slice(&crc.to_le_bytes());
            out.extend_from_slice(&size.to_le_bytes());
            out.extend_from_slice(&size.to_le_bytes());
            out.extend_from_slice(&(name.len() as u16).to_le_bytes());
            out.extend_from_slice(&0u16.to_le_bytes()); // extra length
            if central {
                out.extend_from_slice(&0u16.to_le_bytes()); // comment length
                out.extend_from_slice(&0u16.to_le_bytes()); // disk
                out.extend_from_slice(&0u16.to_le_bytes()); // internal attributes
                out.extend_from_slice(&0u32.to_le_bytes()); // external attributes
                out.extend_from_slice(&offset.to_le_bytes());
            }
            out.extend_from_slice(name.as_bytes());
        };
        local(&mut zip, 0x0403_4b50, false);
        zip.extend_from_slice(&data);
        local(&mut central, 0x0201_4b50, true);
    }
    let central_offset = zip.len() as u32;
    zip.extend_from_slice(&central);
    zip.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    zip.extend_from_slice(&[0, 0, 0, 0]); // disk numbers
    zip.extend_from_slice(&(arrays.len() as u16).to_le_bytes());
    zip.extend_from_slice(&(arrays.len() as u16).to_le_bytes());
    zip.extend_from_slice(&(central.len() as u32).to_le_bytes());
    zip.extend_from_slice(&central_offset.to_le_bytes());
    zip.extend_from_slice(&0u16.to_le_bytes());
    let tmp = path.with_extension("npz.partial");
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&zip)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_header_is_padded_to_64_bytes() {
        let data = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0];
        let bytes = npy(&Array {
            name: "x",
            shape: vec![2, 3],
            data: Data::F32(&data),
        })
        .unwrap();
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
        assert!(
            header.contains("'shape': (2, 3)")
                && header.contains("'<f4'")
                && header.ends_with('\n')
        );
        assert_eq!(
            &bytes[10 + header_len..10 + header_len + 4],
            &1.0f32.to_le_bytes()
        );
        assert!(npy(&Array {
            name: "bad",
            shape: vec![4],
            data: Data::F32(&data)
        })
        .is_err());
    }

    #[test]
    fn npz_has_local_headers_a_central_directory_and_valid_crcs() {
        let dir = std::env::temp_dir().join(format!("tuck-npz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.npz");
        let a = [7u8, 8, 9];
        let b = [1.5f64];
        write(
            &path,
            &[
                Array {
                    name: "a",
                    shape: vec![3],
                    data: Data::U8(&a),
                },
                Array {
                    name: "b",
                    shape: vec![1],
                    data: Data::F64(&b),
                },
            ],
        )
        .unwrap();
        let zip = std::fs::read(&path).unwrap();
        assert_eq!(&zip[..4], &0x0403_4b50u32.to_le_bytes());
        let eocd = zip.len() - 22;
        assert_eq!(&zip[eocd..eocd + 4], &0x0605_4b50u32.to_le_bytes());
        assert_eq!(u16::from_le_bytes([zip[eocd + 10], zip[eocd + 11]]), 2);
        // First entry: the CRC in its header matches its data.
        let name_len = u16::from_le_bytes([zip[26], zip[27]]) as usize;
        let size = u32::from_le_bytes(zip[18..22].try_into().unwrap()) as usize;
        let crc = u32::from_le_bytes(zip[14..18].try_into().unwrap());
        let data = &zip[30 + name_len..30 + name_len + size];
        assert_eq!(crc32fast::hash(data), crc);
        assert_eq!(&data[..6], b"\x93NUMPY");
        assert!(!path.with_extension("npz.partial").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
