//! `include`: tree files that use other files' trees, and errors that name the file that holds the problem.

mod common;

use common::{registry, start, tree_file};
use std::path::{Path, PathBuf};
use tuck_api::Value;
use tuck_runtime::error::LoadError;
use tuck_runtime::tree::{self, ErrorPolicy, TreeFile};
use tuck_runtime::Outcome;

/// A fresh, empty folder for one test, with `files` (relative path, text) written into it.
fn folder(test: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("includes")
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    for (rel, text) in files {
        let path = dir.join(rel);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, text).unwrap();
    }
    dir
}

fn load(path: &Path) -> Result<TreeFile, LoadError> {
    tree::read_header(path).and_then(|raw| tree::validate(&raw, &registry()))
}

/// The error of loading `path`, checked to be shown as `file:line:col: message` for `file`.
fn error_in(path: &Path, file: &Path) -> (u32, u32, String) {
    let e = load(path).expect_err("the tree should be refused");
    assert_eq!(e.file, file, "{e}");
    let shown = e.to_string();
    let expected = format!("{}:{}:{}: ", file.display(), e.pos.line, e.pos.col);
    assert!(shown.starts_with(&expected), "{shown}");
    (e.pos.line, e.pos.col, e.message)
}

/// 1-based (line, column) of the first occurrence of `needle` in `text`.
fn pos_of(text: &str, needle: &str) -> (u32, u32) {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle:?} not in {text}"));
    let before = &text[..at];
    let line = before.matches('\n').count() as u32 + 1;
    let col = before.rsplit('\n').next().unwrap().chars().count() as u32 + 1;
    (line, col)
}

#[test]
fn included_trees_are_callable_transitively_and_an_included_main_is_ignored() {
    let top = r#"(
    main: "top",
    include: ["lib/mid.ron"],
    trees: { "top": Sequence([SubTree(id: "mid"), SubTree(id: "leaf")]) },
)"#;
    // `main` names a tree mid.ron does not have: it would only matter if mid.ron ran on its own.
    let mid = r#"(
    main: "not_here",
    include: ["../leaf.ron"],
    trees: { "mid": Sequence([SubTree(id: "leaf"), Wait]) },
)"#;
    let leaf = r#"( main: "leaf", trees: { "leaf": Wait } )"#;
    let dir = folder(
        "transitive",
        &[("top.ron", top), ("lib/mid.ron", mid), ("leaf.ron", leaf)],
    );
    let spec = load(&dir.join("top.ron")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(spec.main, "top");
    let names: Vec<&str> = spec.trees.keys().map(String::as_str).collect();
    assert_eq!(names, ["leaf", "mid", "top"]);
    // The included file still loads on its own, where its `main` counts.
    let (_, _, m) = error_in(&dir.join("lib/mid.ron"), &dir.join("lib/mid.ron"));
    assert!(m.contains("main tree \"not_here\" is not defined"), "{m}");
}

#[test]
fn a_file_included_along_two_paths_is_read_once() {
    let top = r#"( main: "t", include: ["a.ron", "b.ron"], trees: { "t": Sequence([SubTree("a"), SubTree("b")]) } )"#;
    let a = r#"( include: ["common.ron"], trees: { "a": SubTree("c") } )"#;
    let b = r#"( include: ["common.ron"], trees: { "b": SubTree("c") } )"#;
    let common = r#"( trees: { "c": Wait }, blackboard: { "k": 1 } )"#;
    let dir = folder(
        "diamond",
        &[
            ("top.ron", top),
            ("a.ron", a),
            ("b.ron", b),
            ("common.ron", common),
        ],
    );
    let spec = load(&dir.join("top.ron")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(spec.trees.len(), 4);
    assert_eq!(spec.blackboard.get("k"), Some(&Value::Int(1)));
}

#[test]
fn an_included_tree_runs_with_the_including_files_blackboard() {
    // `start` writes its tree into the shared trees folder; the library goes beside it.
    tree_file(
        "include_run_lib",
        r#"(
    main: "copy",
    trees: { "copy": Echo(input: "{from}", output: "{to}") },
    blackboard: { "seed": 1, "kept": "lib", "from": 0 },
    on_error: "abort_tree",
)"#,
    );
    let reg = registry();
    let mut run = start(
        &reg,
        "include_run",
        r#"(
    main: "t",
    include: ["include_run_lib.ron"],
    blackboard: { "seed": 41 },
    trees: { "t": SubTree(id: "copy", remap: { "from": "{seed}", "to": "{out}" }) },
)"#,
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    let bb = run.exec.blackboard();
    assert_eq!(
        bb.by_name("out"),
        Some(&Value::Int(41)),
        "the including file's value wins"
    );
    assert_eq!(
        bb.by_name("kept"),
        Some(&Value::Text("lib".into())),
        "an included initial value the includer leaves alone"
    );
    let path = tree_file(
        "include_policy",
        r#"( main: "copy", include: ["include_run_lib.ron"], trees: {} )"#,
    );
    let spec = load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        spec.on_error,
        ErrorPolicy::FailNode,
        "only the including file's on_error applies"
    );
}

