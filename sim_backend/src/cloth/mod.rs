//! The quilt: an n×n particle grid integrated with XPBD ("small steps": one constraint iteration per short
//! substep), stretch, shear and bending constraints derived from physical parameters, contacts with the
//! mattress and the body with Coulomb friction, and vertex–triangle self-collision.

mod contact;
mod params;
pub(crate) mod self_collision;

pub use params::{ClothParams, StepParams};

use crate::geometry::Shape;
use crate::math::*;

/// Fraction of a self-contacting particle's motion removed per substep (≈ 1/s time constant of 0.07 s at 300 Hz).
const SELF_CONTACT_DAMPING: f32 = 0.05;

/// Self-collision candidates are searched with at least this margin beyond the thickness, metres.
const MIN_CANDIDATE_MARGIN_M: f32 = 5e-4;
/// …and searched again at least this often, substeps.
const MAX_CANDIDATE_AGE: usize = 50;

/// Fastest a self-contact may push apart layers that already overlapped, m/s (see self_collision).
const MAX_DEPENETRATION_SPEED: f32 = 0.1;

/// A distance constraint between two particles.
#[derive(Clone, Copy, Debug)]
struct Link {
    i: u32,
    j: u32,
    rest: f32,
}

/// Per-kind XPBD constants for one substep length.
#[derive(Clone, Copy, Debug, Default)]
struct Gains {
    /// α̃ = compliance / dt².
    alpha_tilde: f32,
    /// γ = α̃·β̃/dt, the XPBD damping factor.
    gamma: f32,
}

impl Gains {
    /// `stiffness` in N/m (or the linear constraint's equivalent), `effective_mass` the constraint's reduced
    /// mass (1 / Σ w c²), damping as a fraction of critical.
    fn new(stiffness: f32, effective_mass: f32, damping_ratio: f32, dt: f32) -> Self {
        let compliance = 1.0 / stiffness;
        let damping = damping_ratio * 2.0 * (stiffness * effective_mass).sqrt();
        let alpha_tilde = compliance / (dt * dt);
        Gains {
            alpha_tilde,
            gamma: alpha_tilde * damping * dt * dt / dt,
        }
    }
}

#[derive(Clone)]
pub struct Cloth {
    pub params: ClothParams,
    pub pos: Vec<V3>,
    pub prev: Vec<V3>,
    pub vel: Vec<V3>,
    /// 0 for particles held in place (grasped, clamped in a test).
    pub inv_mass: Vec<f32>,
    /// Extra friction budget (metres of tangential slip cancelled per substep) of particles pressed under a
    /// limb that lies on the quilt; set by the world from the limb's weight.
    pub press_budget: Vec<f32>,
    mass: f32,
    stretch: Vec<Link>,
    shear: Vec<Link>,
    /// Second-difference stencils (a, b, c) along rows and columns: C = x_a − 2x_b + x_c.
    bend: Vec<[u32; 3]>,
    triangles: Vec<[u32; 3]>,
    /// XPBD multipliers, accumulated over the iterations of one substep.
    lambda_stretch: Vec<f32>,
    lambda_shear: Vec<f32>,
    lambda_bend: Vec<V3>,
    self_pairs: Vec<(u32, u32)>,
    contact_scratch: self_collision::Scratch,
    substeps_since_candidates: usize,
    /// Margin the current candidate list was searched with, and the largest motion since, metres.
    candidate_margin: f32,
    travel_since_candidates: f32,
    gains_dt: f32,
    stretch_gains: Gains,
    shear_gains: Gains,
    bend_gains: Gains,
    /// Simulated seconds so far.
    pub time: f64,
}

