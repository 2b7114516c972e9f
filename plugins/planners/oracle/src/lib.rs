//! The oracle: CEM planned through the simulator itself — `PlanSpreading` hands a planner named `oracle`
//! the backend's own forward model — so it shows what a perfect model would reach, a ceiling for the learned
//! one. Simulator only: a robot has no such model.

use tuck_planner_cem::Cem;

pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.planner(
        "oracle",
        "CEM through the simulator itself (sim backend only): the ceiling",
        || Ok(Cem::new("oracle", 12, 2)),
    )
}
