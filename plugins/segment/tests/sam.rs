//! `segment.sam` against the stand-in models in `fixtures/` (see `make_fixtures.py`): an encoder whose
//! embedding is 16×16 average pools of its input, and a decoder whose masks are discs around the prompt
//! points mapped back to the image, so these tests check the preprocessing, every coordinate transform,
//! the padding point, the mask choice and the threshold exactly, not a network.

use std::path::PathBuf;

use tuck_api::{Mask, RgbImage};
use tuck_onnx::OnnxError;
use tuck_segment::sam::{Sam, SamError, PIXEL_MEAN, PIXEL_STD, WEIGHTS_HINT};
use tuck_segment::Prompt;

/// R2, Q2, IOU_BASE and IOU_PER_EMBEDDING in make_fixtures.py: mask k is a disc of squared radius
/// R2[k] around each positive point, less a disc of squared radius Q2 around each negative one.
const R2: [f64; 4] = [1600.375, 100.375, 400.375, 900.375];
const Q2: f64 = 100.375;
const IOU_BASE: [f32; 4] = [0.95, 0.6, 0.8, 0.7];
const IOU_PER_EMBEDDING: [f32; 4] = [0.0, 0.0, 0.0, 0.05];

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
}

/// See [`tuck_onnx::runtime_or_skip`]; a library that is there but fails to load fails the test.
fn runtime_or_skip(test: &str) -> bool {
    tuck_onnx::runtime_or_skip(test).unwrap_or_else(|e| panic!("{e}"))
}

fn sam() -> Sam {
    Sam::load(
        fixture("sam_encoder_fixture.onnx"),
        fixture("sam_decoder_fixture.onnx"),
    )
    .unwrap()
}

