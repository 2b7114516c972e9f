//! The `PlanResolution` node: the primitive for one detected interference, as a plan for `Execute`.

use crate::bookkeeping::Bookkeeping;
use crate::primitives::{lower_limbs_together, resolve, LegPull, PrimitiveParams, Scene};
use tuck_api::{
    Context, Interference, Limb, Manifest, Node, NodeError, NodeResult, NodeType, Params, Plan,
    Status, Ty, Value,
};

pub struct PlanResolution {
    params: PrimitiveParams,
    arms_first: bool,
    legs_union: bool,
    arms_together: bool,
    keep_seen: bool,
    keep_seen_min: f32,
    keep_seen_doubt_px: f64,
    retry_hidden: bool,
    retry_edge_px: f64,
    retry_shin_px: f64,
    /// Tries per limb, sightings, the episode's first list.
    book: Bookkeeping,
}

impl NodeType for PlanResolution {
    fn manifest() -> Manifest {
        let d = PrimitiveParams::default();
        Scene::inputs(
            Manifest::action(
                "PlanResolution",
                "the paper's primitive for one interference (upper limb: drag both sides of the arm downwards past its lowest point; lower limb: pull the quilt out from under the leg the way with the least quilt behind it)",
            )
            .input("interferences", Ty::Interferences, "RecognizeState's list"),
        )
        .output("plan", Ty::Plan, "the manipulations, world coordinates")
        .output("limb", Ty::Text, "the limb the plan frees")
        .output(
            "pending",
            Ty::Interferences,
            "with `keep_seen`: the limbs seen on the quilt and not yet resolved that this plan leaves (HasInterferences(also:) counts them)",
        )
        .output(
            "recheck",
            Ty::Interferences,
            "with `retry_hidden`: the limbs resolved with tries left, from their last sightings (HasInterferences(recheck:) counts one its keypoints then hide)",
        )
        .output(
            "given_up",
            Ty::List,
            "the limbs given up after `max_tries` resolutions (names); HasInterferences(except:) skips them",
        )
        .param(
            "side_offset_m",
            d.side_offset_m,
            "grasps this far to each side of the limb",
        )
        .range(0.01, 0.3)
        .param(
            "overshoot_m",
            d.overshoot_m,
            "arms: release this far past the arm's lowest point",
        )
        .range(0.0, 0.5)
        .param("pull_m", d.pull_m, "legs: pull the quilt this far along the leg")
        .range(0.02, 0.6)
        .param(
            "pull",
            "auto",
            "legs: auto (the way with the least quilt behind the leg), along the leg past the toes, toward the head, or outward",
        )
        .choices(&["auto", "toes", "head", "outward"])
        .param("margin_m", d.margin_m, "legs, auto: pull this far past the quilt behind the leg")
        .range(0.0, 0.4)
        .param(
            "head_penalty_m",
            d.head_penalty_m,
            "legs, auto: a headward pull counts this much longer (negative: shorter) per unit of its headward component",
        )
        .range(-1.0, 1.0)
        .param("grasps", d.grasps as i64, "legs, auto: one grasp in front of the leg, or two")
        .range(1.0, 2.0)
        .param(
            "leg_ahead_m",
            d.leg_ahead_m,
            "legs, auto, one grasp: the grasp lies this far in front of the legs along the pull, metres",
        )
        .range(0.0, 0.3)
        .param(
            "min_travel_m",
            d.min_travel_m,
            "legs, auto: a direction whose pull the bed's edge cuts below this, metres, is taken only when no other is left",
        )
        .range(0.0, 0.3)
        .param(
            "arm_grasps",
            d.arm_grasps as i64,
            "arms: two drags, one each side of the arm (the paper's), or one in front of its lowest point as long as the quilt behind it plus margin_m",
        )
        .range(1.0, 2.0)
        .param("lift_m", d.lift_m, "arms: gripper altitude while moving, metres")
        .range(0.02, 0.4)
        .param("leg_lift_m", d.leg_lift_m, "legs: gripper altitude while moving, metres")
        .range(0.02, 0.4)
        .param("speed_mps", d.speed_mps, "gripper speed")
        .range(0.05, 1.0)
        .param(
            "first",
            "legs",
            "which limbs to free first: legs (an arm's drag toward the feet folds the quilt over a leg still on it, which then goes unseen) or arms",
        )
        .choices(&["legs", "arms"])
        .param(
            "max_tries",
            2i64,
            "resolutions planned for one limb before it is given up (a limb still seen after two is mostly a false alarm beside the moved quilt, or held by a fold no pull has freed)",
        )
        .range(1.0, 10.0)
        .param(
            "max_tries_new",
            2i64,
            "the same for a limb first seen on the quilt after a resolution moved it, mostly a leg the moved quilt now lies beside (1: resolution alone frees 47 of 64 at 1.89 actions per limb instead of 48 at 2.11)",
        )
        .range(1.0, 10.0)
        .param(
            "legs_union",
            false,
            "legs, auto: a pull for one leg also clears the other leg, when that one has been seen on the quilt before (its pixels join the pull's, so the pull does not drag the quilt toward it); its tries are not counted",
        )
        .param(
            "arms_together",
            false,
            "when both arms lie on the quilt, one plan drags it from under both (each arm's drags, one after the other)",
        )
        .param(
            "keep_seen",
            false,
            "a limb seen on the quilt stays to be resolved, from its last sighting, until a plan has been made for it, even when it drops out of view (another limb's pull moved the quilt beside it)",
        )
        .param(
            "keep_seen_min",
            0.0,
            "with `keep_seen`: only a sighting whose envelopment (0..1) is at least this is kept; a limb barely inside the quilt's hull is mostly a false alarm, whose drag moves the quilt under a leg already freed",
        )
        .range(0.0, 1.0)
        .param(
            "keep_seen_doubt_px",
            0.0,
            "with `keep_seen`: an out-of-view sighting is kept only while the limb's keypoints hide it or its hand or foot lies within this many pixels of the quilt mask; a limb seen off the quilt, away from it, is taken as freed (another limb's pull freed it); 0 keeps every sighting",
        )
        .range(0.0, 50.0)
        .param(
            "retry_hidden",
            false,
            "a limb resolved before, with tries left, that its keypoints now hide (none seen at min_score) is resolved again from its last sighting: a pull that folds the quilt back over a leg it has not freed leaves it hidden, not seen free",
        )
        .param(
            "retry_edge_px",
            0.0,
            "with retry_hidden: also resolve again such a limb whose hand or foot keypoints lie within this many pixels of the quilt mask (the quilt's edge left just under its rim, which the recognition does not see); 0 turns it off",
        )
        .range(0.0, 50.0)
        .param(
            "retry_shin_px",
            0.0,
            "with retry_edge_px: also resolve again such a leg whose shin (knee to ankle) lies within this many pixels of the quilt mask (the quilt's edge left under the shin); 0 turns it off",
        )
        .range(0.0, 50.0)
    }

