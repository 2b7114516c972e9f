//! The `#[repr(C)]` header a dynamic plugin exports, which the host reads before any Rust-ABI call: magic,
//! API version, the compiler and crate versions it was built with.

/// First bytes of every tuck plugin header.
pub const PLUGIN_MAGIC: [u8; 8] = *b"TUCKPLG\0";
/// Bumped on every change to the Rust types that cross the plugin boundary.
pub const API_VERSION: u32 = 7;
/// The compiler that built this copy of tuck-api (host and plugin must agree: Rust has no stable ABI).
pub const RUSTC_VERSION: &str = env!("TUCK_RUSTC_VERSION");
/// This crate's version.
pub const CRATE_VERSION: &str = env!("CARGO_PKG_VERSION");
/// Name of the exported header symbol.
pub const HEADER_SYMBOL: &[u8] = b"TUCK_PLUGIN_HEADER\0";
/// Name of the exported entry function, `fn(&mut Registrar) -> Result<(), RegisterError>`.
pub const REGISTER_SYMBOL: &[u8] = b"tuck_plugin_register\0";

pub(crate) const RUSTC_FIELD: usize = 96;
pub(crate) const CRATE_FIELD: usize = 32;

/// The C-layout header of a dynamic plugin. Its layout never changes, so any version of tuck can read any
/// plugin's header and say which field differs.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct PluginHeader {
    pub magic: [u8; 8],
    pub api_version: u32,
    /// NUL-padded `rustc --version` line.
    pub rustc_version: [u8; RUSTC_FIELD],
    /// NUL-padded tuck-api crate version.
    pub crate_version: [u8; CRATE_FIELD],
}

pub(crate) const fn padded<const N: usize>(text: &str) -> [u8; N] {
    let bytes = text.as_bytes();
    let mut out = [0u8; N];
    let mut i = 0;
    // Keep one NUL at the end so the field always reads back as a terminated string.
    while i < bytes.len() && i < N - 1 {
        out[i] = bytes[i];
        i += 1;
    }
    out
}

pub(crate) fn unpadded(field: &[u8]) -> String {
    let end = field.iter().position(|&b| b == 0).unwrap_or(field.len());
    String::from_utf8_lossy(&field[..end]).into_owned()
}

impl PluginHeader {
    /// The header of code compiled against this copy of tuck-api.
    pub const fn current() -> Self {
        PluginHeader {
            magic: PLUGIN_MAGIC,
            api_version: API_VERSION,
            rustc_version: padded(RUSTC_VERSION),
            crate_version: padded(CRATE_VERSION),
        }
    }

    pub fn rustc(&self) -> String {
        unpadded(&self.rustc_version)
    }

    pub fn crate_version(&self) -> String {
        unpadded(&self.crate_version)
    }

    /// Compares a plugin's header with the host's; the error names the first field that differs.
    pub fn check_compatible(&self, host: &PluginHeader) -> Result<(), String> {
        if self.magic != host.magic {
            return Err("not a tuck plugin (wrong magic in TUCK_PLUGIN_HEADER)".into());
        }
        if self.api_version != host.api_version {
            return Err(format!(
                "api_version mismatch: plugin has {}, host has {}",
                self.api_version, host.api_version
            ));
        }
        if self.rustc_version != host.rustc_version {
            return Err(format!(
                "rustc_version mismatch: plugin built with `{}`, host with `{}`; rebuild the plugin with the host's compiler",
                self.rustc(),
                host.rustc()
            ));
        }
        if self.crate_version != host.crate_version {
            return Err(format!(
                "tuck-api version mismatch: plugin built against {}, host uses {}",
                self.crate_version(),
                host.crate_version()
            ));
        }
        Ok(())
    }
}
