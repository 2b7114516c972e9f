//! Model loading, signature checks and runs against the committed fixtures
//! (`fixtures/make_fixtures.py` says what each one computes).

mod common;

use common::{fixture, runtime_or_skip};
use ndarray::{array, Array2, ArrayD, Axis};
use tuck_onnx::{ElementType, Model, OnnxError, Signature, TensorSpec};

const HINT: &str = "regenerate it with plugins/onnx/fixtures/make_fixtures.py";

fn add_scale_sig() -> Signature {
    Signature::new(HINT)
        .input(TensorSpec::f32("x", &[Some(1), Some(3)]))
        .input(TensorSpec::f32("y", &[Some(1), Some(3)]))
        .output(TensorSpec::f32("z", &[Some(1), Some(3)]))
}

fn matvec_sig() -> Signature {
    Signature::new(HINT)
        .input(TensorSpec::f32("a", &[None, Some(4)]))
        .output(TensorSpec::f32("b", &[None, Some(2)]))
}

/// The weights baked into matvec.onnx (MATVEC_W in make_fixtures.py).
fn matvec_w() -> Array2<f32> {
    array![[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [2.0, -1.0]]
}

fn only(outputs: Vec<(String, ArrayD<f32>)>, name: &str) -> ArrayD<f32> {
    assert_eq!(outputs.len(), 1, "{outputs:?}");
    let (got_name, array) = outputs.into_iter().next().unwrap();
    assert_eq!(got_name, name);
    array
}

#[test]
fn add_scale_gives_exact_numbers() {
    if !runtime_or_skip("add_scale_gives_exact_numbers") {
        return;
    }
    let mut model = Model::load(&fixture("add_scale.onnx"), &add_scale_sig()).unwrap();
    let x = array![[1.0_f32, 2.0, 3.0]].into_dyn();
    let y = array![[0.5_f32, -1.0, 10.0]].into_dyn();
    // Order of the named inputs does not matter.
    let out = model.run_f32(&[("y", y.view()), ("x", x.view())]).unwrap();
    assert_eq!(only(out, "z"), array![[3.0_f32, 2.0, 26.0]].into_dyn());
}

#[test]
fn dynamic_batch_dimension_takes_any_size() {
    if !runtime_or_skip("dynamic_batch_dimension_takes_any_size") {
        return;
    }
    let mut model = Model::load(&fixture("matvec.onnx"), &matvec_sig()).unwrap();
    for n in [1_usize, 3, 7] {
        let a = Array2::from_shape_fn((n, 4), |(i, j)| (i * 4 + j) as f32 - 5.0);
        let b = only(model.run_f32(&[("a", a.view().into_dyn())]).unwrap(), "b");
        // Integer-valued inputs and weights: the product is exact in f32.
        assert_eq!(b, a.dot(&matvec_w()).into_dyn(), "batch {n}");
    }
}

#[test]
fn non_contiguous_input_views_are_fed_correctly() {
    if !runtime_or_skip("non_contiguous_input_views_are_fed_correctly") {
        return;
    }
    let mut model = Model::load(&fixture("matvec.onnx"), &matvec_sig()).unwrap();
    // A transposed view has the right shape but column-major strides.
    let at = Array2::from_shape_fn((4, 2), |(i, j)| (i + 10 * j) as f32);
    let a = at.t();
    assert!(!a.is_standard_layout());
    let b = only(model.run_f32(&[("a", a.into_dyn())]).unwrap(), "b");
    assert_eq!(b, a.dot(&matvec_w()).into_dyn());
    // Every other row of a bigger array: strided along the batch axis.
    let big = Array2::from_shape_fn((6, 4), |(i, j)| (i * j) as f32);
    let rows = big.slice_axis(Axis(0), ndarray::Slice::new(0, None, 2));
    let b = only(model.run_f32(&[("a", rows.into_dyn())]).unwrap(), "b");
    assert_eq!(b, rows.dot(&matvec_w()).into_dyn());
}

#[test]
fn fixed_expectation_accepts_a_dynamic_model_dimension() {
    if !runtime_or_skip("fixed_expectation_accepts_a_dynamic_model_dimension") {
        return;
    }
    let sig = Signature::new(HINT)
        .input(TensorSpec::f32("a", &[Some(2), Some(4)]))
        .output(TensorSpec::f32("b", &[Some(2), Some(2)]));
    let mut model = Model::load(&fixture("matvec.onnx"), &sig).unwrap();
    // ...and then holds runs to the stricter, expected shape.
    let a = ndarray::Array2::<f32>::zeros((3, 4)).into_dyn();
    let err = model.run_f32(&[("a", a.view())]).unwrap_err();
    assert!(matches!(err, OnnxError::BadInput { .. }), "{err:?}");
}

fn mismatch(path: &str, sig: &Signature) -> (OnnxError, String) {
    let err = Model::load(&fixture(path), sig).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, OnnxError::SignatureMismatch { .. }), "{msg}");
    assert!(msg.contains(&fixture(path).display().to_string()), "{msg}");
    // The full expected signature is always shown.
    assert!(msg.contains(&format!("expected: {sig}")), "{msg}");
    (err, msg)
}

#[test]
fn wrong_input_shape_in_signature_names_the_input() {
    if !runtime_or_skip("wrong_input_shape_in_signature_names_the_input") {
        return;
    }
    let mut sig = add_scale_sig();
    sig.inputs[1] = TensorSpec::f32("y", &[Some(1), Some(4)]);
    let (_, msg) = mismatch("add_scale.onnx", &sig);
    assert!(
        msg.contains("input `y`: expected y: f32[1, 4], model has y: f32[1, 3]"),
        "{msg}"
    );
    assert!(
        msg.contains("expected: (x: f32[1, 3], y: f32[1, 4]) -> (z: f32[1, 3])"),
        "{msg}"
    );
    assert!(
        msg.contains("model has: (x: f32[1, 3], y: f32[1, 3]) -> (z: f32[1, 3])"),
        "{msg}"
    );
}

