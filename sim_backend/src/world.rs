//! The simulated world: the quilt, the infant, the mattress and the camera, built from a scenario and a seed.
//! Everything is deterministic from the seed.

use crate::body::{Body, Look, Part, PARTS};
use crate::cloth::{Cloth, ClothParams, StepParams};
use crate::geometry::Shape;
use crate::manipulate::{grasp_particle, Motion, PickPlace};
use crate::math::*;
use crate::render::{self, CameraSettings, Frame, Material, Mesh, RenderOptions};
use crate::scenario::Scenario;
use crate::truth::{self, Coverage};
use rand::{Rng, SeedableRng};
use tuck_api::{Camera, Grid, Limb, Workspace};

/// Recompute which particles a resting limb presses every this many substeps.
const PRESS_INTERVAL: usize = 10;

#[derive(Clone)]
pub struct World {
    pub cloth: Cloth,
    pub body: Body,
    pub step: StepParams,
    pub workspace: Workspace,
    pub camera: Camera,
    /// The seed's lamp: direction, ambient share and brightness (noise seeds are set per frame).
    pub lighting: RenderOptions,
    pub seed: u64,
    /// Body parts lying on the quilt (raised onto it, pressing it with their weight).
    pub resting: Vec<Part>,
    colliders: Vec<Shape>,
    substeps: usize,
    /// Meshes of the body and the mattress (static), built once.
    static_meshes: Vec<Mesh>,
    frames_rendered: u64,
}

/// The workspace: a 0.9 m square centred under the infant, a little larger than the quilt.
pub const WORKSPACE: Workspace = Workspace {
    center_x: 0.0,
    center_y: 0.0,
    size: 0.9,
};

/// The default RGB-D camera as mounted (see [`CameraSettings::default`]), without a seed's jitter.
pub fn default_camera() -> Camera {
    CameraSettings::default().nominal()
}

/// The seed's lighting: a lamp up to ~30° off vertical in any direction, dimmer or brighter, with more or
/// less light bounced around the room.
pub fn lighting(seed: u64) -> RenderOptions {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0x1165_7EED);
    let mut j = |lo: f32, hi: f32| rng.random_range(lo..hi);
    RenderOptions {
        light_dir: normalize_or([j(-0.55, 0.55), j(-0.55, 0.55), 1.0], [0.0, 0.0, 1.0]),
        ambient: j(0.25, 0.45),
        exposure: j(0.8, 1.15),
        ..RenderOptions::default()
    }
}

impl World {
    /// An empty bed (no infant) with a flat quilt laid at `origin` (the corner of particle (0, 0)).
    pub fn free_cloth(params: ClothParams, origin: V3) -> Result<World, String> {
        Ok(World::assemble(
            Cloth::flat(params, origin)?,
            Body::new(0),
            Vec::new(),
            0,
            false,
        ))
    }

    fn assemble(cloth: Cloth, body: Body, resting: Vec<Part>, seed: u64, with_body: bool) -> World {
        let colliders = if with_body { body.shapes() } else { Vec::new() };
        let mut w = World {
            cloth,
            body,
            step: StepParams::default(),
            workspace: WORKSPACE,
            camera: CameraSettings::default().for_seed(seed),
            lighting: lighting(seed),
            seed,
            resting,
            colliders,
            substeps: 0,
            static_meshes: Vec::new(),
            frames_rendered: 0,
        };
        w.static_meshes = w.build_static_meshes(with_body);
        w
    }

