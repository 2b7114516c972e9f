//! Helpers shared by the integration tests (each test binary uses some of them).
#![allow(dead_code)]

use std::path::PathBuf;

use tuck_api::RgbImage;

pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
}

/// A file in `tests/data/`.
pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("data")
        .join(name)
}

/// See [`tuck_onnx::runtime_or_skip`]; a library that is there but fails to load fails the test.
pub fn runtime_or_skip(test: &str) -> bool {
    tuck_onnx::runtime_or_skip(test).unwrap_or_else(|e| panic!("{e}"))
}

/// A PNG as 8-bit RGB: palette and 16-bit images are reduced to 8 bits, alpha is dropped,
/// grey is repeated into the three channels.
pub fn load_png(path: &std::path::Path) -> RgbImage {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size().expect("a sane size")];
    let info = reader.next_frame(&mut buf).expect("a frame");
    let pixels = &buf[..info.buffer_size()];
    let data = match info.color_type {
        png::ColorType::Rgb => pixels.to_vec(),
        png::ColorType::Rgba => pixels.chunks(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
        png::ColorType::Grayscale => pixels.iter().flat_map(|&g| [g, g, g]).collect(),
        png::ColorType::GrayscaleAlpha => pixels.chunks(2).flat_map(|p| [p[0]; 3]).collect(),
        other => panic!("{}: unexpected colour type {other:?}", path.display()),
    };
    RgbImage {
        width: info.width,
        height: info.height,
        data,
    }
}
