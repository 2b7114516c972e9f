//! EM*D models measured against the simulator: `tuck emd eval` (prediction error on held-out pairs, the
//! Fig. 5a comparison) and `tuck emd bench` (predictions per second). Here, not in tuck-emd, because they
//! need the simulator and a model plugin must not.

pub mod bench;
pub mod eval;

pub use bench::{bench, BenchArgs};
pub use eval::{eval, EvalArgs};
