//! The cloth's physical parameters, in SI units, with why each default is what it is.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ClothParams {
    /// Particles per side: the cloth is an n×n grid (default 32; 48 works). Below ~20 the edges are many times
    /// the thickness and deep crumples can tangle (vertex–triangle contacts cannot stop every edge crossing).
    pub n: usize,
    /// Side of the square quilt, metres (a cot quilt is about 0.7 m).
    pub size_m: f32,
    /// Total mass, kg (a light cotton quilt of 0.49 m²).
    pub mass_kg: f32,
    /// In-plane stretch stiffness Y, N/m: barely stretchy woven cotton.
    pub stretch_n_per_m: f32,
    /// Stiffness of the diagonal (shear) links as a fraction of Y: woven fabric shears far more easily than it
    /// stretches. Diagonals resist lengthening only (fabric buckles rather than resisting compression, and a
    /// fold along a diagonal must be free), so under shear the one diagonal that lengthens carries it.
    pub shear_ratio: f32,
    /// Bending rigidity D, N·m: a padded quilt, stiffer than a sheet, still drapes over a limb.
    pub bend_nm: f32,
    /// Fraction of critical damping on every constraint: removes ringing without looking like honey.
    pub damping_ratio: f32,
    /// Linear air drag, 1/s: a quilt falling from 10 cm settles visibly slower than in vacuum.
    pub air_drag: f32,
    /// Coulomb friction cloth–mattress.
    pub friction: f32,
    /// Coulomb friction cloth–body (sleepsuit or skin).
    pub body_friction: f32,
    /// Coulomb friction cloth–cloth.
    pub self_friction: f32,
    /// Layer thickness, metres: particle centres rest this far above the mattress or another layer.
    pub thickness_m: f32,
    /// Vertex–triangle self-collision; off only for checks against simulators that lack it.
    pub self_collision: bool,
}

impl Default for ClothParams {
    fn default() -> Self {
        ClothParams {
            n: 32,
            size_m: 0.7,
            mass_kg: 0.3,
            stretch_n_per_m: 2000.0,
            shear_ratio: 1.0 / 3.0,
            bend_nm: 5e-4,
            damping_ratio: 0.5,
            air_drag: 1.0,
            friction: 0.5,
            body_friction: 0.6,
            self_friction: 0.6,
            thickness_m: 0.005,
            self_collision: true,
        }
    }
}

impl ClothParams {
    /// Grid spacing at rest, metres.
    pub fn spacing(&self) -> f32 {
        self.size_m / (self.n as f32 - 1.0)
    }

    /// Mass of one particle, kg.
    pub fn particle_mass(&self) -> f32 {
        self.mass_kg / (self.n * self.n) as f32
    }

    /// Checks ranges; the message names the parameter and what is allowed.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("size_m", self.size_m),
            ("mass_kg", self.mass_kg),
            ("stretch_n_per_m", self.stretch_n_per_m),
            ("shear_ratio", self.shear_ratio),
            ("bend_nm", self.bend_nm),
            ("thickness_m", self.thickness_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be a positive number, got {v}"));
            }
        }
        let non_negative = [
            ("damping_ratio", self.damping_ratio),
            ("air_drag", self.air_drag),
            ("friction", self.friction),
            ("body_friction", self.body_friction),
            ("self_friction", self.self_friction),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be ≥ 0, got {v}"));
            }
        }
        if !(4..=128).contains(&self.n) {
            return Err(format!("n must be in 4..=128, got {}", self.n));
        }
        Ok(())
    }
}

/// Integration settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StepParams {
    /// Substep, seconds. XPBD with one iteration per small substep ("small steps") converges to the right
    /// stiffness for the default quilt; 1/250 s keeps a 0.3 m/s drag to 1.2 mm per substep (a quarter of the
    /// thickness, so self-contacts see it coming) and a pick-and-place at n = 32 near 0.15 s.
    pub dt: f32,
    /// Gravity, m/s².
    pub gravity: [f32; 3],
    /// Self-collision candidates are searched this many substeps apart (with a margin for the motion between).
    pub candidate_interval: usize,
    /// Constraint iterations per substep (multipliers accumulate across them).
    pub iterations: usize,
}

impl Default for StepParams {
    fn default() -> Self {
        StepParams {
            dt: 1.0 / 250.0,
            gravity: [0.0, 0.0, -9.81],
            candidate_interval: 4,
            iterations: 1,
        }
    }
}
