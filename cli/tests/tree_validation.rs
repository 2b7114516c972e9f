//! Every validation error names file:line:col and what was expected there.

mod common;

use common::{registry, tree_file};
use tuck_runtime::tree;

/// Validates `text` and returns `(line, col, message)` of its error.
fn error_of(name: &str, text: &str) -> (u32, u32, String) {
    let path = tree_file(name, text);
    let reg = registry();
    let result = tree::read_header(&path).and_then(|raw| tree::validate(&raw, &reg));
    let e = result.expect_err("the tree should be refused");
    let shown = e.to_string();
    assert!(
        shown.starts_with(&format!(
            "{}:{}:{}: ",
            path.display(),
            e.pos.line,
            e.pos.col
        )),
        "{shown}"
    );
    (e.pos.line, e.pos.col, e.message)
}

fn tree_with(body: &str) -> String {
    format!("(\n  main: \"t\",\n  trees: {{ \"t\": {body} }},\n)\n")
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
fn unknown_node_with_a_suggestion() {
    let text = tree_with("Sequence([Wiat(seconds: 1.0)])");
    let (l, c, m) = error_of("unknown_node", &text);
    assert_eq!((l, c), pos_of(&text, "Wiat"));
    assert!(
        m.contains("unknown node `Wiat`") && m.contains("did you mean `Wait`"),
        "{m}"
    );
}

#[test]
fn unknown_port_lists_what_the_node_takes() {
    let text = tree_with(r#"Takes(model: "m", rgb: "{img}", colour: 3)"#);
    let (l, c, m) = error_of("unknown_port", &text);
    assert_eq!((l, c), pos_of(&text, "colour"));
    assert!(
        m.contains("unknown port or parameter `colour`")
            && m.contains("input rgb")
            && m.contains("parameter rate"),
        "{m}"
    );
}

#[test]
fn missing_required_port() {
    let text = tree_with(r#"Takes(model: "m")"#);
    let (l, c, m) = error_of("missing_port", &text);
    assert_eq!((l, c), pos_of(&text, "Takes"));
    assert!(m.contains("missing required port `rgb`"), "{m}");
}

#[test]
fn missing_required_parameter() {
    let (_, _, m) = error_of("missing_param", &tree_with(r#"Takes(rgb: "{img}")"#));
    assert!(m.contains("missing required parameter `model`"), "{m}");
}

#[test]
fn wrong_literal_types() {
    let text = tree_with(r#"Takes(model: "m", rgb: "{img}", n: "three")"#);
    let (l, c, m) = error_of("wrong_literal", &text);
    assert_eq!((l, c), pos_of(&text, "\"three\""));
    assert!(m.contains("expected Int, found Text"), "{m}");

    let text = tree_with(r#"Takes(model: "m", rgb: 4)"#);
    let (l, c, m) = error_of("literal_image", &text);
    assert_eq!((l, c), pos_of(&text, "4)"));
    assert!(
        m.contains("takes Rgb, which only comes from the blackboard"),
        "{m}"
    );

    let (_, _, m) = error_of("param_type", &tree_with(r#"Takes(model: 7, rgb: "{img}")"#));
    assert!(
        m.contains("parameter `model` of Takes: expected Text, found Int"),
        "{m}"
    );

    let (_, _, m) = error_of(
        "param_range",
        &tree_with(r#"Takes(model: "m", rgb: "{img}", rate: 1.5)"#),
    );
    assert!(m.contains("outside the allowed range 0..=1"), "{m}");

    let (_, _, m) = error_of(
        "param_key",
        &tree_with(r#"Takes(model: "{m}", rgb: "{img}")"#),
    );
    assert!(m.contains("takes a literal, not a blackboard key"), "{m}");
}

#[test]
fn literal_on_an_output_port() {
    let text = tree_with(r#"Takes(model: "m", rgb: "{img}", out: 3)"#);
    let (l, c, m) = error_of("literal_output", &text);
    assert_eq!((l, c), pos_of(&text, "3)"));
    assert!(m.contains("a literal on output port `out`"), "{m}");
}

#[test]
fn empty_composite() {
    let text = tree_with("Fallback([Sequence([])])");
    let (l, c, m) = error_of("empty", &text);
    assert_eq!((l, c), pos_of(&text, "[])"));
    assert!(
        m.contains("empty composite: Sequence needs at least one child"),
        "{m}"
    );
}

#[test]
fn unknown_subtree() {
    let text = tree_with(r#"SubTree(id: "nope")"#);
    let (l, c, m) = error_of("unknown_subtree", &text);
    assert_eq!((l, c), pos_of(&text, "\"nope\""));
    assert!(
        m.contains("unknown subtree \"nope\"; trees in this file: t"),
        "{m}"
    );
}

#[test]
fn recursive_subtrees() {
    let text = "(\n  main: \"a\",\n  trees: {\n    \"a\": SubTree(\"b\"),\n    \"b\": Sequence([Wait, SubTree(\"a\")]),\n  },\n)\n";
    let (l, c, m) = error_of("recursive", text);
    assert!(m.contains("recursive subtree: a → b → a"), "{m}");
    assert_eq!((l, c), pos_of(text, "SubTree(\"a\")"));
}

#[test]
fn remap_of_a_key_the_subtree_does_not_use() {
    let text = "(\n  main: \"a\",\n  trees: {\n    \"a\": SubTree(id: \"b\", remap: {\"typo\": \"{x}\"}),\n    \"b\": Wait,\n  },\n)\n";
    let (l, c, m) = error_of("remap_typo", text);
    assert_eq!((l, c), (4, 10));
    assert!(m.contains("remap of `typo`"), "{m}");
}

#[test]
fn control_node_arguments() {
    let (_, _, m) = error_of("retry_zero", &tree_with("Retry(0, Wait)"));
    assert!(m.contains("`attempts` must be an integer in 1.."), "{m}");
    let (_, _, m) = error_of("timeout_neg", &tree_with("Timeout(-1, Wait)"));
    assert!(m.contains("positive number"), "{m}");
    let (_, _, m) = error_of(
        "parallel_k",
        &tree_with("Parallel(success: 3, children: [Wait, Wait])"),
    );
    assert!(
        m.contains("`success` must be an integer in 1..=2, or -2..=-1 counted from the end (-1: all), found 3"),
        "{m}"
    );
    let (_, _, m) = error_of(
        "parallel_neg",
        &tree_with("Parallel(failure: -3, children: [Wait, Wait])"),
    );
    assert!(m.contains("found -3"), "{m}");
    let (_, _, m) = error_of("retry_value", &tree_with("Retry(0, Wait)"));
    assert!(m.contains("found 0"), "{m}");
    let (_, _, m) = error_of("while_missing", &tree_with("While(condition: Wait)"));
    assert!(m.contains("While is missing `body`"), "{m}");
    let (_, _, m) = error_of("inverter_many", &tree_with("Inverter(Wait, Wait)"));
    assert!(m.contains("too many arguments for Inverter"), "{m}");
}

#[test]
fn top_level_problems() {
    let (l, c, m) = error_of(
        "main_missing",
        "(\n  main: \"x\",\n  trees: { \"t\": Wait },\n)",
    );
    assert_eq!((l, c), (2, 9));
    assert!(
        m.contains("main tree \"x\" is not defined; trees: t"),
        "{m}"
    );
    let (_, _, m) = error_of(
        "unknown_field",
        "(main: \"t\", trees: {\"t\": Wait}, plugin: [])",
    );
    assert!(m.contains("unknown field `plugin` of the tree file; expected main, trees, plugins, blackboard, on_error"), "{m}");
    let (_, _, m) = error_of(
        "policy",
        "(main: \"t\", trees: {\"t\": Wait}, on_error: \"explode\")",
    );
    assert!(
        m.contains("on_error is \"fail_node\" or \"abort_tree\""),
        "{m}"
    );
    let (_, _, m) = error_of(
        "bad_key",
        &tree_with(r#"SetValue(value: 1, output: "{not a key}")"#),
    );
    assert!(m.contains("bad blackboard key `not a key`"), "{m}");
}

#[test]
fn syntax_errors_have_positions() {
    let text = "(\n  main: \"t\",\n  trees: { \"t\": Sequence([Wait Wait]) },\n)";
    let (l, c, m) = error_of("syntax", text);
    assert_eq!((l, c), pos_of(text, "Wait]"));
    assert!(m.contains("expected `,` or `]`"), "{m}");
    let (l, _, m) = error_of("unterminated", "(\n  main: \"t");
    assert_eq!(l, 2);
    assert!(m.contains("unterminated string"), "{m}");
}

#[test]
fn a_missing_file_is_an_error_not_a_panic() {
    let reg = registry();
    let e = tree::load(std::path::Path::new("/nonexistent/tree.ron"), &mut { reg }).unwrap_err();
    assert!(e.to_string().contains("cannot read the tree file"), "{e}");
}

#[test]
fn every_shipped_tree_is_valid_ron_and_a_valid_tuck_tree() {
    let trees = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../trees");
    let mut checked = 0;
    for entry in std::fs::read_dir(&trees).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ron") {
            let text = std::fs::read_to_string(&path).unwrap();
            ron::from_str::<ron::Value>(&text)
                .unwrap_or_else(|e| panic!("{}: not RON: {e}", path.display()));
            let mut reg = registry();
            tree::load(&path, &mut reg).unwrap_or_else(|e| panic!("{e}"));
            checked += 1;
        }
    }
    assert!(checked >= 1);
}

#[test]
fn a_key_read_as_one_type_and_written_as_another_is_refused() {
    let text = "(\n  main: \"t\",\n  trees: {\n    \"t\": Sequence([SetValue(value: 1, output: \"{x}\"), SubTree(id: \"s\", remap: {\"img\": \"{pic}\"})]),\n    \"s\": Takes(model: \"m\", rgb: \"{img}\"),\n  },\n  blackboard: { \"pic\": 3 },\n)\n";
    let (l, c, m) = error_of("types", text);
    assert_eq!((l, c), pos_of(text, "Takes"));
    assert!(
        m.contains("`{img}` is read as Rgb here but written as Int at 7:17"),
        "{m}"
    );

    let text = tree_with(
        r#"Sequence([Echo(input: 1, output: "{a}"), Takes(model: "m", rgb: "{a}", out: "{k}"), Compare(a: "{k}", b: 1), Echo(input: 1, output: "{k}")])"#,
    );
    let path = tree_file("types_ok", &text);
    let reg = registry();
    tree::read_header(&path)
        .and_then(|raw| tree::validate(&raw, &reg))
        .expect("Int widens to Float; Any matches anything");
}

#[test]
fn a_required_input_that_nothing_writes_is_refused_and_an_optional_one_warned() {
    let text = tree_with(
        r#"Sequence([Echo(input: 1, output: "{grid}"), Echo(input: "{gird}", output: "{x}")])"#,
    );
    let (l, c, m) = error_of("unwritten", &text);
    assert_eq!((l, c), pos_of(&text, r#"Echo(input: "{gird}""#));
    assert!(
        m.contains(
            "`{gird}` is read here but no node, initial blackboard value or remap writes it"
        ),
        "{m}"
    );

    // Written by an initial value, by a node, or through a remap: fine.
    let text = "(\n  main: \"t\",\n  trees: {\n    \"t\": Sequence([SubTree(id: \"s\", remap: {\"v\": \"{w}\"}), Echo(input: \"{b}\", output: \"{c}\")]),\n    \"s\": Echo(input: \"{v}\", output: \"{o}\"),\n  },\n  blackboard: { \"w\": 3, \"b\": 1 },\n)\n";
    let path = tree_file("written", text);
    let t = tree::read_header(&path)
        .and_then(|raw| tree::validate(&raw, &registry()))
        .expect("every read key has a writer");
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);

    // An optional input nothing writes loads, with a warning at the reader.
    let text = tree_with(
        r#"Sequence([Echo(input: 1, output: "{img}"), Takes(model: "m", rgb: "{img}", n: "{count}")])"#,
    );
    let path = tree_file("unwritten_optional", &text);
    let t = tree::read_header(&path)
        .and_then(|raw| tree::validate(&raw, &registry()))
        .expect("an optional input may stay unset");
    let (l, c) = pos_of(&text, "Takes");
    assert_eq!(t.warnings.len(), 1, "{:?}", t.warnings);
    assert!(
        t.warnings[0].starts_with(&format!(
            "{}:{l}:{c}: optional input `{{count}}`",
            path.display()
        )),
        "{:?}",
        t.warnings
    );
}

#[test]
fn planner_and_model_names_are_checked_against_the_registry() {
    let spreading = |planner: &str, model: &str| {
        tree_with(&format!(
            r#"PlanSpreading(planner: "{planner}", model: "{model}", grid: "{{g}}", keypoints: "{{k}}", depth: "{{d}}", camera: "{{c}}", workspace: "{{w}}", infant_mask: "{{i}}", plan: "{{p}}")"#
        ))
    };
    let (l, c, m) = error_of("planner", &spreading("gq", "emd.depth"));
    assert_eq!((l, c), pos_of(&spreading("gq", "emd.depth"), r#""gq""#));
    assert!(
        m.contains(
            "parameter `planner` of PlanSpreading: unknown planner `gq` (did you mean `ga`?)"
        ) && m.contains("available: cem, ga, gradient, oracle, pso, random"),
        "{m}"
    );
    let (_, _, m) = error_of("model", &spreading("ga", "emd.nosuch"));
    assert!(
        m.contains("unknown forward model `emd.nosuch`") && m.contains("available: backend, "),
        "{m}"
    );
    // `backend` (the simulator's own model) is a name too; the keys here are unwritten, so only the names
    // are under test: the first error must be about a key.
    let (_, _, m) = error_of("backend_model", &spreading("oracle", "backend"));
    assert!(m.contains("is read here but no node"), "{m}");
}

#[test]
fn near_misses_of_ports_and_choices_get_a_suggestion() {
    let text = tree_with(r#"Takes(model: "m", rbg: "{img}")"#);
    let (_, _, m) = error_of("port_hint", &text);
    assert!(m.contains("`rbg` for Takes (did you mean `rgb`?)"), "{m}");
    let text = tree_with(
        r#"RecognizeState(segment: "segment.clasical", rgb: "{r}", depth: "{d}", keypoints: "{k}", infant_mask: "{i}", quilt_mask: "{q}", interferences: "{f}")"#,
    );
    let (_, _, m) = error_of("choice_hint", &text);
    assert!(m.contains("(did you mean `segment.classical`?)"), "{m}");
}

#[test]
fn invalid_utf8_is_reported_where_it_starts() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("trees");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("latin1.ron");
    std::fs::write(
        &path,
        b"(main: \"t\",\n  trees: {\"t\": Wa\xefit(seconds: 1)})",
    )
    .unwrap();
    let e = tree::read_header(&path).unwrap_err();
    assert_eq!((e.pos.line, e.pos.col), (2, 18), "{e}");
    assert!(e.message.contains("invalid UTF-8 (byte 0xef)"), "{e}");
}

#[test]
fn a_tree_path_that_is_not_a_regular_file_or_too_large_is_refused() {
    let e = tree::read_header(std::path::Path::new("/dev/zero")).unwrap_err();
    assert!(e.message.contains("not a regular file"), "{e}");
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("trees");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("huge.ron");
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(tuck_runtime::tree::MAX_TREE_BYTES + 1).unwrap();
    let e = tree::read_header(&path).unwrap_err();
    assert!(e.message.contains("larger than 4 MiB"), "{e}");
}
