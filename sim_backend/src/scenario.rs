//! Scenarios: how an episode starts — where the quilt lies, how messy it is, which limbs lie on it. Each is a
//! RON file in `sim_backend/scenarios/`, compiled into the binary; `--scenario path.ron` loads another.

use serde::Deserialize;
use std::path::Path;
use tuck_api::Limb;

#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct QuiltPlacement {
    /// Centre of the dropped quilt (x, y), metres.
    pub center: (f32, f32),
    pub rotation_deg: f32,
    /// Uniform jitter of the centre by seed, ± metres.
    pub jitter_m: f32,
    /// Uniform jitter of the rotation by seed, ± degrees.
    pub jitter_deg: f32,
    /// Random short drags applied after the drop (an infant's kicks), before limbs are laid on the quilt.
    pub kicks: u32,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct Scenario {
    #[serde(skip)]
    pub name: String,
    pub description: String,
    pub quilt: QuiltPlacement,
    /// Limbs lying on top of the quilt.
    pub on_quilt: Vec<Limb>,
}

const BUILTIN: &[(&str, &str)] = &[
    ("none", include_str!("../scenarios/none.ron")),
    ("left_arm", include_str!("../scenarios/left_arm.ron")),
    ("right_arm", include_str!("../scenarios/right_arm.ron")),
    ("both_arms", include_str!("../scenarios/both_arms.ron")),
    ("left_foot", include_str!("../scenarios/left_foot.ron")),
    ("right_foot", include_str!("../scenarios/right_foot.ron")),
    ("both_feet", include_str!("../scenarios/both_feet.ron")),
    (
        "right_foot_left_arm",
        include_str!("../scenarios/right_foot_left_arm.ron"),
    ),
    ("all_limbs", include_str!("../scenarios/all_limbs.ron")),
];

/// The built-in scenario names, in a stable order.
pub fn names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(n, _)| *n).collect()
}

/// A built-in scenario by name, or a scenario file by path (anything ending in `.ron`).
pub fn load(name_or_path: &str) -> Result<Scenario, String> {
    if name_or_path.ends_with(".ron") {
        let text =
            std::fs::read_to_string(name_or_path).map_err(|e| format!("{name_or_path}: {e}"))?;
        let stem = Path::new(name_or_path)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("custom");
        return parse(stem, &text).map_err(|e| format!("{name_or_path}:{e}"));
    }
    let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) else {
        return Err(format!(
            "unknown scenario `{name_or_path}`; `tuck sim scenarios` lists them: {}",
            names().join(", ")
        ));
    };
    parse(name, text).map_err(|e| format!("scenarios/{name}.ron:{e}"))
}

/// Parses a scenario; an error starts with `line:col: ` (syntax) or a space (a value out of range), to follow
/// the file name.
fn parse(name: &str, text: &str) -> Result<Scenario, String> {
    let mut s: Scenario = ron::from_str(text)
        .map_err(|e| format!("{}:{}: {}", e.span.start.line, e.span.start.col, e.code))?;
    s.name = name.to_string();
    s.validate().map_err(|e| format!(" {e}"))?;
    Ok(s)
}

/// The most kicks a scenario may ask for (each is a simulated drag: this bounds the set-up time).
pub const MAX_KICKS: u32 = 20;

impl Scenario {
    /// Checks the numbers; the message names the field and what is allowed.
    pub fn validate(&self) -> Result<(), String> {
        let q = &self.quilt;
        let finite = [
            ("quilt.center.0", q.center.0),
            ("quilt.center.1", q.center.1),
            ("quilt.rotation_deg", q.rotation_deg),
        ];
        for (field, v) in finite {
            if !v.is_finite() || v.abs() > 1e3 {
                return Err(format!("{field} must be a finite number, got {v}"));
            }
        }
        for (field, v, max) in [
            ("quilt.jitter_m", q.jitter_m, 0.5),
            ("quilt.jitter_deg", q.jitter_deg, 180.0),
        ] {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(format!("{field} must be in 0..={max}, got {v}"));
            }
        }
        if q.kicks > MAX_KICKS {
            return Err(format!(
                "quilt.kicks must be at most {MAX_KICKS}, got {}",
                q.kicks
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_scenario_parses_and_the_papers_cases_are_there() {
        for name in names() {
            let s = load(name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.name, name);
        }
        assert_eq!(
            load("right_foot_left_arm").unwrap().on_quilt,
            vec![Limb::RightLeg, Limb::LeftArm]
        );
        assert_eq!(
            load("both_arms").unwrap().on_quilt,
            vec![Limb::LeftArm, Limb::RightArm]
        );
        assert!(load("none").unwrap().on_quilt.is_empty());
    }

    #[test]
    fn out_of_range_numbers_are_refused_by_name() {
        let text = |center: &str, kicks: u32| {
            format!("(description: \"d\", quilt: (center: ({center}), rotation_deg: 0.0, jitter_m: 0.0, jitter_deg: 0.0, kicks: {kicks}), on_quilt: [])")
        };
        assert!(parse("x", &text("NaN, 0.0", 0))
            .unwrap_err()
            .contains("quilt.center.0"));
        assert!(parse("x", &text("0.0, 0.0", 1000))
            .unwrap_err()
            .contains("quilt.kicks must be at most 20"));
        assert!(parse("x", &text("0.0, 0.0", 2)).is_ok());
    }

    #[test]
    fn errors_name_the_scenario_and_position() {
        assert!(load("nope")
            .unwrap_err()
            .contains("unknown scenario `nope`"));
        let e = parse(
            "x",
            "(description: \"d\", quilt: (center: (0.0, 0.0)), on_quilt: [])",
        )
        .unwrap_err();
        assert!(e.starts_with("1:"), "{e}");
    }
}
