//! A tree file's text, read safely: a regular file (a device or pipe could block the read forever or never
//! end), capped in size, and UTF-8 with a bad byte reported where it starts.

use super::syntax::Pos;
use std::path::Path;

/// Tree files are written by hand: one this large is a mistake, and the cap keeps a wrong path from being
/// read until memory runs out.
pub const MAX_TREE_BYTES: u64 = 4 << 20;

/// The text of a tree file: a regular file of at most [`MAX_TREE_BYTES`], in UTF-8. A device or pipe could
/// block the read forever or never end; invalid UTF-8 is reported where it starts.
pub(super) fn read_tree_text(path: &Path) -> Result<String, (Pos, String)> {
    use std::io::Read as _;
    let nowhere = |m: String| (Pos::default(), m);
    let meta = std::fs::metadata(path).map_err(|e| nowhere(e.to_string()))?;
    if !meta.is_file() {
        return Err(nowhere("not a regular file".into()));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_TREE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| nowhere(e.to_string()))?;
    if bytes.len() as u64 > MAX_TREE_BYTES {
        return Err(nowhere(format!(
            "larger than {} MiB; a tree file is text written by hand",
            MAX_TREE_BYTES >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        // Valid up to here, so this prefix decodes.
        let before = std::str::from_utf8(valid).unwrap_or_default();
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        let pos = Pos {
            line: line as u32,
            col: col as u32,
            file: None,
        };
        (
            pos,
            format!(
                "invalid UTF-8 (byte 0x{:02x}); tree files are UTF-8 text",
                e.as_bytes()[valid.len()]
            ),
        )
    })
}
