//! What the ground-truth search examples share: replaying a run's pick-and-places and the body's frame.
// Each example is its own crate and uses only part of this.
#![allow(dead_code)]
use tuck_sim::backend::{pick_place, GRASP_RADIUS_M};
use tuck_sim::body::Part;
use tuck_sim::world::World;

/// A part's centre on the bed (its bounding box's, x and y).
pub fn centre(world: &World, part: Part) -> [f32; 2] {
    let (lo, hi) = world.body.shape(part).aabb();
    [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0]
}

/// The unit direction from the head toward the torso on the bed.
pub fn feet_direction(world: &World) -> [f32; 2] {
    let (head, torso) = (centre(world, Part::Head), centre(world, Part::Torso));
    let d = [torso[0] - head[0], torso[1] - head[1]];
    let n = (d[0] * d[0] + d[1] * d[1]).sqrt();
    [d[0] / n, d[1] / n]
}

/// Applies pick-and-places given as `GX,GY,RX,RY,LIFT` (world metres), as a run executed them; exits
/// with a message on a malformed one.
pub fn replay<'a>(world: &mut World, steps: impl IntoIterator<Item = &'a String>) {
    for step in steps {
        let v: Vec<f32> = step.split(',').filter_map(|x| x.parse().ok()).collect();
        let [gx, gy, rx, ry, lift] = v[..] else {
            eprintln!("a pick-and-place is GX,GY,RX,RY,LIFT: {step}");
            std::process::exit(2);
        };
        if let Some(g) = world.grasp(gx, gy, GRASP_RADIUS_M) {
            world.run(pick_place(g, [rx, ry], lift, 0.3));
        }
    }
}
