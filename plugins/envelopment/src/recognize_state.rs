//! `RecognizeState`: the paper's recognition on one frame, with the segmentation model the tree names.

use crate::recognize::{check_report, recognize, RecognizeError, RecognizeParams};
use std::collections::BTreeMap;
use tuck_api::{
    Context, DepthImage, Keypoint, Keypoints, Manifest, Node, NodeError, NodeResult, NodeType,
    Params, RgbImage, Status, Ty, Value,
};
use tuck_api::{Models, SegmentModel};
use tuck_segment::{Frame, Segmenter};

pub struct RecognizeState {
    segmenter: Box<dyn SegmentModel>,
    params: RecognizeParams,
    /// The segmenter reads ground truth (segment.sim) or `from_truth` is set: only then is `truth` read.
    reads_truth: bool,
}

impl RecognizeState {
    pub const RGB: &'static str = "rgb";
    pub const DEPTH: &'static str = "depth";
    pub const TRUTH: &'static str = "truth";
    pub const KEYPOINTS: &'static str = "keypoints";
    pub const INFANT_MASK: &'static str = "infant_mask";
    pub const QUILT_MASK: &'static str = "quilt_mask";
    pub const QUILT_POINTS: &'static str = "quilt_points";
    pub const INTERFERENCES: &'static str = "interferences";
}

fn as_keypoints(points: &[[f64; 2]]) -> Keypoints {
    Keypoints {
        points: points
            .iter()
            .map(|p| Keypoint {
                x: p[0] as f32,
                y: p[1] as f32,
                score: 1.0,
            })
            .collect(),
    }
}

impl NodeType for RecognizeState {
    fn manifest() -> Manifest {
        let d = RecognizeParams::default();
        Segmenter::declare(
            Manifest::action(
                "RecognizeState",
                "the paper's recognition: infant and quilt masks, and the limbs lying on the quilt",
            )
            .input(Self::RGB, Ty::Rgb, "camera image")
            .optional_input(Self::DEPTH, Ty::Depth, "depth image (a segmentation cue)")
            .optional_input(Self::TRUTH, Ty::Map, "Observe's ground truth (segment.sim and from_truth only)")
            .input(Self::KEYPOINTS, Ty::Keypoints, "the infant's keypoints")
            .output(Self::INFANT_MASK, Ty::Mask, "the infant")
            .output(Self::QUILT_MASK, Ty::Mask, "the quilt")
            .output(
                Self::QUILT_POINTS,
                Ty::Keypoints,
                "the quilt prompt points off the infant (P_out)",
            )
            .output(
                Self::INTERFERENCES,
                Ty::Interferences,
                "limbs on the quilt, with masks, envelopment and lowest point",
            ),
        )
        .param(
            "interval_px",
            d.interval_px,
            "spacing of the quilt prompt points down the body axis, pixels",
        )
        .range(1.0, 200.0)
        .param(
            "envelopment_threshold",
            d.envelopment_threshold,
            "without depth: a limb interferes when the quilt's hull encloses this share of it",
        )
        .range(0.0, 1.0)
        .param(
            "limb_radius_px",
            d.limb_radius_px,
            "keypoints widened into a limb outline by this radius, pixels",
        )
        .range(1.0, 100.0)
        .param(
            "min_score",
            f64::from(d.min_score),
            "keypoints scored lower are not seen",
        )
        .range(0.0, 1.0)
        .param(
            "min_support",
            d.min_support,
            "without depth: share of quilt around a limb (not counting the infant) for it to lie on the quilt; 0: off",
        )
        .range(0.0, 1.0)
        .param(
            "depth_envelopment_threshold",
            d.depth_envelopment_threshold,
            "with depth: the hull share that makes a limb a candidate (depth then decides)",
        )
        .range(0.0, 1.0)
        .param(
            "min_lift_m",
            d.min_lift_m,
            "with depth: a limb lies on the quilt when it stands this high above the quilt around it",
        )
        .range(0.0, 0.5)
        .param(
            "min_quilt_height_m",
            d.min_quilt_height_m,
            "with depth: quilt prompt points lower than this above the mattress are dropped",
        )
        .range(0.0, 0.1)
        .param(
            "depth_min_support",
            d.depth_min_support,
            "with depth: share of quilt around a limb (not counting the infant) for it to lie on the quilt",
        )
        .range(0.0, 1.0)
        .param(
            "both_sides",
            d.both_sides,
            "with depth: a limb lies on the quilt only with quilt on two opposite sides of it somewhere along it",
        )
        .param(
            "depth_overrides_inside",
            d.depth_overrides_inside,
            "with depth: a limb whose points all lie inside the quilt mask is still checked (depth decides)",
        )
        .param(
            "edge_contact_m",
            d.edge_contact_m,
            "with depth: a limb also interferes where the quilt touches its outline at most this high above the mattress (its edge tucked under the limb's side); 0 turns it off",
        )
        .range(0.0, 0.1)
        .param(
            "edge_contact_samples",
            d.edge_contact_samples as i64,
            "with depth: places along the limb (every limb_radius_px) that must show such a touch",
        )
        .range(1.0, 64.0)
        .param(
            "emerging_min",
            d.emerging_min,
            "with depth: a limb also interferes when its elbow or knee is hidden but its wrist or ankle is seen with at least this hull envelopment and quilt support (it comes out from under the quilt's edge onto it); 0 turns it off",
        )
        .range(0.0, 1.0)
        .param(
            "snap_px",
            d.snap_px,
            "with depth: the lift is also measured at the infant pixel standing highest within this many pixels of each limb point (a pose model's point beside a limb lying on the quilt); 0 turns it off",
        )
        .range(0.0, 64.0)
        .param(
            "island_px",
            d.island_px,
            "a part of the infant mask apart from the body and ringed by the quilt (a shin or forearm on the cloth whose thigh or upper arm runs under it) lists the limb whose points lie nearest it, within this many pixels; its pixels join the limb's mask; 0 turns it off",
        )
        .range(0.0, 200.0)
        .param(
            "hand_at_edge_px",
            d.hand_at_edge_px,
            "with depth: an arm whose wrist or hand keypoints lie within this many pixels of the quilt mask passes the hull test (an arm along the quilt's top edge); lift and support still decide; 0 turns it off",
        )
        .range(0.0, 50.0)
        .param(
            "from_truth",
            d.from_truth,
            "ablation, simulator only: list exactly the limbs the ground truth has on the quilt (needs `truth`), to measure what the recognition's errors cost",
        )
        .uses_ground_truth_when("from_truth")
        .param(
            "face_hidden_fallback",
            d.face_hidden_fallback,
            "when the quilt hides every face keypoint, prompt the infant with the body keypoints seen (none: an empty infant mask) and still find the quilt; off: fail (the paper's face prompt only)",
        )
    }

