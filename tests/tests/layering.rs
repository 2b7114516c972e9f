//! The crates keep shared/DESIGN.md's layering, read from `cargo metadata` (normal dependencies; a test may
//! reach across): tuck-api depends on no tuck crate; tuck-runtime only on tuck-api, and on no zenoh; a
//! plugin never on a backend, a backend never on a plugin; only the applications (tuck-cli, the twin,
//! the studies, the scenario tests) join the two sides.

use serde_json::Value;
use std::collections::BTreeMap;
use std::process::Command;

/// Package name → (folder relative to the workspace, its normal dependencies).
fn packages() -> BTreeMap<String, (String, Vec<String>)> {
    let out = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).unwrap();
    let root = meta["workspace_root"].as_str().unwrap().to_string();
    meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let dir = p["manifest_path"]
                .as_str()
                .unwrap()
                .trim_start_matches(&root)
                .trim_start_matches('/')
                .trim_end_matches("Cargo.toml")
                .trim_end_matches('/')
                .to_string();
            let deps = p["dependencies"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| d["kind"].is_null())
                .map(|d| d["name"].as_str().unwrap().to_string())
                .collect();
            (p["name"].as_str().unwrap().to_string(), (dir, deps))
        })
        .collect()
}

#[test]
fn the_crates_keep_the_layering() {
    let packages = packages();
    let ours = |deps: &[String]| -> Vec<String> {
        deps.iter()
            .filter(|d| packages.contains_key(*d))
            .cloned()
            .collect()
    };
    let (_, api) = &packages["tuck-api"];
    assert_eq!(ours(api), Vec::<String>::new(), "tuck-api");
    let (_, runtime) = &packages["tuck-runtime"];
    assert_eq!(ours(runtime), vec!["tuck-api".to_string()], "tuck-runtime");
    assert!(
        !runtime.iter().any(|d| d.starts_with("zenoh")),
        "tuck-runtime links zenoh: {runtime:?}"
    );
    let side = |name: &str| -> Option<&'static str> {
        let (dir, _) = &packages[name];
        if dir.starts_with("plugins/") && !dir.starts_with("plugins/examples/") {
            Some("plugin")
        } else if dir == "sim_backend" || dir == "hw_backend" {
            Some("backend")
        } else {
            None
        }
    };
    let mut crossings = Vec::new();
    for (name, (_, deps)) in &packages {
        let Some(from) = side(name) else { continue };
        for dep in ours(deps) {
            if side(&dep).is_some_and(|to| to != from) {
                crossings.push(format!("{name} ({from}) → {dep}"));
            }
        }
    }
    assert_eq!(crossings, Vec::<String>::new(), "plugin ↔ backend edges");
}
