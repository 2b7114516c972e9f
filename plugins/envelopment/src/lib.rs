//! The paper's envelopment module (section II.A): a limb lying outside the quilt mask still interferes when
//! the quilt's hull encloses enough of the limb's hull. Plain geometry, no runtime: convex hulls of point sets
//! or masks, the intersection of two convex polygons, areas, and the envelopment ratio; and the recognition
//! steps built on them (quilt prompt points, the interference check per limb).

mod hull;
mod recognition;

pub use hull::{area, convex_hull, envelopment, intersect_convex, mask_hull, Point};
pub use recognition::{check_limbs, limb_points, quilt_prompt_points, LimbCheck, FACE, LIMBS};
