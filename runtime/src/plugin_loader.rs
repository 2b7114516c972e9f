//! Loads dynamic plugins (cdylibs) with libloading. The C header is read and checked before any Rust-ABI
//! call; libraries are never unloaded, because the nodes and vtables they registered point into them.

use crate::error::PluginError;
use crate::registry::Registry;
use libloading::{Library, Symbol};
use std::path::Path;
use tuck_api::plugin::{RegisterFn, HEADER_SYMBOL, REGISTER_SYMBOL};
use tuck_api::{PluginHeader, Registrar};

/// Loads the plugin at `path` into `registry`. Loading the same file twice is a no-op.
pub fn load_plugin(registry: &mut Registry, path: &Path) -> Result<(), PluginError> {
    let open_error = |reason: String| PluginError::Open {
        path: path.to_path_buf(),
        reason,
    };
    let canonical = path.canonicalize().map_err(|e| open_error(e.to_string()))?;
    if registry.loaded.contains(&canonical) {
        return Ok(());
    }
    let bytes = std::fs::read(&canonical).map_err(|e| open_error(e.to_string()))?;
    if let Err(reason) = tuck_api::shared_library::check_elf(&bytes) {
        return Err(PluginError::NotAPlugin {
            path: path.to_path_buf(),
            reason: format!("{reason}; plugins are built as cdylib crates"),
        });
    }
    // SAFETY: loading a library runs its initialisers. A tuck plugin's are Rust statics with none; the file
    // is one the user named, which is the trust boundary any plugin system has.
    let library = unsafe { Library::new(&canonical) }.map_err(|e| open_error(e.to_string()))?;
    let result = register_from(registry, &library, path, &canonical.display().to_string());
    // Never unload: even a refused plugin may have run code whose destructors or statics live in it.
    std::mem::forget(library);
    result?;
    registry.loaded.push(canonical);
    Ok(())
}

fn register_from(
    registry: &mut Registry,
    library: &Library,
    path: &Path,
    origin: &str,
) -> Result<(), PluginError> {
    // SAFETY: the symbol, when present, is `TUCK_PLUGIN_HEADER: PluginHeader`, a `#[repr(C)]` static whose
    // layout never changes across tuck versions; we only copy it.
    let header: PluginHeader = unsafe {
        let symbol: Symbol<*const PluginHeader> = library.get(HEADER_SYMBOL).map_err(|_| PluginError::NotAPlugin {
            path: path.to_path_buf(),
            reason: "it exports no TUCK_PLUGIN_HEADER; a plugin's lib.rs ends with `tuck_api::declare_plugin!(register);`".into(),
        })?;
        **symbol
    };
    header
        .check_compatible(&PluginHeader::current())
        .map_err(|reason| PluginError::Incompatible {
            path: path.to_path_buf(),
            reason,
        })?;
    // SAFETY: the header matched: same magic, api version, compiler and tuck-api version, so the entry
    // function has exactly the `RegisterFn` signature and the types it touches have the host's layout.
    let register: RegisterFn = unsafe {
        *library
            .get::<RegisterFn>(REGISTER_SYMBOL)
            .map_err(|_| PluginError::NotAPlugin {
                path: path.to_path_buf(),
                reason: "it has a header but no tuck_plugin_register entry function".into(),
            })?
    };
    let mut registrar = Registrar::new(origin);
    register(&mut registrar).map_err(|e| PluginError::Register {
        origin: origin.to_string(),
        reason: e.to_string(),
    })?;
    registry.add(registrar)
}