#[test]
fn wrong_element_type_missing_and_extra_names_are_mismatches() {
    if !runtime_or_skip("wrong_element_type_missing_and_extra_names_are_mismatches") {
        return;
    }
    let mut sig = add_scale_sig();
    sig.inputs[0].ty = ElementType::Float64;
    let (_, msg) = mismatch("add_scale.onnx", &sig);
    assert!(
        msg.contains("input `x`: expected x: f64[1, 3], model has x: f32[1, 3]"),
        "{msg}"
    );

    let mut sig = add_scale_sig();
    sig.inputs[1].name = "w".into();
    let (_, msg) = mismatch("add_scale.onnx", &sig);
    assert!(msg.contains("input `w` is missing from the model"), "{msg}");

    let mut sig = add_scale_sig();
    sig.inputs.pop();
    let (_, msg) = mismatch("add_scale.onnx", &sig);
    assert!(
        msg.contains("model has an unexpected input `y: f32[1, 3]`"),
        "{msg}"
    );

    let mut sig = add_scale_sig();
    sig.outputs[0].name = "out".into();
    let (_, msg) = mismatch("add_scale.onnx", &sig);
    assert!(
        msg.contains("output `out` is missing from the model"),
        "{msg}"
    );
}

#[test]
fn dynamic_expectation_rejects_a_fixed_model_dimension() {
    if !runtime_or_skip("dynamic_expectation_rejects_a_fixed_model_dimension") {
        return;
    }
    let sig = Signature::new(HINT)
        .input(TensorSpec::f32("x", &[None, Some(3)]))
        .input(TensorSpec::f32("y", &[Some(1), Some(3)]))
        .output(TensorSpec::f32("z", &[Some(1), Some(3)]));
    let (_, msg) = mismatch("add_scale.onnx", &sig);
    assert!(
        msg.contains("input `x`: expected x: f32[?, 3], model has x: f32[1, 3]"),
        "{msg}"
    );
}

#[test]
fn missing_model_file_names_path_and_hint() {
    // Needs no runtime: checked before ONNX Runtime is touched.
    let path = fixture("no_such_model.onnx");
    let err = Model::load(&path, &add_scale_sig()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, OnnxError::ModelMissing { .. }), "{msg}");
    assert_eq!(
        msg,
        format!("model file {} not found; {HINT}", path.display())
    );
}

#[test]
fn a_text_file_is_not_a_valid_model() {
    if !runtime_or_skip("a_text_file_is_not_a_valid_model") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("tuck-onnx-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("notes.onnx");
    std::fs::write(&path, "this is a text file, not a protobuf\n").unwrap();
    let err = Model::load(&path, &add_scale_sig()).unwrap_err();
    let _ = std::fs::remove_dir_all(&dir);
    let msg = err.to_string();
    assert!(matches!(err, OnnxError::ModelInvalid { .. }), "{msg}");
    assert!(
        msg.starts_with(&format!("{} is not a valid ONNX model: ", path.display())),
        "{msg}"
    );
}

#[test]
fn bad_inputs_are_rejected_before_inference() {
    if !runtime_or_skip("bad_inputs_are_rejected_before_inference") {
        return;
    }
    let mut model = Model::load(&fixture("add_scale.onnx"), &add_scale_sig()).unwrap();
    let ok = array![[1.0_f32, 2.0, 3.0]].into_dyn();
    let wide = ndarray::Array2::<f32>::zeros((1, 4)).into_dyn();
    let flat = ndarray::Array1::<f32>::zeros(3).into_dyn();

    type Feed<'a> = [(&'a str, ndarray::ArrayViewD<'a, f32>)];
    let cases: [(&Feed, &str); 5] = [
        (
            &[("x", ok.view()), ("y", wide.view())],
            "input `y` has shape [1, 4], expected [1, 3]",
        ),
        (
            &[("x", flat.view()), ("y", ok.view())],
            "input `x` has shape [3], expected [1, 3]",
        ),
        (&[("x", ok.view())], "input `y` not given"),
        (
            &[("x", ok.view()), ("y", ok.view()), ("q", ok.view())],
            "unknown input `q`",
        ),
        (
            &[("x", ok.view()), ("x", ok.view())],
            "input `x` given twice",
        ),
    ];
    for (inputs, want) in cases {
        let err = model.run_f32(inputs).unwrap_err();
        let msg = err.to_string();
        // BadInput (not Inference) means it was caught before ORT ran.
        assert!(matches!(err, OnnxError::BadInput { .. }), "{msg}");
        assert!(msg.contains(want), "{msg}");
        assert!(
            msg.contains("expected inputs: x: f32[1, 3], y: f32[1, 3]"),
            "{msg}"
        );
    }
    // The model is still usable afterwards.
    let out = model
        .run_f32(&[("x", ok.view()), ("y", ok.view())])
        .unwrap();
    assert_eq!(only(out, "z"), array![[4.0_f32, 8.0, 12.0]].into_dyn());
}

#[test]
fn model_accessors() {
    if !runtime_or_skip("model_accessors") {
        return;
    }
    let model = Model::load(&fixture("matvec.onnx"), &matvec_sig()).unwrap();
    assert_eq!(model.path(), fixture("matvec.onnx"));
    assert_eq!(model.signature(), &matvec_sig());
}
