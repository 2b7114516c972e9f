//! Filled in by the renderer work.
