//! Gaussian mixtures over pixel features, as GrabCut uses them: components found by Orchard–Bouman
//! splitting (repeatedly halve the cluster with the widest spread across its principal axis), then refined
//! by a few rounds of hard assignment. Deterministic: no random initialisation.

// Matrix arithmetic reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

/// Feature dimensions: a colour (see `pipeline::colour_feature`).
pub const DIM: usize = 3;
pub type Feature = [f32; DIM];

/// Variance floor added to every component's diagonal (feature units squared): keeps flat colours (a
/// uniform patch, a saturated channel) from giving singular covariances and overconfident likelihoods.
const VARIANCE_FLOOR: f64 = 4.0;

#[derive(Clone, Debug)]
struct Component {
    /// −ln(weight) + ½ ln det Σ + D/2 ln 2π: the constant part of the negative log-likelihood.
    offset: f32,
    mean: Feature,
    /// Lower-triangular L⁻¹ with Σ = L·Lᵀ, row-major packed: the quadratic form is ‖L⁻¹(x − μ)‖².
    whiten: [f32; DIM * (DIM + 1) / 2],
}

/// A mixture; `cost` is the negative log-likelihood of the best component (the usual max approximation).
#[derive(Clone, Debug)]
pub struct Gmm {
    components: Vec<Component>,
}

#[derive(Clone, Copy)]
struct Moments {
    n: f64,
    sum: [f64; DIM],
    outer: [[f64; DIM]; DIM],
}

impl Default for Moments {
    fn default() -> Self {
        Moments {
            n: 0.0,
            sum: [0.0; DIM],
            outer: [[0.0; DIM]; DIM],
        }
    }
}

impl Moments {
    fn add(&mut self, x: &Feature) {
        self.n += 1.0;
        for i in 0..DIM {
            let xi = f64::from(x[i]);
            self.sum[i] += xi;
            for j in 0..=i {
                self.outer[i][j] += xi * f64::from(x[j]);
            }
        }
    }

    fn mean(&self) -> [f64; DIM] {
        self.sum.map(|s| s / self.n.max(1.0))
    }

    /// Covariance (full, symmetric) with the floor on the diagonal.
    fn covariance(&self) -> [[f64; DIM]; DIM] {
        let n = self.n.max(1.0);
        let m = self.mean();
        let mut c = [[0.0; DIM]; DIM];
        for i in 0..DIM {
            for j in 0..=i {
                let v = self.outer[i][j] / n - m[i] * m[j];
                c[i][j] = v;
                c[j][i] = v;
            }
            c[i][i] += VARIANCE_FLOOR;
        }
        c
    }
}