impl Cloth {
    /// A flat cloth: particle (i, j) at `origin + j·h·x̂ + i·h·ŷ`, all at `origin`'s height.
    pub fn flat(params: ClothParams, origin: V3) -> Result<Self, String> {
        params.validate()?;
        let n = params.n;
        let h = params.spacing();
        let mut pos = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                pos.push([
                    origin[0] + j as f32 * h,
                    origin[1] + i as f32 * h,
                    origin[2],
                ]);
            }
        }
        Ok(Self::from_positions(params, pos))
    }

    /// A cloth whose particles start at `pos` (row-major, n·n) and whose rest shape is the flat grid.
    pub fn from_positions(params: ClothParams, pos: Vec<V3>) -> Self {
        let n = params.n;
        let h = params.spacing();
        let idx = |i: usize, j: usize| (i * n + j) as u32;
        let mut stretch = Vec::new();
        let mut shear = Vec::new();
        let mut bend = Vec::new();
        let mut triangles = Vec::new();
        for i in 0..n {
            for j in 0..n {
                if j + 1 < n {
                    stretch.push(Link {
                        i: idx(i, j),
                        j: idx(i, j + 1),
                        rest: h,
                    });
                }
                if i + 1 < n {
                    stretch.push(Link {
                        i: idx(i, j),
                        j: idx(i + 1, j),
                        rest: h,
                    });
                }
                if i + 1 < n && j + 1 < n {
                    let d = h * std::f32::consts::SQRT_2;
                    shear.push(Link {
                        i: idx(i, j),
                        j: idx(i + 1, j + 1),
                        rest: d,
                    });
                    shear.push(Link {
                        i: idx(i, j + 1),
                        j: idx(i + 1, j),
                        rest: d,
                    });
                    // Alternate the diagonal so the triangulation has no preferred direction.
                    if (i + j) % 2 == 0 {
                        triangles.push([idx(i, j), idx(i, j + 1), idx(i + 1, j + 1)]);
                        triangles.push([idx(i, j), idx(i + 1, j + 1), idx(i + 1, j)]);
                    } else {
                        triangles.push([idx(i, j), idx(i, j + 1), idx(i + 1, j)]);
                        triangles.push([idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j)]);
                    }
                }
                if j + 2 < n {
                    bend.push([idx(i, j), idx(i, j + 1), idx(i, j + 2)]);
                }
                if i + 2 < n {
                    bend.push([idx(i, j), idx(i + 1, j), idx(i + 2, j)]);
                }
            }
        }
        let count = n * n;
        Cloth {
            lambda_stretch: vec![0.0; stretch.len()],
            lambda_shear: vec![0.0; shear.len()],
            lambda_bend: vec![[0.0; 3]; bend.len()],
            mass: params.particle_mass(),
            params,
            prev: pos.clone(),
            vel: vec![[0.0; 3]; count],
            inv_mass: vec![0.0; count],
            press_budget: vec![0.0; count],
            pos,
            stretch,
            shear,
            bend,
            triangles,
            self_pairs: Vec::new(),
            contact_scratch: self_collision::Scratch {
                touched: vec![false; count],
                frustration: vec![0; count],
            },
            substeps_since_candidates: usize::MAX,
            candidate_margin: 0.0,
            travel_since_candidates: f32::INFINITY,
            gains_dt: 0.0,
            stretch_gains: Gains::default(),
            shear_gains: Gains::default(),
            bend_gains: Gains::default(),
            time: 0.0,
        }
        .with_free_particles()
    }

    fn with_free_particles(mut self) -> Self {
        let w = 1.0 / self.mass;
        self.inv_mass.iter_mut().for_each(|x| *x = w);
        self
    }

    pub fn n(&self) -> usize {
        self.params.n
    }

    pub fn index(&self, i: usize, j: usize) -> usize {
        i * self.params.n + j
    }

    pub fn particle_mass(&self) -> f32 {
        self.mass
    }

    /// Releases a held particle (restores its mass).
    pub fn free(&mut self, k: usize) {
        if let Some(w) = self.inv_mass.get_mut(k) {
            *w = 1.0 / self.mass;
        }
    }

    /// Holds a particle: the constraints no longer move it (the gripper, or a clamp).
    pub fn hold(&mut self, k: usize) {
        if let Some(w) = self.inv_mass.get_mut(k) {
            *w = 0.0;
        }
    }

    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// ½ Σ m v², joules.
    pub fn kinetic_energy(&self) -> f32 {
        0.5 * self.mass * self.vel.iter().map(|v| dot(*v, *v)).sum::<f32>()
    }

    /// Whether every position is finite (a cheap explosion check).
    pub fn is_finite(&self) -> bool {
        self.pos.iter().all(|p| p.iter().all(|c| c.is_finite()))
    }

    fn refresh_gains(&mut self, dt: f32) {
        if self.gains_dt == dt {
            return;
        }
        let p = &self.params;
        let m = self.mass;
        // Axis links carry a strip of width h: k = Y·h/h = Y. Diagonals get the shear share.
        self.stretch_gains = Gains::new(p.stretch_n_per_m, m / 2.0, p.damping_ratio, dt);
        self.shear_gains = Gains::new(
            p.stretch_n_per_m * p.shear_ratio,
            m / 2.0,
            p.damping_ratio,
            dt,
        );
        // Plate energy ½·D·κ² over an h×h patch with κ = |Δ²x|/h² gives ½·(D/h²)·|Δ²x|².
        let h = p.spacing();
        self.bend_gains = Gains::new(p.bend_nm / (h * h), m / 6.0, p.damping_ratio, dt);
        self.gains_dt = dt;
    }

    /// Advances one substep. `held` gives the kinematic target of a held particle (the gripper).
    pub fn substep(&mut self, step: &StepParams, colliders: &[Shape], held: Option<(usize, V3)>) {
        let dt = step.dt;
        self.refresh_gains(dt);
        let g = step.gravity;
        let drag = 1.0 / (1.0 + self.params.air_drag * dt);
        for k in 0..self.pos.len() {
            self.prev[k] = self.pos[k];
            if self.inv_mass[k] > 0.0 {
                let v = scale(add(self.vel[k], scale(g, dt)), drag);
                self.vel[k] = v;
                self.pos[k] = add(self.pos[k], scale(v, dt));
            }
        }
        if let Some((k, target)) = held {
            if k < self.pos.len() {
                self.pos[k] = target;
            }
        }
        self.lambda_stretch.iter_mut().for_each(|l| *l = 0.0);
        self.lambda_shear.iter_mut().for_each(|l| *l = 0.0);
        self.lambda_bend.iter_mut().for_each(|l| *l = [0.0; 3]);
        for _ in 0..step.iterations.max(1) {
            solve_links(
                &mut self.pos,
                &self.prev,
                &self.inv_mass,
                &self.stretch,
                &mut self.lambda_stretch,
                self.stretch_gains,
                false,
            );
            solve_links(
                &mut self.pos,
                &self.prev,
                &self.inv_mass,
                &self.shear,
                &mut self.lambda_shear,
                self.shear_gains,
                // Fabric buckles instead of resisting compression. A bilateral diagonal would also forbid
                // folding along the other diagonal (a bias fold shortens it to nothing), so a corner folded
                // over would spring back open; in shear the lengthening diagonal still resists.
                true,
            );
            solve_bending(
                &mut self.pos,
                &self.prev,
                &self.inv_mass,
                &self.bend,
                &mut self.lambda_bend,
                self.bend_gains,
            );
        }
        if let Some((k, _)) = held {
            self.tether_to(k);
        }
        contact::resolve(self, colliders);
        if self.params.self_collision {
            // The search radius covers the motion expected over `candidate_interval` substeps at the current
            // top speed; the list is rebuilt once that much motion has happened (so a cloth at rest keeps its
            // list, up to a long interval), or at once after a rebuild-free stretch of MAX_CANDIDATE_AGE.
            if self.travel_since_candidates >= self.candidate_margin
                || self.substeps_since_candidates >= MAX_CANDIDATE_AGE
            {
                let margin = self_collision::motion_margin(&self.vel, dt, step.candidate_interval)
                    .max(MIN_CANDIDATE_MARGIN_M);
                self.self_pairs = self_collision::candidates(
                    &self.pos,
                    &self.triangles,
                    self.params.n,
                    self.params.thickness_m + margin,
                );
                self.candidate_margin = margin;
                self.travel_since_candidates = 0.0;
                self.substeps_since_candidates = 0;
            }
            self.substeps_since_candidates += 1;
            self_collision::resolve(
                &mut self.pos,
                &self.prev,
                &self.inv_mass,
                &self.self_pairs,
                &self.triangles,
                &self_collision::Response {
                    thickness: self.params.thickness_m,
                    friction: self.params.self_friction,
                    max_depenetration: MAX_DEPENETRATION_SPEED * dt,
                },
                &mut self.contact_scratch,
            );
            let frustration = &mut self.contact_scratch.frustration;
            frustration
                .iter_mut()
                .for_each(|f| *f = f.saturating_sub(1));
            // Cloth-on-cloth contact is dissipative: damp the motion of every particle in self-contact. Without
            // it a fold that cannot satisfy both its constraints and its contacts (a corner wedged between
            // layers) ratchets energy into motion.
            for k in 0..self.pos.len() {
                if std::mem::take(&mut self.contact_scratch.touched[k]) {
                    self.pos[k] = add(
                        self.prev[k],
                        scale(sub(self.pos[k], self.prev[k]), 1.0 - SELF_CONTACT_DAMPING),
                    );
                }
            }
        }
        let inv_dt = 1.0 / dt;
        let mut max_step2 = 0.0f32;
        for k in 0..self.pos.len() {
            let d = sub(self.pos[k], self.prev[k]);
            max_step2 = max_step2.max(dot(d, d));
            self.vel[k] = scale(d, inv_dt);
        }
        self.travel_since_candidates += max_step2.sqrt();
        self.time += f64::from(dt);
    }
}