#[test]
fn plugins_of_included_files_resolve_against_their_folder_once_each() {
    let top =
        r#"( main: "t", plugins: ["lib/libp.so"], include: ["lib/x.ron"], trees: { "t": Wait } )"#;
    let x = r#"( plugins: ["libp.so", "more/libq.so"], trees: { "x": Wait } )"#;
    let dir = folder(
        "plugins",
        &[
            ("top.ron", top),
            ("lib/x.ron", x),
            ("lib/libp.so", ""),
            ("lib/more/libq.so", ""),
        ],
    );
    let raw = tree::read_header(&dir.join("top.ron")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        raw.plugins,
        [dir.join("lib/libp.so"), dir.join("lib/more/libq.so")]
    );
}

#[test]
fn an_error_inside_an_included_file_names_that_file() {
    let top =
        "(\n  main: \"t\",\n  include: [\"lib.ron\"],\n  trees: { \"t\": SubTree(\"s\") },\n)\n";
    let syntax = "(\n  trees: {\n    \"s\": Sequence([Wait Wait]),\n  },\n)\n";
    let dir = folder("syntax", &[("top.ron", top), ("lib.ron", syntax)]);
    let (l, c, m) = error_in(&dir.join("top.ron"), &dir.join("lib.ron"));
    assert_eq!((l, c), pos_of(syntax, "Wait]"));
    assert!(m.contains("expected `,` or `]`"), "{m}");

    let unknown = "(\n  trees: {\n    \"s\": Sequence([Wait, Wiat]),\n  },\n)\n";
    let dir = folder("unknown_node", &[("top.ron", top), ("lib.ron", unknown)]);
    let (l, c, m) = error_in(&dir.join("top.ron"), &dir.join("lib.ron"));
    assert_eq!((l, c), pos_of(unknown, "Wiat"));
    assert!(m.contains("did you mean `Wait`"), "{m}");

    let field = "(\n  trees: { \"s\": Wait },\n  on_error: \"explode\",\n)\n";
    let dir = folder("bad_field", &[("top.ron", top), ("lib.ron", field)]);
    let (l, c, _) = error_in(&dir.join("top.ron"), &dir.join("lib.ron"));
    assert_eq!((l, c), pos_of(field, "\"explode\""));
}

#[test]
fn an_included_file_sees_its_own_includes_not_its_includer() {
    let top = "(\n  main: \"t\",\n  include: [\"lib.ron\"],\n  trees: { \"t\": SubTree(\"s\"), \"only_top\": Wait },\n)\n";
    let lib = "(\n  trees: { \"s\": SubTree(\"only_top\") },\n)\n";
    let dir = folder("scope", &[("top.ron", top), ("lib.ron", lib)]);
    let (l, c, m) = error_in(&dir.join("top.ron"), &dir.join("lib.ron"));
    assert_eq!((l, c), pos_of(lib, "\"only_top\""));
    assert!(
        m.contains("unknown subtree \"only_top\"; trees in this file: s"),
        "{m}"
    );
    let top =
        "(\n  main: \"t\",\n  include: [\"lib.ron\"],\n  trees: { \"t\": SubTree(\"nope\") },\n)\n";
    let lib = "( trees: { \"s\": Wait } )";
    let dir = folder("scope_listing", &[("top.ron", top), ("lib.ron", lib)]);
    let (_, _, m) = error_in(&dir.join("top.ron"), &dir.join("top.ron"));
    assert!(
        m.contains("unknown subtree \"nope\"; trees in this file and its includes: s, t"),
        "{m}"
    );
}