fn image(width: u32, height: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> RgbImage {
    let mut data = Vec::with_capacity((width * height * 3) as usize);
    for y in 0..height {
        for x in 0..width {
            data.extend_from_slice(&f(x, y));
        }
    }
    RgbImage {
        width,
        height,
        data,
    }
}

fn plain(width: u32, height: u32, v: u8) -> RgbImage {
    image(width, height, |_, _| [v; 3])
}

fn prompt(positive: &[[f32; 2]], negative: &[[f32; 2]]) -> Prompt {
    Prompt {
        positive: positive.to_vec(),
        negative: negative.to_vec(),
    }
}

fn normalised(c: usize, v: u8) -> f32 {
    (f32::from(v) - PIXEL_MEAN[c]) / PIXEL_STD[c]
}

/// What mask `k` of the decoder fixture must be for `prompt` on a `width` × `height` image, worked out
/// in the image's own pixels: SAM's point for a prompt point (x, y) is the pixel index (x − 0.5, y − 0.5),
/// and pixel (i, j) is at (i, j). The radii are chosen so no pixel lies within 0.1 of a disc's edge.
fn expected_mask(width: u32, height: u32, prompt: &Prompt, k: usize) -> Mask {
    let sam_point = |[x, y]: [f32; 2]| (f64::from(x) - 0.5, f64::from(y) - 0.5);
    let d2 = |(px, py): (f64, f64), i: u32, j: u32| {
        (f64::from(i) - px).powi(2) + (f64::from(j) - py).powi(2)
    };
    let mut data = Vec::with_capacity((width * height) as usize);
    for j in 0..height {
        for i in 0..width {
            let near = prompt
                .positive
                .iter()
                .map(|&p| d2(sam_point(p), i, j))
                .fold(f64::INFINITY, f64::min);
            let carve = prompt
                .negative
                .iter()
                .map(|&p| d2(sam_point(p), i, j) - Q2)
                .fold(f64::INFINITY, f64::min);
            data.push(u8::from((R2[k] - near).min(carve) > 0.0));
        }
    }
    Mask {
        width,
        height,
        data,
    }
}

fn assert_mask_eq(got: &Mask, want: &Mask, what: &str) {
    assert_eq!((got.width, got.height), (want.width, want.height), "{what}");
    let wrong: Vec<(u32, u32)> = (0..got.data.len())
        .filter(|&i| got.data[i] != want.data[i])
        .map(|i| (i as u32 % got.width, i as u32 / got.width))
        .collect();
    assert!(
        wrong.is_empty(),
        "{what}: {} pixels differ, e.g. {:?}",
        wrong.len(),
        &wrong[..wrong.len().min(8)]
    );
    // A disc of a known size, not an empty or full mask that happens to agree.
    let on = got.data.iter().filter(|&&v| v == 1).count();
    assert!(on > 0 && on < got.data.len(), "{what}: {on} pixels on");
}

/// Checks `iou` against the fixture's iou_predictions for an image whose top-left 16×16 input block is
/// all `v` in red (the embedding's first value).
fn assert_iou_for_red(iou: &[f32], v: u8) {
    let e = normalised(0, v);
    assert_eq!(iou.len(), 4);
    for k in 0..4 {
        let want = IOU_BASE[k] + IOU_PER_EMBEDDING[k] * e;
        assert!(
            (iou[k] - want).abs() < 1e-6,
            "iou {iou:?}, expected {want} at {k}"
        );
    }
}

#[test]
fn the_embedding_shows_the_image_resized_normalised_and_padded() {
    if !runtime_or_skip("the_embedding_shows_the_image_resized_normalised_and_padded") {
        return;
    }
    let mut sam = sam();
    // 600×401 → 1024×684: embedding rows 0..=41 are image, row 42 holds 12 image rows and 4 of padding
    // (684 = 42 × 16 + 12), rows 43.. are padding, which is 0 after normalisation (not black).
    let colour = [200, 100, 30];
    let embedding = sam
        .image_embedding(&image(600, 401, |_, _| colour))
        .unwrap();
    assert_eq!(embedding.shape(), &[1, 256, 64, 64]);
    for c in 0..3 {
        let v = normalised(c, colour[c]);
        for col in [0, 31, 63] {
            for (row, want) in [(0, v), (41, v), (42, 0.75 * v), (43, 0.0), (63, 0.0)] {
                let got = embedding[[0, c, row, col]];
                assert!(
                    (got - want).abs() < 1e-5,
                    "channel {c} cell ({col}, {row}): {got}, expected {want}"
                );
            }
        }
    }
    assert!(embedding
        .slice(tuck_onnx::ndarray::s![0, 3.., .., ..])
        .iter()
        .all(|&v| v == 0.0));

    // 64×64 → 1024×1024 (×16): one colour per quadrant, x the column and y the row. Upscaling blends
    // across the quadrant edges only within the cells next to them (31 and 32).
    let quadrants = |x: u32, y: u32| match (x < 32, y < 32) {
        (true, true) => [255, 0, 0],
        (false, true) => [0, 255, 0],
        (true, false) => [0, 0, 255],
        (false, false) => [10, 20, 30],
    };
    let rgb = image(64, 64, quadrants);
    let embedding = sam.image_embedding(&rgb).unwrap();
    for (col, row) in [
        (0, 0),
        (30, 30),
        (33, 0),
        (63, 30),
        (0, 33),
        (30, 63),
        (33, 33),
        (63, 63),
    ] {
        // Cell (col, row) is 16×16 resized pixels: source pixel (col, row) enlarged.
        let source = quadrants(col, row);
        for c in 0..3 {
            let (got, want) = (
                embedding[[0, c, row as usize, col as usize]],
                normalised(c, source[c]),
            );
            assert!(
                (got - want).abs() < 1e-5,
                "channel {c} cell ({col}, {row}): {got}, expected {want}"
            );
        }
    }
}

#[test]
fn one_click_takes_the_best_of_the_three_multimask_outputs() {
    if !runtime_or_skip("one_click_takes_the_best_of_the_three_multimask_outputs") {
        return;
    }
    let mut sam = sam();
    let rgb = plain(200, 150, 128);
    let p = prompt(&[[100.5, 60.5]], &[]);
    let got = sam.predict(&rgb, &p).unwrap();
    // Mask 0 predicts the highest IoU (0.95) but is SAM's single-mask output, which a lone click does
    // not take: mask 2 (0.8) beats 1 (0.6) and 3 (0.7 + 0.05 × 0.074).
    assert_iou_for_red(&got.iou_predictions, 128);
    assert_eq!(got.chosen, 2);
    assert_mask_eq(&got.mask, &expected_mask(200, 150, &p, 2), "mask 2");
    assert_eq!(sam.segment(&rgb, &p).unwrap(), got.mask);
}

#[test]
fn several_points_take_the_single_mask_output() {
    if !runtime_or_skip("several_points_take_the_single_mask_output") {
        return;
    }
    let mut sam = sam();
    let rgb = plain(300, 200, 90);
    for p in [
        prompt(&[[80.5, 60.5], [200.0, 150.0]], &[]),
        prompt(&[[150.5, 100.5]], &[[170.5, 100.5]]),
        prompt(
            &[[150.5, 100.5], [160.5, 90.5]],
            &[[130.5, 120.0], [175.0, 100.5]],
        ),
    ] {
        let got = sam.predict(&rgb, &p).unwrap();
        assert_eq!(got.chosen, 0, "{p:?}");
        assert_mask_eq(
            &got.mask,
            &expected_mask(300, 200, &p, 0),
            &format!("{p:?}"),
        );
    }
}

#[test]
fn points_come_back_to_the_same_pixels_at_every_scale() {
    if !runtime_or_skip("points_come_back_to_the_same_pixels_at_every_scale") {
        return;
    }
    let mut sam = sam();
    // Shrunk, enlarged, tall, and sizes whose short side does not scale by exactly 1024 / long side.
    let cases: [(u32, u32, [f32; 2]); 6] = [
        (1500, 1000, [1234.5, 777.5]),
        (64, 48, [20.5, 30.0]),
        (150, 200, [40.0, 170.5]),
        (333, 250, [300.5, 12.5]),
        (1000, 333, [500.0, 200.5]),
        (1024, 768, [1000.5, 700.5]),
    ];
    for (w, h, point) in cases {
        let rgb = plain(w, h, 128);
        let p = prompt(&[point], &[]);
        let got = sam.predict(&rgb, &p).unwrap();
        assert_eq!(got.chosen, 2, "{w}×{h}");
        assert_mask_eq(&got.mask, &expected_mask(w, h, &p, 2), &format!("{w}×{h}"));
        let p = prompt(&[point, [1.5, 1.5]], &[[point[0] + 8.0, point[1]]]);
        let got = sam.predict(&rgb, &p).unwrap();
        assert_mask_eq(
            &got.mask,
            &expected_mask(w, h, &p, 0),
            &format!("{w}×{h}, 3 points"),
        );
    }
}

#[test]
fn the_embedding_is_computed_once_per_image() {
    if !runtime_or_skip("the_embedding_is_computed_once_per_image") {
        return;
    }
    let mut sam = sam();
    let (grey, white) = (plain(200, 150, 128), plain(200, 150, 255));
    let click = prompt(&[[100.5, 60.5]], &[]);
    let first = sam.predict(&grey, &click).unwrap();
    assert!(!first.embedding_cached);
    assert_eq!(sam.encoder_runs(), 1);
    // Other prompts on the same pixels (an equal copy too) reuse it.
    for p in [
        prompt(&[[10.5, 10.5]], &[]),
        prompt(&[[50.0, 50.0]], &[[60.0, 50.0]]),
    ] {
        let again = sam.predict(&grey.clone(), &p).unwrap();
        assert!(again.embedding_cached);
        assert_mask_eq(
            &again.mask,
            &expected_mask(200, 150, &p, again.chosen),
            "cached",
        );
    }
    assert_eq!(sam.encoder_runs(), 1);

    // The white image's embedding lifts mask 3's score to 0.7 + 0.05 × 2.249 = 0.812 > 0.8: the choice
    // follows the image actually encoded, so a stale embedding would show.
    let bright = sam.predict(&white, &click).unwrap();
    assert!(!bright.embedding_cached);
    assert_eq!(sam.encoder_runs(), 2);
    assert_iou_for_red(&bright.iou_predictions, 255);
    assert_eq!(bright.chosen, 3);
    assert_mask_eq(&bright.mask, &expected_mask(200, 150, &click, 3), "white");
    let back = sam.predict(&grey, &click).unwrap();
    assert_eq!((back.chosen, back.embedding_cached), (2, false));
    assert_eq!(sam.encoder_runs(), 3);

    // One changed pixel is another image; clearing the cache forgets the last.
    let mut nudged = grey.clone();
    nudged.data[7] ^= 1;
    assert!(!sam.predict(&nudged, &click).unwrap().embedding_cached);
    assert!(sam.predict(&nudged, &click).unwrap().embedding_cached);
    sam.clear_cache();
    assert!(!sam.predict(&nudged, &click).unwrap().embedding_cached);
    assert_eq!(sam.encoder_runs(), 5);
}

#[test]
fn points_outside_the_image_or_not_finite_are_dropped() {
    if !runtime_or_skip("points_outside_the_image_or_not_finite_are_dropped") {
        return;
    }
    let mut sam = sam();
    let rgb = plain(200, 150, 128);
    let junk = prompt(
        &[
            [f32::NAN, 3.0],
            [100.5, 60.5],
            [200.0, 10.0],
            [-0.5, 10.0],
            [5.0, f32::INFINITY],
        ],
        &[[10.0, 150.0], [f32::NEG_INFINITY, 1.0]],
    );
    let got = sam.predict(&rgb, &junk).unwrap();
    // Had any junk point reached the decoder it would see more than one click and take mask 0.
    assert_eq!(got.chosen, 2);
    let clean = prompt(&[[100.5, 60.5]], &[]);
    assert_mask_eq(
        &got.mask,
        &expected_mask(200, 150, &clean, 2),
        "junk dropped",
    );
}

#[test]
fn no_positive_point_is_an_error_before_anything_runs() {
    if !runtime_or_skip("no_positive_point_is_an_error_before_anything_runs") {
        return;
    }
    let mut sam = sam();
    let rgb = plain(64, 48, 128);
    for p in [
        prompt(&[], &[]),
        prompt(&[], &[[10.0, 10.0]]),
        prompt(&[[64.0, 10.0], [f32::NAN, 1.0]], &[[10.0, 10.0]]),
    ] {
        let err = sam.predict(&rgb, &p).unwrap_err();
        assert!(matches!(err, SamError::NoPositivePoint { .. }), "{err}");
        assert_eq!(
            err.to_string(),
            "no positive prompt point lies inside the 64×48 image"
        );
    }
    assert_eq!(sam.encoder_runs(), 0);
}

#[test]
fn malformed_images_are_errors() {
    if !runtime_or_skip("malformed_images_are_errors") {
        return;
    }
    let mut sam = sam();
    let p = prompt(&[[1.0, 1.0]], &[]);
    let short = RgbImage {
        width: 10,
        height: 10,
        data: vec![0; 299],
    };
    let err = sam.predict(&short, &p).unwrap_err();
    assert_eq!(
        err.to_string(),
        "RGB image is 10×10, which needs 300 bytes, but has 299"
    );
    assert!(sam.image_embedding(&short).is_err());
    let err = sam.predict(&plain(0, 0, 0), &p).unwrap_err();
    assert!(matches!(err, SamError::EmptyImage { .. }), "{err}");
    let err = sam.predict(&plain(3000, 1, 0), &p).unwrap_err();
    assert!(matches!(err, SamError::TooElongated { .. }), "{err}");
    assert_eq!(sam.encoder_runs(), 0);
}

#[test]
fn a_single_mask_export_gives_the_same_masks() {
    if !runtime_or_skip("a_single_mask_export_gives_the_same_masks") {
        return;
    }
    let mut four = sam();
    let mut one = Sam::load(
        fixture("sam_encoder_fixture.onnx"),
        fixture("sam_decoder_single_fixture.onnx"),
    )
    .unwrap();
    assert_eq!((four.masks_per_prompt(), one.masks_per_prompt()), (4, 1));
    for rgb in [plain(200, 150, 128), plain(120, 160, 255)] {
        for p in [
            prompt(&[[60.5, 70.5]], &[]),
            prompt(&[[60.5, 70.5]], &[[70.5, 70.5]]),
            prompt(&[[60.5, 70.5], [20.0, 20.0]], &[]),
        ] {
            let (a, b) = (
                four.predict(&rgb, &p).unwrap(),
                one.predict(&rgb, &p).unwrap(),
            );
            assert_eq!(b.chosen, 0);
            assert_eq!(b.iou_predictions, vec![a.iou_predictions[a.chosen]]);
            assert_mask_eq(&b.mask, &a.mask, &format!("{p:?}"));
        }
    }
}

#[test]
fn masks_of_the_wrong_size_are_an_error_naming_the_model() {
    if !runtime_or_skip("masks_of_the_wrong_size_are_an_error_naming_the_model") {
        return;
    }
    let mut sam = Sam::load(
        fixture("sam_encoder_fixture.onnx"),
        fixture("sam_decoder_transposed.onnx"),
    )
    .unwrap();
    let err = sam
        .predict(&plain(200, 150, 128), &prompt(&[[10.0, 10.0]], &[]))
        .unwrap_err();
    assert!(matches!(err, SamError::UnexpectedOutput { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("sam_decoder_transposed.onnx"), "{msg}");
    assert!(
        msg.contains("output `masks` has shape [1, 4, 200, 150], expected [1, 4, 150, 200]"),
        "{msg}"
    );
}

#[test]
fn a_missing_model_names_the_file_and_where_weights_come_from() {
    // Checked before ONNX Runtime is touched, so this runs even without the library.
    let err = Sam::load(
        "/nope/sam_vit_b_encoder.onnx",
        fixture("sam_decoder_fixture.onnx"),
    )
    .unwrap_err();
    assert!(
        matches!(err, SamError::Onnx(OnnxError::ModelMissing { .. })),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("/nope/sam_vit_b_encoder.onnx"), "{msg}");
    assert!(msg.contains(WEIGHTS_HINT), "{msg}");
    assert!(msg.contains("cannot be downloaded here"), "{msg}");
}

#[test]
fn a_missing_decoder_names_the_file() {
    if !runtime_or_skip("a_missing_decoder_names_the_file") {
        return;
    }
    let msg = Sam::load(fixture("sam_encoder_fixture.onnx"), "/nope/decoder.onnx")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("/nope/decoder.onnx"), "{msg}");
    assert!(msg.contains(WEIGHTS_HINT), "{msg}");
}

#[test]
fn wrong_models_name_the_file_and_the_expected_signature() {
    if !runtime_or_skip("wrong_models_name_the_file_and_the_expected_signature") {
        return;
    }
    let encoder = fixture("sam_encoder_fixture.onnx");
    let decoder = fixture("sam_decoder_fixture.onnx");

    let err = Sam::load(fixture("sam_encoder_512.onnx"), &decoder).unwrap_err();
    assert!(matches!(err, SamError::Signature { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("sam_encoder_512.onnx"), "{msg}");
    assert!(
        msg.contains(
            "input `input_image`: expected input_image: f32[1, 3, 1024, 1024], \
             model has input_image: f32[1, 3, 512, 512]"
        ),
        "{msg}"
    );
    assert!(
        msg.contains("expected: (input_image: f32[1, 3, 1024, 1024]) -> (image_embeddings: f32[1, 256, 64, 64])"),
        "{msg}"
    );
    assert!(msg.contains("Sam::load_with_encoder_input"), "{msg}");

    // The two swapped.
    let msg = Sam::load(&decoder, &decoder).unwrap_err().to_string();
    assert!(msg.contains("sam_decoder_fixture.onnx"), "{msg}");
    assert!(
        msg.contains("input `input_image` is missing from the model"),
        "{msg}"
    );
    let err = Sam::load(&encoder, &encoder).unwrap_err();
    assert!(matches!(err, SamError::Signature { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("sam_encoder_fixture.onnx"), "{msg}");
    assert!(
        msg.contains("input `image_embeddings` is missing from the model"),
        "{msg}"
    );
    assert!(msg.contains("masks: f32[1, 4, ?, ?]"), "{msg}");
    assert!(msg.contains("--return-single-mask"), "{msg}");

    // Another input name must be asked for; then it is what is looked for.
    let msg = Sam::load_with_encoder_input(&encoder, &decoder, "x")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("input `x` is missing from the model"), "{msg}");
    assert!(Sam::load_with_encoder_input(&encoder, &decoder, "input_image").is_ok());

    let err = Sam::load(fixture("make_fixtures.py"), &decoder).unwrap_err();
    assert!(
        matches!(err, SamError::Onnx(OnnxError::ModelInvalid { .. })),
        "{err:?}"
    );
}