impl Cloth {
    /// Long-range attachments (Kim et al. 2012): no particle may be farther from the held one than its rest
    /// distance along the cloth. One iteration per substep cannot make a stiff 32-link chain inextensible;
    /// these tethers keep a quilt hanging from the gripper from stretching like rubber, at O(n²) cost.
    fn tether_to(&mut self, held: usize) {
        let n = self.params.n;
        let h = self.params.spacing();
        let (hi, hj) = ((held / n) as f32, (held % n) as f32);
        let anchor = self.pos[held];
        for k in 0..self.pos.len() {
            if self.inv_mass[k] == 0.0 {
                continue;
            }
            let (i, j) = ((k / n) as f32, (k % n) as f32);
            let rest = h * ((i - hi).powi(2) + (j - hj).powi(2)).sqrt();
            let d = sub(self.pos[k], anchor);
            let len = norm(d);
            if len > rest && len > 0.0 {
                self.pos[k] = add(anchor, scale(d, rest / len));
            }
        }
    }
}

/// `tension_only`: the link resists stretching but not shortening (see the shear links).
fn solve_links(
    pos: &mut [V3],
    prev: &[V3],
    w: &[f32],
    links: &[Link],
    lambda: &mut [f32],
    gains: Gains,
    tension_only: bool,
) {
    for (l, lambda) in links.iter().zip(lambda.iter_mut()) {
        let (a, b) = (l.i as usize, l.j as usize);
        let wsum = w[a] + w[b];
        if wsum == 0.0 {
            continue;
        }
        let d = sub(pos[a], pos[b]);
        let len = norm(d);
        if len < 1e-9 {
            continue;
        }
        let c = len - l.rest;
        if tension_only && c < 0.0 {
            continue;
        }
        let n = scale(d, 1.0 / len);
        // Damping acts on the relative motion along the constraint during this substep.
        let rel = dot(n, sub(sub(pos[a], prev[a]), sub(pos[b], prev[b])));
        let dlambda = (-c - gains.alpha_tilde * *lambda - gains.gamma * rel)
            / ((1.0 + gains.gamma) * wsum + gains.alpha_tilde);
        *lambda += dlambda;
        pos[a] = add(pos[a], scale(n, w[a] * dlambda));
        pos[b] = sub(pos[b], scale(n, w[b] * dlambda));
    }
}

