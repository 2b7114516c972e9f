//! `tuck eval`'s figures over episode summaries (the JSON `tuck run --json` prints): the job's rate (safe cover,
//! issue 27's definition, judged by the simulator), how often the robot's own verdict agrees with it, the
//! interference resolution by ground truth, and their 95% intervals.

use serde_json::Value as Json;

pub fn number(j: &Json) -> f64 {
    j.as_f64().unwrap_or(f64::NAN)
}

pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Success: the infant safely re-covered (the simulator's `safe_cover`; the paper's score is reported beside
/// it, never instead).
pub fn success(s: &Json) -> bool {
    s["safe_cover"] == true
}

/// Whether the robot's verdict (the run's status: success, or failure with its reason) matches the
/// simulator's. An errored run gave no verdict.
pub fn self_judged_right(s: &Json) -> Option<bool> {
    match s["status"].as_str()? {
        "success" => Some(success(s)),
        "failure" => Some(!success(s)),
        _ => None,
    }
}

/// The Wilson score interval (95 %) of `k` successes in `n`: what a rate measured on a few dozen
/// episodes can still be. Single pulls are close to chance (a grasp 0.1 mm away changes what is left
/// under a foot), so two strategies are only told apart when their intervals separate.
pub fn wilson95(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (z, n, p) = (1.96f64, n as f64, k as f64 / n as f64);
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / (1.0 + z * z / n);
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Interference resolution over some episodes, by ground truth: those with a limb on the quilt at the
/// start, how many of them end with none, and the actions per limb that was on it (all actions, and those
/// begun while a limb still lay on the quilt).
pub struct Resolution {
    pub episodes: usize,
    pub freed: usize,
    pub actions: f64,
    pub resolution_actions: f64,
    pub limbs: usize,
}

pub fn resolution<'a>(summaries: impl IntoIterator<Item = &'a Json>) -> Resolution {
    let count = |j: &Json| j.as_array().map_or(0, Vec::len);
    let mut r = Resolution {
        episodes: 0,
        freed: 0,
        actions: 0.0,
        resolution_actions: 0.0,
        limbs: 0,
    };
    for s in summaries {
        let initial = count(&s["interferences_initial"]);
        if initial == 0 {
            continue;
        }
        r.episodes += 1;
        r.freed += usize::from(count(&s["interferences_final"]) == 0);
        r.actions += number(&s["actions"]);
        r.resolution_actions += number(&s["resolution_actions"]);
        r.limbs += initial;
    }
    r
}

impl Resolution {
    pub fn per_limb(&self) -> f64 {
        self.ratio(self.actions)
    }

    pub fn resolution_per_limb(&self) -> f64 {
        self.ratio(self.resolution_actions)
    }

    fn ratio(&self, x: f64) -> f64 {
        if self.limbs == 0 {
            f64::NAN
        } else {
            x / self.limbs as f64
        }
    }
}

/// The job over some episodes: safe covers, the robot's verdicts that agree, face covered at any step,
/// spreading actions.
pub struct Job {
    pub episodes: usize,
    pub safe: usize,
    pub judged: usize,
    pub judged_right: usize,
    pub face_covered_any_step: usize,
    pub spreading_actions: Vec<f64>,
}

pub fn job<'a>(summaries: impl IntoIterator<Item = &'a Json>) -> Job {
    let mut j = Job {
        episodes: 0,
        safe: 0,
        judged: 0,
        judged_right: 0,
        face_covered_any_step: 0,
        spreading_actions: Vec::new(),
    };
    for s in summaries {
        j.episodes += 1;
        j.safe += usize::from(success(s));
        if let Some(right) = self_judged_right(s) {
            j.judged += 1;
            j.judged_right += usize::from(right);
        }
        j.face_covered_any_step += usize::from(s["face_covered_any_step"] == true);
        j.spreading_actions.push(number(&s["spreading_actions"]));
    }
    j
}

impl Job {
    pub fn rate(&self) -> f64 {
        self.safe as f64 / self.episodes.max(1) as f64
    }

    /// `None` when no run gave a verdict.
    pub fn agreement(&self) -> Option<f64> {
        (self.judged > 0).then(|| self.judged_right as f64 / self.judged as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_wilson_interval_brackets_the_rate_and_narrows_with_more_episodes() {
        let (lo, hi) = wilson95(82, 100);
        assert!(lo < 0.82 && 0.82 < hi, "{lo} {hi}");
        assert!(
            (lo - 0.733).abs() < 0.005 && (hi - 0.883).abs() < 0.005,
            "{lo} {hi}"
        );
        let (lo4, hi4) = wilson95(328, 400);
        assert!(hi4 - lo4 < (hi - lo) * 0.6);
        assert_eq!(wilson95(0, 0), (0.0, 1.0));
        let (lo0, hi0) = wilson95(0, 10);
        let (lo10, hi10) = wilson95(10, 10);
        assert!(lo0.abs() < 1e-12 && (hi10 - 1.0).abs() < 1e-12);
        assert!(
            hi0 > 0.2 && lo10 < 0.8,
            "none or all of 10 still leaves room: {hi0} {lo10}"
        );
    }

    #[test]
    fn resolution_counts_only_episodes_that_started_with_an_interference() {
        let rows = [
            json!({"interferences_initial": ["left_leg", "right_leg"], "interferences_final": [], "actions": 2, "resolution_actions": 2}),
            json!({"interferences_initial": ["left_arm"], "interferences_final": ["left_arm"], "actions": 3, "resolution_actions": 1}),
            json!({"interferences_initial": [], "interferences_final": [], "actions": 5, "resolution_actions": 0}),
        ];
        let r = resolution(&rows);
        assert_eq!((r.episodes, r.freed, r.limbs), (2, 1, 3));
        assert!((r.per_limb() - 5.0 / 3.0).abs() < 1e-12);
        assert!((r.resolution_per_limb() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn success_is_safe_cover_and_the_robots_verdict_is_scored_against_it() {
        let rows = [
            json!({"status": "success", "safe_cover": true, "score": 90.0, "spreading_actions": 2}),
            // A finished run is not a job done: the robot said success, the simulator disagrees.
            json!({"status": "success", "safe_cover": false, "score": 100.0, "spreading_actions": 3}),
            json!({"status": "failure", "safe_cover": false, "face_covered_any_step": true, "spreading_actions": 1}),
            json!({"status": "error", "safe_cover": false, "spreading_actions": 0}),
        ];
        let j = job(&rows);
        assert_eq!((j.episodes, j.safe, j.judged, j.judged_right), (4, 1, 3, 2));
        assert_eq!(j.face_covered_any_step, 1);
        assert!((j.rate() - 0.25).abs() < 1e-12);
        assert!((j.agreement().unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert!((mean(&j.spreading_actions) - 1.5).abs() < 1e-12);
    }
}
