//! Plugins linked into the runtime. They register through the same `register(&mut Registrar)` function a
//! dynamic plugin exports, only called statically.

mod compare;
mod log_message;
mod set_value;
mod wait;

use tuck_api::plugin::RegisterFn;
use tuck_api::{RegisterError, Registrar};

/// `(origin, register)` of every built-in plugin; later crates (simulator, perception, planners) join here.
pub const PLUGINS: &[(&str, RegisterFn)] = &[
    ("built-in tuck-runtime core", register_core),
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
        "built-in tuck-planner-random",
        tuck_planner_random::register,
    ),
    (
        "built-in tuck-planner-gradient",
        tuck_planner_gradient::register,
    ),
];

/// The runtime's own general-purpose nodes.
pub fn register_core(r: &mut Registrar) -> Result<(), RegisterError> {
    r.node::<wait::Wait>()?;
    r.node::<set_value::SetValue>()?;
    r.node::<compare::Compare>()?;
    r.node::<log_message::LogMessage>()?;
    Ok(())
}