#[test]
fn a_tree_defined_in_two_files_names_both() {
    let top = "(\n  main: \"t\",\n  include: [\"lib.ron\"],\n  trees: {\n    \"t\": Wait,\n    \"s\": Wait,\n  },\n)\n";
    let lib = "(\n  trees: { \"s\": Wait },\n)\n";
    let dir = folder("duplicate", &[("top.ron", top), ("lib.ron", lib)]);
    let (l, c, m) = error_in(&dir.join("top.ron"), &dir.join("top.ron"));
    assert_eq!((l, c), pos_of(top, "\"s\""));
    let (ll, lc) = pos_of(lib, "\"s\"");
    let there = format!("{}:{ll}:{lc}", dir.join("lib.ron").display());
    assert!(
        m.contains(&format!("tree \"s\" is defined twice: here and at {there}")),
        "{m}"
    );

    // Two included files: reported in the second, naming the first.
    let top = "( main: \"t\", include: [\"a.ron\", \"b.ron\"], trees: { \"t\": Wait } )";
    let a = "( trees: { \"s\": Wait } )";
    let b = "(\n  trees: { \"s\": Wait } )";
    let dir = folder(
        "duplicate_siblings",
        &[("top.ron", top), ("a.ron", a), ("b.ron", b)],
    );
    let (l, c, m) = error_in(&dir.join("top.ron"), &dir.join("b.ron"));
    assert_eq!((l, c), pos_of(b, "\"s\""));
    assert!(
        m.contains(&format!("at {}:1:12", dir.join("a.ron").display())),
        "{m}"
    );
}

#[test]
fn an_include_cycle_is_refused_at_the_entry_that_closes_it() {
    let a = "(\n  main: \"t\",\n  include: [\"b.ron\"],\n  trees: { \"t\": Wait },\n)\n";
    let b = "(\n  include: [\"sub/../a.ron\"],\n  trees: { \"s\": Wait },\n)\n";
    let dir = folder("cycle", &[("a.ron", a), ("b.ron", b), ("sub/.keep", "")]);
    let (l, c, m) = error_in(&dir.join("a.ron"), &dir.join("b.ron"));
    assert_eq!((l, c), pos_of(b, "\"sub/../a.ron\""));
    let expected = format!(
        "include cycle: {} → {} → {}",
        dir.join("a.ron").display(),
        dir.join("b.ron").display(),
        dir.join("sub/../a.ron").display()
    );
    assert_eq!(m, expected);

    let own = "(\n  main: \"t\",\n  include: [\"self.ron\"],\n  trees: { \"t\": Wait },\n)\n";
    let dir = folder("self_include", &[("self.ron", own)]);
    let (l, c, m) = error_in(&dir.join("self.ron"), &dir.join("self.ron"));
    assert_eq!((l, c), pos_of(own, "\"self.ron\""));
    assert!(m.starts_with("include cycle: "), "{m}");
}

#[test]
fn a_missing_include_says_which_path_was_tried() {
    let top = "(\n  main: \"t\",\n  include: [\"lib/nope.ron\"],\n  trees: { \"t\": Wait },\n)\n";
    let dir = folder("missing", &[("top.ron", top)]);
    let (l, c, m) = error_in(&dir.join("top.ron"), &dir.join("top.ron"));
    assert_eq!((l, c), pos_of(top, "\"lib/nope.ron\""));
    let tried = dir.join("lib/nope.ron");
    assert!(
        m.starts_with(&format!(
            "cannot read included file \"lib/nope.ron\" (tried {}): ",
            tried.display()
        )),
        "{m}"
    );
    // A folder is not a tree file, and reading one must not hang or panic.
    let top = "( main: \"t\", include: [\"lib\"], trees: { \"t\": Wait } )";
    let dir = folder("folder", &[("top.ron", top), ("lib/x", "")]);
    let (_, _, m) = error_in(&dir.join("top.ron"), &dir.join("top.ron"));
    assert!(m.contains("cannot read included file \"lib\""), "{m}");
    let top = "( main: \"t\", include: \"lib.ron\", trees: { \"t\": Wait } )";
    let dir = folder("not_a_list", &[("top.ron", top)]);
    let (_, _, m) = error_in(&dir.join("top.ron"), &dir.join("top.ron"));
    assert!(
        m.contains("expected a list of tree files to include"),
        "{m}"
    );
}

