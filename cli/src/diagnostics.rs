//! How the commands show diagnostics: `tracing` events on stderr at a level set by `-v`/`-q`, written
//! around the progress bar when one is drawn, so neither garbles the other.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use tracing_subscriber::fmt::MakeWriter;

/// The bar being drawn, if any: log lines are written with it suspended.
static BAR: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// Starts the subscriber. `quiet_by_default`: commands that run many episodes (eval, perceive, datagen) show
/// warnings and their progress bar unless asked for more; the others show the nodes' log lines too. Each
/// `-v` shows one level more (debug: node transitions), each `-q` one less.
pub fn init(verbose: u8, quiet: u8, quiet_by_default: bool) {
    use tracing::level_filters::LevelFilter;
    let levels = [
        LevelFilter::OFF,
        LevelFilter::ERROR,
        LevelFilter::WARN,
        LevelFilter::INFO,
        LevelFilter::DEBUG,
        LevelFilter::TRACE,
    ];
    let base: i32 = if quiet_by_default { 2 } else { 3 };
    let at = (base + i32::from(verbose) - i32::from(quiet)).clamp(0, levels.len() as i32 - 1);
    let _ = tracing_subscriber::fmt()
        .with_max_level(levels[at as usize])
        .with_writer(Stderr)
        .without_time()
        .with_target(false)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

/// A progress bar on stderr, `total` steps of `unit`, drawn from the start (elapsed time ticking) until
/// [`finish`].
pub fn progress(total: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    let style = ProgressStyle::with_template(&format!(
        "[{{elapsed_precise}}] {{bar:30}} {{pos}}/{{len}} {unit} {{msg}} (eta {{eta}})"
    ))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar.enable_steady_tick(std::time::Duration::from_millis(500));
    *BAR.lock().unwrap_or_else(|p| p.into_inner()) = Some(bar.clone());
    bar
}

/// Ends the bar, leaving its last state on screen.
pub fn finish(bar: &ProgressBar) {
    bar.finish();
    *BAR.lock().unwrap_or_else(|p| p.into_inner()) = None;
}

#[derive(Clone, Copy)]
struct Stderr;

impl Write for Stderr {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let bar = BAR.lock().unwrap_or_else(|p| p.into_inner()).clone();
        match bar {
            Some(bar) => bar.suspend(|| std::io::stderr().write_all(buf).map(|()| buf.len())),
            None => std::io::stderr().write_all(buf).map(|()| buf.len()),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        std::io::stderr().flush()
    }
}

impl<'a> MakeWriter<'a> for Stderr {
    type Writer = Stderr;

    fn make_writer(&'a self) -> Stderr {
        *self
    }
}
