//! tuck-studies: research scripts, kept apart from the product's crates. Each is an example, run with
//! `cargo run --release -p tuck-studies --example NAME -- ARGS` (its header says what it measures and how to
//! call it); what they found is written up in `docs/experiments/`.
//!
//! - `score_ceiling` — the greedy perfect-model reference for the paper's score or for safe cover.
//! - `pull_rules`, `leg_search`, `lift_between`, `fold_study`, `finish_study` — ground-truth searches over the
//!   resolution's pulls and the spreading's last moves.