/// The linear constraint C = x_a − 2x_b + x_c (a vector), solved per component with gradients (1, −2, 1).
fn solve_bending(
    pos: &mut [V3],
    prev: &[V3],
    w: &[f32],
    stencils: &[[u32; 3]],
    lambda: &mut [V3],
    gains: Gains,
) {
    for (s, lambda) in stencils.iter().zip(lambda.iter_mut()) {
        let (a, b, c) = (s[0] as usize, s[1] as usize, s[2] as usize);
        let wsum = w[a] + 4.0 * w[b] + w[c];
        if wsum == 0.0 {
            continue;
        }
        let cval = add(sub(pos[a], scale(pos[b], 2.0)), pos[c]);
        let motion = |k: usize| sub(pos[k], prev[k]);
        let rel = add(sub(motion(a), scale(motion(b), 2.0)), motion(c));
        let denom = (1.0 + gains.gamma) * wsum + gains.alpha_tilde;
        let dl = scale(
            add(
                add(cval, scale(*lambda, gains.alpha_tilde)),
                scale(rel, gains.gamma),
            ),
            -1.0 / denom,
        );
        *lambda = add(*lambda, dl);
        pos[a] = add(pos[a], scale(dl, w[a]));
        pos[b] = sub(pos[b], scale(dl, 2.0 * w[b]));
        pos[c] = add(pos[c], scale(dl, w[c]));
    }
}