    fn create(p: &Params) -> Result<Self, NodeError> {
        Ok(PlanResolution {
            params: PrimitiveParams {
                side_offset_m: p.get("side_offset_m")?,
                overshoot_m: p.get("overshoot_m")?,
                pull_m: p.get("pull_m")?,
                pull: match p.get::<String>("pull")?.as_str() {
                    "head" => LegPull::Head,
                    "outward" => LegPull::Outward,
                    "auto" => LegPull::Auto,
                    _ => LegPull::Toes,
                },
                lift_m: p.get("lift_m")?,
                leg_lift_m: p.get("leg_lift_m")?,
                margin_m: p.get("margin_m")?,
                head_penalty_m: p.get("head_penalty_m")?,
                grasps: p.get::<i64>("grasps")?.clamp(1, 2) as usize,
                leg_ahead_m: p.get("leg_ahead_m")?,
                min_travel_m: p.get("min_travel_m")?,
                arm_grasps: p.get::<i64>("arm_grasps")?.clamp(1, 2) as usize,
                speed_mps: p.get("speed_mps")?,
                ..PrimitiveParams::default()
            },
            arms_first: p.get::<String>("first")? == "arms",
            legs_union: p.get("legs_union")?,
            arms_together: p.get("arms_together")?,
            keep_seen: p.get("keep_seen")?,
            keep_seen_min: p.get::<f64>("keep_seen_min")? as f32,
            keep_seen_doubt_px: p.get("keep_seen_doubt_px")?,
            retry_hidden: p.get("retry_hidden")?,
            retry_edge_px: p.get("retry_edge_px")?,
            retry_shin_px: p.get("retry_shin_px")?,
            book: Bookkeeping::new(
                p.get::<i64>("max_tries")?.clamp(1, 10) as usize,
                p.get::<i64>("max_tries_new")?.clamp(1, 10) as usize,
            ),
        })
    }
}

