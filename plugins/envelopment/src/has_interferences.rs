//! `HasInterferences`: a condition on the recognition's result, so a tree can loop until no limb is left
//! on the quilt.

use tuck_api::{
    Context, Interference, Keypoints, Manifest, Mask, Node, NodeError, NodeResult, NodeType,
    Params, QuiltEdge, Status, Ty, Value,
};

/// Success while at least `min_count` interferences are listed.
pub struct HasInterferences {
    min_count: usize,
    min_score: f32,
    edge_px: f64,
    shin_px: f64,
    also_doubt_px: f64,
}

impl NodeType for HasInterferences {
    fn manifest() -> Manifest {
        Manifest::condition(
            "HasInterferences",
            "Success when the list holds at least `min_count` interferences",
        )
        .input(
            "interferences",
            Ty::Interferences,
            "RecognizeState's interferences",
        )
        .optional_input(
            "except",
            Ty::List,
            "limbs (names, as PlanResolution's `given_up`) not to count",
        )
        .optional_input(
            "also",
            Ty::Interferences,
            "further interferences to count, each limb once (PlanResolution's `pending`)",
        )
        .optional_input(
            "recheck",
            Ty::Interferences,
            "limbs to count when `keypoints` hides them (PlanResolution's `recheck`: resolved, tries left)",
        )
        .optional_input(
            "keypoints",
            Ty::Keypoints,
            "the infant's keypoints, for `recheck` and `also_doubt_px`",
        )
        .optional_input(
            "quilt_mask",
            Ty::Mask,
            "the quilt, for `recheck` with `edge_px` and for `also_doubt_px`",
        )
        .param("min_count", 1, "how many count as yes")
        .range(1.0, 4.0)
        .param(
            "min_score",
            0.5,
            "`recheck`: a limb none of whose keypoints is scored this high is hidden",
        )
        .range(0.0, 1.0)
        .param(
            "edge_px",
            0.0,
            "`recheck`: also count a limb whose hand or foot keypoints (seen) lie within this many pixels of `quilt_mask` (the quilt's edge left under its rim); 0 turns it off",
        )
        .range(0.0, 50.0)
        .param(
            "shin_px",
            0.0,
            "`recheck`, with `edge_px`: also count a leg whose shin (knee to ankle) lies within this many pixels of `quilt_mask`; 0 turns it off",
        )
        .range(0.0, 50.0)
        .param(
            "also_doubt_px",
            0.0,
            "`also`: count such a limb only while `keypoints` hide it or its hand or foot lies within this many pixels of `quilt_mask` (PlanResolution's `keep_seen_doubt_px`); 0 counts every one",
        )
        .range(0.0, 50.0)
    }

    fn create(p: &Params) -> Result<Self, NodeError> {
        Ok(HasInterferences {
            also_doubt_px: p.get("also_doubt_px")?,
            min_count: p.get::<i64>("min_count")? as usize,
            min_score: p.get::<f64>("min_score")? as f32,
            edge_px: p.get("edge_px")?,
            shin_px: p.get("shin_px")?,
        })
    }
}

impl Node for HasInterferences {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let mut list: Vec<Interference> = ctx.input("interferences")?;
        let mut also: Vec<Interference> = ctx.optional_input("also")?.unwrap_or_default();
        let recheck: Vec<Interference> = ctx.optional_input("recheck")?.unwrap_or_default();
        if self.also_doubt_px > 0.0 && !also.is_empty() {
            let kp: Keypoints = ctx.input("keypoints")?;
            let quilt: Mask = ctx.input("quilt_mask")?;
            let edge = QuiltEdge {
                quilt: &quilt,
                end_px: self.also_doubt_px,
                shin_px: 0.0,
            };
            also.retain(|a| kp.doubts_freed(a.limb, self.min_score, Some(edge)));
        }
        if !recheck.is_empty() {
            let kp: Keypoints = ctx.input("keypoints")?;
            let quilt: Option<Mask> = if self.edge_px > 0.0 {
                Some(ctx.input("quilt_mask")?)
            } else {
                None
            };
            let edge = quilt.as_ref().map(|q| QuiltEdge {
                quilt: q,
                end_px: self.edge_px,
                shin_px: self.shin_px,
            });
            also.extend(
                recheck
                    .into_iter()
                    .filter(|r| kp.doubts_freed(r.limb, self.min_score, edge)),
            );
        }
        for extra in also {
            if !list.iter().any(|i| i.limb == extra.limb) {
                list.push(extra);
            }
        }
        let except: Vec<Value> = ctx.optional_input("except")?.unwrap_or_default();
        list.retain(|i| !except.contains(&Value::Text(format!("{:?}", i.limb))));
        if list.len() < self.min_count {
            return Ok(Status::Failure);
        }
        let names: Vec<String> = list.iter().map(|i| format!("{:?}", i.limb)).collect();
        ctx.log(&format!("limbs counted on the quilt: {names:?}"));
        Ok(Status::Success)
    }
}