    /// Standalone (no runtime): tuck-segment's segmenters only.
    fn create(p: &Params) -> Result<Self, NodeError> {
        Self::create_with(p, &tuck_segment::segmenter::own_models()?)
    }

    fn create_with(p: &Params, models: &dyn Models) -> Result<Self, NodeError> {
        let (segmenter, segmenter_reads_truth) = Segmenter::named(p, models)?;
        let from_truth: bool = p.get("from_truth")?;
        Ok(RecognizeState {
            segmenter,
            reads_truth: segmenter_reads_truth || from_truth,
            params: RecognizeParams {
                interval_px: p.get("interval_px")?,
                envelopment_threshold: p.get("envelopment_threshold")?,
                limb_radius_px: p.get("limb_radius_px")?,
                min_score: p.get::<f64>("min_score")? as f32,
                min_support: p.get("min_support")?,
                depth_envelopment_threshold: p.get("depth_envelopment_threshold")?,
                min_lift_m: p.get("min_lift_m")?,
                min_quilt_height_m: p.get("min_quilt_height_m")?,
                depth_min_support: p.get("depth_min_support")?,
                both_sides: p.get("both_sides")?,
                depth_overrides_inside: p.get("depth_overrides_inside")?,
                edge_contact_m: p.get("edge_contact_m")?,
                edge_contact_samples: p.get::<i64>("edge_contact_samples")?.max(1) as usize,
                emerging_min: p.get("emerging_min")?,
                hand_at_edge_px: p.get("hand_at_edge_px")?,
                snap_px: p.get("snap_px")?,
                island_px: p.get("island_px")?,
                from_truth: p.get("from_truth")?,
                face_hidden_fallback: p.get("face_hidden_fallback")?,
            },
        })
    }
}

impl Node for RecognizeState {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let rgb: RgbImage = ctx.input(Self::RGB)?;
        let depth: Option<DepthImage> = ctx.optional_input(Self::DEPTH)?;
        let truth: Option<BTreeMap<String, Value>> = if self.reads_truth {
            ctx.optional_input(Self::TRUTH)?
        } else {
            None
        };
        let kp: Keypoints = ctx.input(Self::KEYPOINTS)?;
        let frame = Frame {
            rgb: &rgb,
            depth: depth.as_ref(),
            truth: truth.as_ref(),
        };
        let r = match recognize(&frame, &kp, self.segmenter.as_mut(), &self.params) {
            Ok(r) => r,
            // What the camera shows does not allow a recognition: the tree decides (observe again, stop).
            Err(e @ (RecognizeError::NoFace | RecognizeError::NoBodyAxis)) => {
                ctx.log(&e.to_string());
                return Ok(Status::Failure);
            }
            Err(e) => return Err(NodeError::Data(e.to_string())),
        };
        let names: Vec<String> = r
            .interferences
            .iter()
            .map(|i| format!("{:?}", i.limb))
            .collect();
        ctx.log(&format!(
            "checks: {}",
            serde_json::Value::Array(check_report(&r, &kp, self.params.min_score))
        ));
        ctx.log(&format!("interferences: {names:?}"));
        ctx.output(Self::INFANT_MASK, Value::Mask(r.infant))?;
        ctx.output(Self::QUILT_MASK, Value::Mask(r.quilt))?;
        ctx.output(Self::QUILT_POINTS, Value::Keypoints(as_keypoints(&r.p_out)))?;
        ctx.output(Self::INTERFERENCES, Value::Interferences(r.interferences))?;
        Ok(Status::Success)
    }
}