/// Cholesky factor L of a symmetric positive definite matrix; `None` when it is not.
fn cholesky(a: &[[f64; DIM]; DIM]) -> Option<[[f64; DIM]; DIM]> {
    let mut l = [[0.0; DIM]; DIM];
    for i in 0..DIM {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if !(s.is_finite() && s > 0.0) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    Some(l)
}

/// Inverse of a lower-triangular matrix (also lower-triangular).
fn invert_lower(l: &[[f64; DIM]; DIM]) -> [[f64; DIM]; DIM] {
    let mut inv = [[0.0; DIM]; DIM];
    for i in 0..DIM {
        inv[i][i] = 1.0 / l[i][i];
        for j in 0..i {
            let mut s = 0.0;
            for k in j..i {
                s += l[i][k] * inv[k][j];
            }
            inv[i][j] = -s / l[i][i];
        }
    }
    inv
}

/// Principal axis and its variance, by power iteration (the covariance is symmetric positive definite).
fn principal_axis(cov: &[[f64; DIM]; DIM]) -> ([f64; DIM], f64) {
    let mut v = [0.0; DIM];
    for (i, x) in v.iter_mut().enumerate() {
        *x = 1.0 - 0.1 * i as f64;
    }
    let mut lambda = 0.0;
    for _ in 0..24 {
        let mut w = [0.0; DIM];
        for i in 0..DIM {
            for j in 0..DIM {
                w[i] += cov[i][j] * v[j];
            }
        }
        let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm < 1e-12 {
            break;
        }
        lambda = norm;
        v = w.map(|x| x / norm);
    }
    (v, lambda)
}

fn component(m: &Moments, total: f64) -> Option<Component> {
    if m.n < 1.0 {
        return None;
    }
    let l = cholesky(&m.covariance())?;
    let inv = invert_lower(&l);
    let log_det: f64 = (0..DIM).map(|i| 2.0 * l[i][i].ln()).sum();
    let weight = m.n / total;
    let offset =
        -weight.ln() + 0.5 * log_det + 0.5 * DIM as f64 * (2.0 * std::f64::consts::PI).ln();
    let mut whiten = [0.0f32; DIM * (DIM + 1) / 2];
    let mut k = 0;
    for (i, row) in inv.iter().enumerate() {
        for &value in &row[..=i] {
            whiten[k] = value as f32;
            k += 1;
        }
    }
    Some(Component {
        offset: offset as f32,
        mean: m.mean().map(|x| x as f32),
        whiten,
    })
}

impl Gmm {
    /// Fits up to `k` components to `samples`; `None` when there are no samples.
    pub fn fit(samples: &[Feature], k: usize) -> Option<Gmm> {
        if samples.is_empty() {
            return None;
        }
        let k = k.clamp(1, samples.len().min(u8::MAX as usize));
        let mut labels = split_clusters(samples, k);
        let mut gmm = Gmm::from_labels(samples, &labels, k)?;
        // Hard-EM refinement: reassign to the best component, refit.
        for _ in 0..2 {
            for (label, s) in labels.iter_mut().zip(samples) {
                *label = gmm.best_component(s).0 as u8;
            }
            gmm = Gmm::from_labels(samples, &labels, k)?;
        }
        Some(gmm)
    }

    fn from_labels(samples: &[Feature], labels: &[u8], k: usize) -> Option<Gmm> {
        let mut moments = vec![Moments::default(); k];
        for (s, &l) in samples.iter().zip(labels) {
            moments[l as usize].add(s);
        }
        let total = samples.len() as f64;
        let components: Vec<Component> =
            moments.iter().filter_map(|m| component(m, total)).collect();
        (!components.is_empty()).then_some(Gmm { components })
    }

    fn best_component(&self, x: &Feature) -> (usize, f32) {
        let mut best = (0, f32::INFINITY);
        for (index, comp) in self.components.iter().enumerate() {
            let mut d = [0.0f32; DIM];
            for i in 0..DIM {
                d[i] = x[i] - comp.mean[i];
            }
            let mut q = 0.0f32;
            let mut k = 0;
            for i in 0..DIM {
                let mut y = 0.0f32;
                for dj in d.iter().take(i + 1) {
                    y += comp.whiten[k] * dj;
                    k += 1;
                }
                q += y * y;
            }
            let cost = comp.offset + 0.5 * q;
            if cost < best.1 {
                best = (index, cost);
            }
        }
        best
    }

    /// Negative log-likelihood of feature `x` under the best component.
    pub fn cost(&self, x: &Feature) -> f32 {
        self.best_component(x).1
    }
}

/// Orchard–Bouman: start with one cluster, split the one with the largest principal variance at its mean
/// along that axis, until there are `k` (or no cluster can be split).
fn split_clusters(samples: &[Feature], k: usize) -> Vec<u8> {
    let mut labels = vec![0u8; samples.len()];
    let mut clusters = 1usize;
    while clusters < k {
        let mut moments = vec![Moments::default(); clusters];
        for (s, &l) in samples.iter().zip(&labels) {
            moments[l as usize].add(s);
        }
        let mut widest = None;
        for (i, m) in moments.iter().enumerate() {
            if m.n < 2.0 {
                continue;
            }
            let (axis, variance) = principal_axis(&m.covariance());
            let spread = variance - VARIANCE_FLOOR;
            if spread > 1e-6 && widest.is_none_or(|(_, _, _, v)| spread > v) {
                widest = Some((i, axis, m.mean(), spread));
            }
        }
        let Some((split, axis, mean, _)) = widest else {
            break;
        };
        let project = |x: &Feature| -> f64 { (0..DIM).map(|i| axis[i] * f64::from(x[i])).sum() };
        let threshold: f64 = (0..DIM).map(|i| axis[i] * mean[i]).sum();
        let mut moved = 0usize;
        for (s, l) in samples.iter().zip(labels.iter_mut()) {
            if *l as usize == split && project(s) > threshold {
                *l = clusters as u8;
                moved += 1;
            }
        }
        if moved == 0 {
            break;
        }
        clusters += 1;
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feature(c: [f32; 3]) -> Feature {
        c
    }

    #[test]
    fn two_colour_clusters_are_told_apart() {
        let mut samples = Vec::new();
        for i in 0..200 {
            let j = (i % 7) as f32;
            samples.push(feature([200.0 + j, 30.0 - j, 40.0]));
            samples.push(feature([20.0, 90.0 + j, 210.0 - j]));
        }
        let gmm = Gmm::fit(&samples, 2).unwrap();
        let near = gmm.cost(&feature([203.0, 27.0, 40.0]));
        let far = gmm.cost(&feature([120.0, 200.0, 20.0]));
        assert!(near < far - 50.0, "{near} vs {far}");
        assert!(Gmm::fit(&[], 3).is_none());
    }

    #[test]
    fn a_single_flat_colour_still_fits() {
        let gmm = Gmm::fit(&[feature([10.0, 10.0, 10.0]); 50], 5).unwrap();
        let at = gmm.cost(&feature([10.0, 10.0, 10.0]));
        assert!(at.is_finite());
        assert!(at < gmm.cost(&feature([40.0, 10.0, 10.0])));
    }

    #[test]
    fn the_whitened_form_is_the_mahalanobis_distance() {
        // One component from a spread along the first axis only: its variance there is known exactly.
        let samples: Vec<Feature> = (0..100)
            .map(|i| {
                let x = if i % 2 == 0 { 10.0 } else { -10.0 };
                [x, 0.0, 0.0]
            })
            .collect();
        let gmm = Gmm::fit(&samples, 1).unwrap();
        let base = gmm.cost(&[0.0; DIM]);
        // Variance 100 + floor 4 along axis 0, the floor alone elsewhere.
        let along = gmm.cost(&[10.0, 0.0, 0.0]) - base;
        let across = gmm.cost(&[0.0, 2.0, 0.0]) - base;
        assert!((along - 0.5 * 100.0 / 104.0).abs() < 1e-3, "{along}");
        assert!((across - 0.5).abs() < 1e-3, "{across}");
    }
}