impl Node for PlanResolution {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let mut list: Vec<Interference> = ctx.input("interferences")?;
        self.book.saw(&list);
        // The keypoints and the quilt, read once for both doubt tests that need them.
        let doubt_kept = self.keep_seen && self.keep_seen_doubt_px > 0.0;
        let kp: Option<tuck_api::Keypoints> = if doubt_kept || self.retry_hidden {
            Some(ctx.input("keypoints")?)
        } else {
            None
        };
        let quilt: Option<tuck_api::Mask> =
            if doubt_kept || (self.retry_hidden && self.retry_edge_px > 0.0) {
                Some(ctx.input("quilt_mask")?)
            } else {
                None
            };
        // With `keep_seen_doubt_px`, an out-of-view sighting stays only while its keypoints hide the
        // limb or its hand or foot is at the quilt's edge.
        let min_score = self.params.min_score;
        let doubted = |s: &Interference| match (doubt_kept, &kp, &quilt) {
            (true, Some(kp), Some(quilt)) => kp.doubts_freed(
                s.limb,
                min_score,
                Some(tuck_api::QuiltEdge {
                    quilt,
                    end_px: self.keep_seen_doubt_px,
                    shin_px: 0.0,
                }),
            ),
            _ => true,
        };
        if self.keep_seen {
            // Out of view is not freed: a limb no plan has been made for lies where it was. Measured
            // (resolve_high_lift.ron, 128 episodes): 6 of the 23 episodes left unfreed had a limb seen on the
            // quilt at first and never resolved; another limb's pull had moved the quilt out of view.
            let unresolved: Vec<Interference> = self
                .book
                .untried_sightings(self.keep_seen_min)
                .filter(|s| !list.iter().any(|i| i.limb == s.limb))
                .filter(|s| doubted(s))
                .cloned()
                .collect();
            if !unresolved.is_empty() {
                let names: Vec<String> =
                    unresolved.iter().map(|i| format!("{:?}", i.limb)).collect();
                ctx.log(&format!(
                    "out of view, not yet resolved: {}",
                    names.join(", ")
                ));
            }
            list.extend(unresolved);
        }
        if let (true, Some(kp)) = (self.retry_hidden, &kp) {
            let edge = quilt
                .as_ref()
                .filter(|_| self.retry_edge_px > 0.0)
                .map(|q| tuck_api::QuiltEdge {
                    quilt: q,
                    end_px: self.retry_edge_px,
                    shin_px: self.retry_shin_px,
                });
            let hidden: Vec<Interference> = self
                .book
                .resolved_not_in(&list)
                .filter(|s| kp.doubts_freed(s.limb, min_score, edge))
                .cloned()
                .collect();
            let (hid, at_edge): (Vec<&Interference>, Vec<&Interference>) =
                hidden.iter().partition(|i| kp.hides(i.limb, min_score));
            for (what, limbs) in [
                ("hidden after its resolution", hid),
                (
                    "the quilt's edge still at its hand, foot or shin after its resolution",
                    at_edge,
                ),
            ] {
                if !limbs.is_empty() {
                    let names: Vec<String> =
                        limbs.iter().map(|i| format!("{:?}", i.limb)).collect();
                    ctx.log(&format!("{what}: {}", names.join(", ")));
                }
            }
            list.extend(hidden);
        }
        if list.is_empty() {
            ctx.log("no interference to resolve");
            return Ok(Status::Failure);
        }
        self.book.begin(&list);
        let (mut list, spent) = self.book.split_spent(list);
        if list.is_empty() {
            let spent: Vec<String> = spent.iter().map(|i| format!("{:?}", i.limb)).collect();
            ctx.log(&format!(
                "giving up on {}: its resolutions are spent",
                spent.join(", ")
            ));
            return Ok(Status::Failure);
        }
        if self.arms_first {
            list.sort_by_key(|i| !i.limb.is_upper());
        } else {
            list.sort_by_key(|i| i.limb.is_upper());
        }
        let scene = Scene::read(ctx)?;
        let view = scene.view();
        let target = &list[0];
        let mut legs: Vec<&Interference> = list.iter().filter(|i| !i.limb.is_upper()).collect();
        let listed_legs: Vec<Limb> = legs.iter().map(|l| l.limb).collect();
        // The other leg as the camera sees it now, not as its old mask had it.
        let legs_in_one_pull = !target.limb.is_upper() && self.params.pull == LegPull::Auto;
        let other_leg: Option<Interference> =
            (self.legs_union && legs_in_one_pull && legs.len() == 1)
                .then(|| {
                    self.book.other_leg(target.limb).map(|s| Interference {
                        mask: None,
                        ..s.clone()
                    })
                })
                .flatten();
        if let Some(other) = &other_leg {
            ctx.log(&format!(
                "the pull also clears {:?}, seen on the quilt before",
                other.limb
            ));
            legs.push(other);
        }
        let together = legs_in_one_pull && legs.len() > 1;
        let arms: Vec<&Interference> = list.iter().filter(|i| i.limb.is_upper()).collect();
        let arms_together = self.arms_together && target.limb.is_upper() && arms.len() > 1;
        let params = self.params.clone();
        let planned = if together {
            lower_limbs_together(&view, &legs, &params)
        } else if arms_together {
            arms.iter()
                .map(|arm| resolve(&view, arm, &params))
                .collect::<Result<Vec<_>, _>>()
                .map(|plans| plans.concat())
        } else {
            resolve(&view, target, &params)
        };
        let planned_for: Vec<Limb> = if together {
            listed_legs
        } else if arms_together {
            arms.iter().map(|l| l.limb).collect()
        } else {
            vec![target.limb]
        };
        let freed = planned_for
            .iter()
            .map(|l| format!("{l:?}"))
            .collect::<Vec<_>>()
            .join("+");
        self.book.planned(&planned_for);
        // Written every time, so the loop's condition sees the limbs this plan uses up.
        let given_up = self
            .book
            .given_up()
            .iter()
            .map(|l| Value::Text(format!("{l:?}")))
            .collect();
        ctx.output("given_up", Value::List(given_up))?;
        let pending: Vec<Interference> = if self.keep_seen {
            // Unfiltered: the loop's condition judges them on the next frame (HasInterferences'
            // `also_doubt_px`).
            self.book
                .untried_sightings(self.keep_seen_min)
                .cloned()
                .collect()
        } else {
            Vec::new()
        };
        ctx.output("pending", Value::Interferences(pending))?;
        let recheck: Vec<Interference> = if self.retry_hidden {
            self.book.recheck()
        } else {
            Vec::new()
        };
        ctx.output("recheck", Value::Interferences(recheck))?;
        match planned {
            Ok(steps) => {
                ctx.log(&format!("{freed}: {} manipulations", steps.len()));
                ctx.output("plan", Value::Plan(Plan { steps }))?;
                ctx.output("limb", Value::Text(freed))?;
                Ok(Status::Success)
            }
            Err(e) => {
                ctx.log(&format!("{:?}: {e}", target.limb));
                Ok(Status::Failure)
            }
        }
    }
}