    /// The start of an episode of `scenario` for `seed`.
    pub fn from_scenario(
        scenario: &Scenario,
        seed: u64,
        params: ClothParams,
    ) -> Result<World, String> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0x5CE7_A210);
        let body = Body::new(seed);
        let resting: Vec<Part> = PARTS
            .iter()
            .copied()
            .filter(|p| {
                scenario
                    .on_quilt
                    .iter()
                    .any(|&limb| p.rests_on_quilt_for(limb))
            })
            .collect();
        // Drop the quilt flat from above the infant, rotated, then let it settle.
        let q = &scenario.quilt;
        let center = [
            q.center.0 + rng.random_range(-1.0..1.0) * q.jitter_m,
            q.center.1 + rng.random_range(-1.0..1.0) * q.jitter_m,
        ];
        let angle = (q.rotation_deg + rng.random_range(-1.0..1.0) * q.jitter_deg).to_radians();
        let (s, c) = angle.sin_cos();
        let n = params.n;
        let h = params.spacing();
        let half = params.size_m / 2.0;
        let mut pos = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let (lx, ly) = (j as f32 * h - half, i as f32 * h - half);
                pos.push([
                    center[0] + c * lx - s * ly,
                    center[1] + s * lx + c * ly,
                    0.16,
                ]);
            }
        }
        params.validate()?;
        let cloth = Cloth::from_positions(params, pos);
        let mut world = World::assemble(cloth, body, resting, seed, true);
        // While the quilt settles and is kicked about, the limbs that will rest on it are out of the way.
        world.colliders = world
            .body
            .parts
            .iter()
            .filter(|(p, _)| !world.resting.contains(p))
            .map(|(_, s)| s.clone())
            .collect();
        world.settle(2.0);
        for _ in 0..q.kicks {
            let k = rng.random_range(0..world.cloth.pos.len());
            let p = world.cloth.pos[k];
            // Kicks push the lower half of the quilt about: toward the feet or sideways, by 5–15 cm.
            if p[1] > -0.05 {
                continue;
            }
            let dir = rng.random_range(-2.4f32..-0.7);
            let dist = rng.random_range(0.05..0.15);
            let plan = PickPlace {
                particle: k,
                release: [p[0] + dist * dir.cos(), p[1] + dist * dir.sin()],
                lift_z: p[2] + 0.04,
                release_z: p[2] + 0.01,
                speed: 0.4,
                settle_s: 1.5,
                rest_energy: Some(2e-5),
            };
            world.run(plan);
        }
        // A limb meant to lie on the quilt needs quilt under it: where the drop left none, pull the nearest
        // edge of the quilt in under the limb (as the infant's limb came down on it).
        for part in world.resting.clone() {
            let shape = world.body.shape(part).clone();
            if world.cloth.pos.iter().any(|p| under(&shape, *p)) {
                continue;
            }
            let Shape::Capsule { a, b, .. } = shape else {
                continue;
            };
            let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
            let nearest = world.nearest_particle(mid[0], mid[1]);
            if let Some(k) = nearest {
                let p = world.cloth.pos[k];
                let beyond = [
                    mid[0] + (mid[0] - p[0]) * 0.3,
                    mid[1] + (mid[1] - p[1]) * 0.3 + 0.04,
                ];
                let lift = 0.06;
                world.run(PickPlace {
                    particle: k,
                    release: beyond,
                    lift_z: lift,
                    release_z: 0.02,
                    speed: 0.3,
                    settle_s: 1.5,
                    rest_energy: Some(2e-5),
                });
            }
        }
        // Lay each resting part on the quilt: its underside just above the highest quilt beneath it.
        let thickness = world.cloth.params.thickness_m;
        for part in world.resting.clone() {
            let shape = world.body.shape(part).clone();
            let beneath = world.highest_quilt_under(&shape);
            if beneath.is_finite() {
                let lift = (beneath + thickness - shape.bottom_z()).max(0.0);
                world.body.raise(part, lift);
            }
        }
        world.body_moved();
        world.settle(1.0);
        Ok(world)
    }

    pub fn colliders(&self) -> &[Shape] {
        &self.colliders
    }

    /// One substep of the world (the cloth under gravity, the body's contacts and the resting limbs' weight).
    pub fn substep(&mut self, held: Option<(usize, V3)>) {
        self.count_substep();
        self.cloth.substep(&self.step, &self.colliders, held);
    }

    /// Bookkeeping before every substep, however it is driven: the resting limbs' pressure is refreshed
    /// every PRESS_INTERVAL substeps.
    fn count_substep(&mut self) {
        if self.substeps.is_multiple_of(PRESS_INTERVAL) {
            self.update_press();
        }
        self.substeps += 1;
    }

    /// One substep of a motion; `true` once it has finished.
    fn motion_substep(&mut self, motion: &mut Motion) -> bool {
        self.count_substep();
        motion.substep(&mut self.cloth, &self.step, &self.colliders)
    }

    /// Lets the cloth settle for at most `max_s` seconds (less once it is at rest).
    pub fn settle(&mut self, max_s: f32) {
        let steps = (max_s / self.step.dt) as usize;
        for k in 0..steps {
            self.substep(None);
            if k > 30 && self.cloth.kinetic_energy() < 2e-5 {
                break;
            }
        }
    }

    /// Runs one pick-and-place to the end.
    pub fn run(&mut self, plan: PickPlace) {
        let mut motion = Motion::start(&mut self.cloth, plan);
        while !self.motion_substep(&mut motion) {}
        self.lower_freed_limbs();
    }

    /// Advances a motion by at most `seconds` of simulated time; `true` once it has finished.
    pub fn advance(&mut self, motion: &mut Motion, seconds: f32) -> bool {
        let steps = (seconds / self.step.dt).ceil() as usize;
        let done = (0..steps).any(|_| self.motion_substep(motion));
        if done {
            self.lower_freed_limbs();
        }
        done
    }

    /// After parts of the body moved: the cloth's colliders, the rendered meshes and the resting parts'
    /// pressure follow.
    fn body_moved(&mut self) {
        self.colliders = self.body.shapes();
        self.static_meshes = self.build_static_meshes(true);
        self.update_press();
    }

    /// The height of the highest quilt particle under `shape`; `f32::NEG_INFINITY` when none is.
    fn highest_quilt_under(&self, shape: &Shape) -> f32 {
        self.cloth
            .pos
            .iter()
            .filter(|p| under(shape, **p))
            .map(|p| p[2])
            .fold(f32::NEG_INFINITY, f32::max)
    }

    /// After a motion, a resting part comes down onto what now lies beneath it: the highest quilt under it,
    /// or its own pose on the mattress once the quilt is out. Left raised, a freed hand hovered a quilt's
    /// height above the mattress and the next pull slid cloth under it at no cost, putting the limb back
    /// on the quilt (11 of 18 freed whole-task episodes).
    fn lower_freed_limbs(&mut self) {
        if self.resting.is_empty() {
            return;
        }
        // A scenario's body is the seed's before any part was raised onto the quilt.
        let base = Body::new(self.seed);
        let thickness = self.cloth.params.thickness_m;
        let mut moved = false;
        for part in self.resting.clone() {
            let shape = self.body.shape(part).clone();
            let beneath = self.highest_quilt_under(&shape);
            let floor = base.shape(part).bottom_z();
            let target = if beneath.is_finite() {
                (beneath + thickness).max(floor)
            } else {
                floor
            };
            let dz = target - shape.bottom_z();
            if dz < -0.001 {
                self.body.raise(part, dz);
                moved = true;
            }
        }
        if moved {
            self.body_moved();
            self.settle(0.5);
        }
    }

    /// The particle nearest to world (x, y) horizontally, however far.
    pub fn nearest_particle(&self, x: f32, y: f32) -> Option<usize> {
        let d = |p: &V3| (p[0] - x).powi(2) + (p[1] - y).powi(2);
        (0..self.cloth.pos.len())
            .min_by(|&i, &j| d(&self.cloth.pos[i]).total_cmp(&d(&self.cloth.pos[j])))
    }

    /// The particle a gripper closing at world (x, y) would take.
    pub fn grasp(&self, x: f32, y: f32, radius: f32) -> Option<usize> {
        grasp_particle(&self.cloth, [x, y], radius)
    }

    /// Friction budgets of the particles pressed under resting parts: each carries its share of the part's
    /// weight (the part's weight times the particle's area over the part's footprint), and both faces rub —
    /// the mattress below and the limb above.
    fn update_press(&mut self) {
        self.cloth.press_budget.iter_mut().for_each(|b| *b = 0.0);
        if self.resting.is_empty() {
            return;
        }
        let p = &self.cloth.params;
        let h = p.spacing();
        let mu = p.friction + p.body_friction;
        let dt = self.step.dt;
        let m = self.cloth.particle_mass();
        for &part in &self.resting {
            let shape = self.body.shape(part);
            let Shape::Capsule { a, b, radius } = shape else {
                continue;
            };
            let length = norm(sub([b[0], b[1], 0.0], [a[0], a[1], 0.0]));
            let footprint = 2.0 * radius * length + std::f32::consts::PI * radius * radius;
            let force = part.mass_kg() * 9.81 * (h * h / footprint).min(1.0);
            let budget = mu * force * dt * dt / m;
            for (k, q) in self.cloth.pos.iter().enumerate() {
                if under(shape, *q) {
                    self.cloth.press_budget[k] += budget;
                }
            }
        }
    }

    /// How many quilt particles each resting part lies on (parts on none left out): how deep an
    /// interference is — one particle under a heel, or the whole shin.
    pub fn quilt_under_parts(&self) -> Vec<(Part, usize)> {
        self.resting
            .iter()
            .map(|&part| {
                let shape = self.body.shape(part);
                (
                    part,
                    self.cloth.pos.iter().filter(|q| under(shape, **q)).count(),
                )
            })
            .filter(|&(_, n)| n > 0)
            .collect()
    }

    /// A part's centre on the bed (its bounding box's, x and y).
    pub fn part_centre(&self, part: Part) -> [f32; 2] {
        let (lo, hi) = self.body.shape(part).aabb();
        [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0]
    }

    /// The unit direction from the head toward the torso on the bed.
    pub fn feet_direction(&self) -> [f32; 2] {
        let (head, torso) = (self.part_centre(Part::Head), self.part_centre(Part::Torso));
        let d = [torso[0] - head[0], torso[1] - head[1]];
        let n = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-6);
        [d[0] / n, d[1] / n]
    }

    /// The limbs that lie on the quilt right now: a resting part still pressing some of it.
    pub fn limbs_on_quilt(&self) -> Vec<Limb> {
        let mut limbs: Vec<Limb> = Vec::new();
        for &part in &self.resting {
            let shape = self.body.shape(part);
            if self.cloth.pos.iter().any(|q| under(shape, *q)) {
                if let Some(limb) = part.limb() {
                    if !limbs.contains(&limb) {
                        limbs.push(limb);
                    }
                }
            }
        }
        limbs
    }

    pub fn grid(&self) -> Grid {
        truth::level_grid(&self.cloth, &self.workspace)
    }

    pub fn coverage(&self) -> Coverage {
        truth::coverage(&self.cloth, &self.body, &self.workspace)
    }

    fn build_static_meshes(&self, with_body: bool) -> Vec<Mesh> {
        // A mattress (and the crib's floor beyond it) large enough to fill the camera's view.
        let mut meshes = vec![render::quad_mesh(
            [
                [-0.9, -1.3, 0.0],
                [0.9, -1.3, 0.0],
                [0.9, 1.0, 0.0],
                [-0.9, 1.0, 0.0],
            ],
            INSTANCE_MATTRESS,
            Material::Sheet { seed: self.seed },
        )];
        if with_body {
            let colours = &self.body.colours;
            let (head_c, head_axes) = self.body.head_frame();
            for (part, shape, look) in self.body.surfaces() {
                let material = match look {
                    Look::Skin => Material::Skin { tone: colours.skin },
                    Look::Suit => Material::Clothing {
                        base: colours.suit,
                        print: colours.suit_print,
                    },
                    Look::Face => Material::Face {
                        skin: colours.skin,
                        hair: colours.hair,
                        lips: colours.lips,
                        hair_cover: colours.hair_cover,
                    },
                };
                let segments = match (part, look) {
                    (Part::Head, Look::Face) => 40,
                    (Part::Head, _) => 20,
                    _ => 16,
                };
                let mut mesh = render::tessellate(shape, segments, part.instance(), material);
                if part == Part::Torso {
                    // The sleepsuit's print lies flat across the chest (the ellipsoid's own uv would
                    // draw it as rings around the navel).
                    mesh.uvs = mesh.positions.iter().map(|p| [p[0], p[1]]).collect();
                }
                if look == Look::Face {
                    // The face is painted in the head's frame: uv are head-frame x and y.
                    mesh.uvs = mesh
                        .positions
                        .iter()
                        .map(|p| {
                            let d = sub(*p, head_c);
                            [dot(d, head_axes[0]), dot(d, head_axes[1])]
                        })
                        .collect();
                }
                meshes.push(mesh);
            }
        }
        meshes
    }

    /// Renders the camera's view: RGB, depth and instance ids (0 nothing, 1 quilt, see [`INSTANCE_QUILT`]).
    pub fn render(&mut self) -> Frame {
        let quilt = render::grid_mesh(
            &self.cloth.pos,
            self.cloth.n(),
            INSTANCE_QUILT,
            Material::Quilt { seed: self.seed },
        );
        let mut meshes: Vec<&Mesh> = self.static_meshes.iter().collect();
        meshes.push(&quilt);
        self.frames_rendered += 1;
        let options = RenderOptions {
            seed: self
                .seed
                .wrapping_mul(1_000_003)
                .wrapping_add(self.frames_rendered),
            ..self.lighting.clone()
        };
        render::render(&self.camera, &meshes, &options)
    }
}

/// Instance id of the mattress in the instance buffer.
pub const INSTANCE_MATTRESS: u8 = 250;
/// Instance id of the quilt; body parts are `Part::instance()` (2 and up).
pub const INSTANCE_QUILT: u8 = 1;

/// Whether particle `q` lies under a resting body part: within its footprint seen from above, below it.
fn under(shape: &Shape, q: V3) -> bool {
    match shape {
        Shape::Capsule { a, b, radius } => {
            let ab = [b[0] - a[0], b[1] - a[1]];
            let len2 = ab[0] * ab[0] + ab[1] * ab[1];
            let t = if len2 > 0.0 {
                (((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (cx, cy) = (a[0] + ab[0] * t, a[1] + ab[1] * t);
            let d2 = (q[0] - cx).powi(2) + (q[1] - cy).powi(2);
            let cz = a[2] + (b[2] - a[2]) * t;
            d2 < (0.8 * radius).powi(2) && q[2] < cz
        }
        Shape::Ellipsoid { .. } => false,
    }
}
