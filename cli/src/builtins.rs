//! The plugins linked into `tuck`. They register through the same `register(&mut Registrar)` function a
//! dynamic plugin exports, only called statically.

use tuck_api::plugin::RegisterFn;
use tuck_runtime::Registry;

/// `(origin, register)` of every built-in plugin.
pub const PLUGINS: &[(&str, RegisterFn)] = &[
    ("built-in tuck-sim", tuck_sim::register),
    ("built-in tuck-resolve", tuck_resolve::register),
    ("built-in tuck-pose", tuck_pose::register),
    ("built-in tuck-segment", tuck_segment::register),
    ("built-in tuck-envelopment", tuck_envelopment::register),
    ("built-in tuck-planning", tuck_planning::register),
    ("built-in tuck-hw", tuck_hw::register),
    ("built-in tuck-emd", tuck_emd::register),
    ("built-in tuck-planner-ga", tuck_planner_ga::register),
    ("built-in tuck-planner-pso", tuck_planner_pso::register),
    ("built-in tuck-planner-cem", tuck_planner_cem::register),
    (
        "built-in tuck-planner-oracle",
        tuck_planner_oracle::register,
    ),
    (
        "built-in tuck-planner-random",
        tuck_planner_random::register,
    ),
    (
        "built-in tuck-planner-gradient",
        tuck_planner_gradient::register,
    ),
];

/// The runtime's own nodes and every built-in plugin: what `tuck` runs trees with before `--plugin`.
pub fn registry() -> Registry {
    Registry::with_plugins(PLUGINS)
}