#[test]
fn cross_file_checks_name_the_file_that_holds_the_node() {
    // The remap sits in the including file; the subtree it names is included.
    let top = "(\n  main: \"t\",\n  include: [\"lib.ron\"],\n  trees: {\n    \"t\": SubTree(id: \"s\", remap: {\"typo\": \"{x}\"}),\n  },\n)\n";
    let lib = "(\n  trees: { \"s\": Echo(input: 1, output: \"{y}\") },\n)\n";
    let dir = folder("remap", &[("top.ron", top), ("lib.ron", lib)]);
    let (l, c, m) = error_in(&dir.join("top.ron"), &dir.join("top.ron"));
    assert_eq!((l, c), pos_of(top, "SubTree"));
    assert!(
        m.contains("remap of `typo`: subtree \"s\" uses no such key"),
        "{m}"
    );

    // The same mistake inside the included file is reported there.
    let top = "( main: \"t\", include: [\"lib.ron\"], trees: { \"t\": SubTree(\"s\") } )";
    let lib = "(\n  trees: {\n    \"s\": SubTree(id: \"u\", remap: {\"typo\": 1}),\n    \"u\": Wait,\n  },\n)\n";
    let dir = folder("remap_inside", &[("top.ron", top), ("lib.ron", lib)]);
    let (l, c, _) = error_in(&dir.join("top.ron"), &dir.join("lib.ron"));
    assert_eq!((l, c), pos_of(lib, "SubTree"));

    // The reader is in the included file, the writer (an initial value) in the including one.
    let top = "(\n  main: \"t\",\n  include: [\"lib.ron\"],\n  trees: { \"t\": SubTree(id: \"s\", remap: {\"img\": \"{pic}\"}) },\n  blackboard: { \"pic\": 3 },\n)\n";
    let lib = "(\n  trees: {\n    \"s\": Takes(model: \"m\", rgb: \"{img}\"),\n  },\n)\n";
    let dir = folder("types", &[("top.ron", top), ("lib.ron", lib)]);
    let (l, c, m) = error_in(&dir.join("top.ron"), &dir.join("lib.ron"));
    assert_eq!((l, c), pos_of(lib, "Takes"));
    let (wl, wc) = pos_of(top, "\"pic\": 3");
    let writer = format!("{}:{wl}:{wc}", dir.join("top.ron").display());
    assert!(
        m.contains(&format!(
            "`{{img}}` is read as Rgb here but written as Int at {writer}"
        )),
        "{m}"
    );

    // A recursion wholly inside the included file.
    let lib = "(\n  trees: {\n    \"s\": Sequence([Wait, SubTree(\"s\")]),\n  },\n)\n";
    let dir = folder("recursion", &[("top.ron", top), ("lib.ron", lib)]);
    let (l, c, m) = error_in(&dir.join("top.ron"), &dir.join("lib.ron"));
    assert_eq!((l, c), pos_of(lib, "SubTree(\"s\")"));
    assert!(m.contains("recursive subtree: s → s"), "{m}");
}

#[test]
fn two_included_files_disagreeing_on_an_initial_value_is_an_error_unless_the_includer_decides() {
    let a = "( trees: { \"a\": Wait }, blackboard: { \"k\": 1 } )";
    let b = "(\n  trees: { \"b\": Wait },\n  blackboard: { \"k\": 2 },\n)";
    let top = "( main: \"a\", include: [\"a.ron\", \"b.ron\"], trees: {} )";
    let dir = folder(
        "blackboard_clash",
        &[("top.ron", top), ("a.ron", a), ("b.ron", b)],
    );
    let (l, c, m) = error_in(&dir.join("top.ron"), &dir.join("b.ron"));
    assert_eq!((l, c), pos_of(b, "\"k\""));
    assert!(
        m.contains("blackboard key `k` gets two initial values from included files"),
        "{m}"
    );
    let top =
        "( main: \"a\", include: [\"a.ron\", \"b.ron\"], trees: {}, blackboard: { \"k\": 3 } )";
    let dir = folder(
        "blackboard_decided",
        &[("top.ron", top), ("a.ron", a), ("b.ron", b)],
    );
    let spec = load(&dir.join("top.ron")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(spec.blackboard.get("k"), Some(&Value::Int(3)));
}

#[test]
fn recover_uses_the_resolve_and_perceive_trees_of_resolve_ron() {
    let trees = Path::new(env!("CARGO_MANIFEST_DIR")).join("../trees");
    let recover = std::fs::read_to_string(trees.join("recover.ron")).unwrap();
    assert!(recover.contains("include: [\"resolve.ron\"]"));
    let raw = tree::read_header(&trees.join("recover.ron")).unwrap_or_else(|e| panic!("{e}"));
    let mut names = raw.tree_names();
    names.sort();
    assert_eq!(
        names,
        ["guard_face", "judge_done", "perceive", "recover", "resolve"]
    );
}

#[test]
fn a_load_error_shows_the_file_its_position_is_in() {
    // The executor reports a node's problems with the main file's path; a node from an included file must
    // still be shown in its own file.
    let lib = Path::new("dir/lib.ron");
    let e = LoadError {
        file: PathBuf::from("dir/top.ron"),
        pos: tree::syntax::Pos {
            line: 3,
            col: 4,
            file: Some(tree::syntax::intern(lib)),
        },
        message: "cannot build X".into(),
    };
    assert_eq!(e.to_string(), "dir/lib.ron:3:4: cannot build X");
    let e = LoadError {
        pos: tree::syntax::Pos::default(),
        ..e
    };
    assert_eq!(e.to_string(), "dir/top.ron:0:0: cannot build X");
}
