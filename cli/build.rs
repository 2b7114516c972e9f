//! Tells the integration tests which target triple they run on (to find the toolchain's libstd).
fn main() {
    println!(
        "cargo:rustc-env=TUCK_TEST_TARGET={}",
        std::env::var("TARGET").unwrap_or_default()
    );
}
