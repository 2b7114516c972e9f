//! The paper's envelopment module and state recognition (section II.A): a limb lying outside the quilt mask
//! still interferes when the quilt's hull encloses enough of the limb's hull. [`hull`]: convex hulls of point
//! sets or masks, the intersection of two convex polygons, areas, the envelopment ratio. [`recognition`]:
//! the quilt prompt points and the interference check per limb. [`recognize`]: the whole recognition on a
//! frame with any segmentation model; the `RecognizeState` and `HasInterferences` nodes wrap it. [`cover`]:
//! the robot's own judgement of the job done (`CoverInBand`).

pub mod cover;
mod cues;
mod has_interferences;
mod hull;
pub mod islands;
mod recognition;
pub mod recognize;
mod recognize_state;

pub use cover::CoverInBand;
pub use has_interferences::HasInterferences;
pub use hull::{area, convex_hull, envelopment, intersect_convex, mask_hull, Point};
pub use recognition::{
    body_axis, check_limbs, limb_points, quilt_prompt_points, LimbCheck, FACE, LIMBS,
};
pub use recognize::{
    check_report, end_gap_px, recognize, Recognition, RecognizeError, RecognizeParams,
};
pub use recognize_state::RecognizeState;

/// Registers `RecognizeState`, `HasInterferences` and `CoverInBand`.
pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.node::<RecognizeState>()?;
    r.node::<HasInterferences>()?;
    r.node::<CoverInBand>()
}
