//! SubTree remapping and blackboard isolation.

mod common;

use common::{registry, start};
use tuck_api::Value;
use tuck_runtime::Outcome;

#[test]
fn a_subtree_sees_only_its_own_keys_and_the_remapped_ones() {
    let reg = registry();
    let text = r#"(
        main: "main",
        blackboard: { "input": 41, "secret": "main only" },
        trees: {
            "main": Sequence([
                SubTree(id: "child", remap: { "x": "{input}", "y": "{result}", "n": 7 }),
                SubTree(id: "child", remap: { "x": "{result}", "y": "{again}", "n": 8 }),
            ]),
            "child": Sequence([
                Echo(input: "{x}", output: "{y}"),
                Echo(input: "{n}", output: "{local}"),
                // The last child never runs: it only makes `secret` a key of the child's scope, so the tree
                // loads and the read below finds the child's own (empty) entry, not the caller's.
                Fallback([Echo(input: "{secret}", output: "{leak}"), SetValue(value: "isolated", output: "{leak}"), SetValue(value: "own", output: "{secret}")]),
            ]),
        },
    )"#;
    // Without a writer in its own scope, the child's read of the caller's key is refused when it loads.
    let unwritten = text.replace(r#", SetValue(value: "own", output: "{secret}")"#, "");
    let path = common::tree_file("subtree_unwritten", &unwritten);
    let e = tuck_runtime::tree::read_header(&path)
        .and_then(|raw| tuck_runtime::tree::validate(&raw, &reg))
        .unwrap_err();
    assert!(
        e.message.contains("`{secret}` is read here but no node"),
        "{e}"
    );
    let mut run = start(&reg, "subtree", text);
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    let bb = run.exec.blackboard();
    assert_eq!(
        bb.by_name("result"),
        Some(&Value::Int(41)),
        "y → result in the caller"
    );
    assert_eq!(
        bb.by_name("again"),
        Some(&Value::Int(41)),
        "the second instance read the first one's output"
    );
    assert_eq!(
        bb.by_name("local"),
        None,
        "a subtree's own keys stay in its scope"
    );
    assert_eq!(
        bb.by_name("child#1/local"),
        Some(&Value::Int(7)),
        "literal remap"
    );
    assert_eq!(
        bb.by_name("child#2/local"),
        Some(&Value::Int(8)),
        "each instance has its own scope"
    );
    assert_eq!(
        bb.by_name("child#1/leak"),
        Some(&Value::Text("isolated".into())),
        "the caller's keys are invisible"
    );
    assert!(
        run.exec.faults().iter().any(|f| f
            .message
            .contains("input `input` (key `{child#1/secret}`) has no value yet")),
        "{:?}",
        run.exec.faults()
    );
}

#[test]
fn writing_to_a_key_remapped_to_a_literal_is_refused_at_load() {
    let reg = registry();
    let text = r#"(
        main: "main",
        trees: {
            "main": SubTree(id: "child", remap: { "out": 3 }),
            "child": SetValue(value: 1, output: "{out}"),
        },
    )"#;
    let path = common::tree_file("remap_literal_output", text);
    let raw = tuck_runtime::tree::read_header(&path).unwrap();
    let spec = tuck_runtime::tree::validate(&raw, &reg).unwrap();
    let err = tuck_runtime::Executor::new(&spec, &reg, Default::default())
        .err()
        .unwrap();
    assert_eq!((err.pos.line, err.pos.col), (5, 22));
    assert!(
        err.message.contains("remaps to a literal"),
        "{}",
        err.message
    );
}

/// `autoremap: true` binds every key the subtree uses to the caller's key of the same name (BT.CPP's
/// `_autoremap`), through nested autoremapped subtrees too; a `_`-prefixed key stays the subtree's own, and
/// an explicit remap entry wins.
#[test]
fn an_autoremapped_subtree_shares_the_callers_keys_but_its_private_ones() {
    let reg = registry();
    let text = r#"(
        main: "main",
        blackboard: { "x": 5, "n": 2 },
        trees: {
            "main": Sequence([
                SubTree(id: "outer", autoremap: true),
                SubTree(id: "child", autoremap: true, remap: { "y": "{renamed}" }),
            ]),
            "outer": SubTree(id: "child", autoremap: true),
            "child": Sequence([
                Echo(input: "{x}", output: "{y}"),
                Echo(input: "{n}", output: "{_scratch}"),
            ]),
        },
    )"#;
    let mut run = start(&reg, "autoremap", text);
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    let bb = run.exec.blackboard();
    assert_eq!(
        bb.by_name("y"),
        Some(&Value::Int(5)),
        "through outer to the caller"
    );
    assert_eq!(
        bb.by_name("renamed"),
        Some(&Value::Int(5)),
        "the explicit remap wins"
    );
    assert_eq!(
        bb.by_name("_scratch"),
        None,
        "a private key stays in the subtree"
    );
    // Not a bool: an error at its place.
    let bad = text.replace(
        "SubTree(id: \"outer\", autoremap: true)",
        "SubTree(id: \"outer\", autoremap: 1)",
    );
    let path = common::tree_file("autoremap_bad", &bad);
    let e = tuck_runtime::tree::read_header(&path)
        .and_then(|raw| tuck_runtime::tree::validate(&raw, &reg))
        .unwrap_err();
    assert!(
        e.message
            .contains("autoremap expects true or false, found an integer"),
        "{e}"
    );
}
