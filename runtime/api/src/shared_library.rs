//! A shared library is checked before it is opened: `dlopen` maps its loadable segments, and a truncated
//! file maps pages past its end, so the first touch of one kills the process with SIGBUS instead of giving
//! an error. Plugins and the ONNX Runtime library both go through here.

use object::elf::{FileHeader32, FileHeader64, PT_LOAD};
use object::read::elf::{FileHeader, ProgramHeader};
use object::{Endianness, FileKind};

/// `Ok` when `data` is an ELF file whose program headers and loadable segments all lie inside it; the error
/// says what is wrong (the caller names the file).
pub fn check_elf(data: &[u8]) -> Result<(), String> {
    match FileKind::parse(data) {
        Ok(FileKind::Elf64) => check::<FileHeader64<Endianness>>(data),
        Ok(FileKind::Elf32) => check::<FileHeader32<Endianness>>(data),
        Ok(other) => Err(format!("not an ELF shared library (a {other:?} file)")),
        Err(_) => Err("not a shared library (no ELF header)".into()),
    }
}

fn check<H: FileHeader<Endian = Endianness>>(data: &[u8]) -> Result<(), String> {
    let damaged = |what: &str| {
        format!(
            "{what} lies past the end of the file ({} bytes): the file is truncated or damaged",
            data.len()
        )
    };
    let header = H::parse(data).map_err(|_| damaged("the ELF header"))?;
    let endian = header
        .endian()
        .map_err(|e| format!("bad ELF header: {e}"))?;
    let segments = header
        .program_headers(endian, data)
        .map_err(|_| damaged("the program header table"))?;
    if !segments.iter().any(|s| s.p_type(endian) == PT_LOAD) {
        return Err("no loadable segment: not a shared library".into());
    }
    for (i, segment) in segments.iter().enumerate() {
        if segment.p_type(endian) != PT_LOAD {
            continue;
        }
        if segment.data(endian, data).is_err() {
            let start: u64 = segment.p_offset(endian).into();
            let size: u64 = segment.p_filesz(endian).into();
            return Err(damaged(&format!(
                "loadable segment {i} (bytes {start}..{})",
                start.saturating_add(size)
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// This test binary itself is a well-formed ELF file.
    fn own_binary() -> Vec<u8> {
        std::fs::read(std::env::current_exe().unwrap()).unwrap()
    }

    #[test]
    fn a_whole_library_passes() {
        assert_eq!(check_elf(&own_binary()), Ok(()));
    }

    /// One past the last byte any loadable segment of this (64-bit) binary reads from the file.
    fn loadable_end(bytes: &[u8]) -> usize {
        let header = FileHeader64::<Endianness>::parse(bytes).unwrap();
        let endian = header.endian().unwrap();
        header
            .program_headers(endian, bytes)
            .unwrap()
            .iter()
            .filter(|s| s.p_type(endian) == PT_LOAD)
            .map(|s| (s.p_offset(endian) + s.p_filesz(endian)) as usize)
            .max()
            .unwrap()
    }

    #[test]
    fn a_truncated_one_names_the_segment_past_the_end() {
        let bytes = own_binary();
        // Debug sections after the segments may go without harm; one byte of a segment may not.
        let end = loadable_end(&bytes);
        assert_eq!(check_elf(&bytes[..end]), Ok(()));
        let e = check_elf(&bytes[..end - 1]).unwrap_err();
        assert!(
            e.contains("loadable segment") && e.contains("truncated"),
            "{e}"
        );
        let e = check_elf(&bytes[..40]).unwrap_err();
        assert!(e.contains("truncated"), "{e}");
    }

    #[test]
    fn other_files_are_not_libraries() {
        assert!(check_elf(b"(main: \"t\")")
            .unwrap_err()
            .contains("no ELF header"));
        assert!(check_elf(&[]).is_err());
    }
}
