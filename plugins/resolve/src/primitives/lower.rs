//! The lower-limb primitives: the quilt pulled out from under a leg (or both legs at once) the way the
//! least quilt lies behind it.

use super::*;

/// The lower-limb primitive: two pulls, one on each side of the leg where it lies on the quilt, along the
/// leg toward the toes.
pub fn lower_limb(
    view: &View,
    limb: &Interference,
    p: &PrimitiveParams,
) -> Result<Vec<Manipulation>, PrimitiveError> {
    let points: Vec<Vector2<f64>> = limb
        .points
        .iter()
        .filter_map(|q| world_of(view, [f64::from(q[0]), f64::from(q[1])]).ok())
        .collect();
    if points.is_empty() {
        return Err(PrimitiveError::NoLimbPoint(limb.limb));
    }
    let feet = feet_direction(view, p.min_score)?;
    let (knee, ankle) = match limb.limb {
        Limb::LeftLeg => (13, 15),
        _ => (14, 16),
    };
    // Along the leg when knee and ankle are both seen and the leg is not folded back; else along the body.
    let along = match (
        view.keypoints.seen(knee, p.min_score),
        view.keypoints.seen(ankle, p.min_score),
    ) {
        (Some(k), Some(a)) => {
            let d = world_of(view, a)? - world_of(view, k)?;
            if d.norm() > 0.03 && d.normalize().dot(&feet) > 0.3 {
                d.normalize()
            } else {
                feet
            }
        }
        _ => feet,
    };
    let side = Vector2::new(-along.y, along.x);
    // Beside the shin, where the leg's weight holds the quilt: between knee and ankle, using the model's
    // guesses for whichever is hidden; the visible points' centre when it has none.
    let guess = |k| guessed(view, k);
    let anchor = match (guess(knee), guess(ankle)) {
        (Some(k), Some(a)) => (k + a) / 2.0,
        _ => points.iter().sum::<Vector2<f64>>() / points.len() as f64,
    };
    let pull = match p.pull {
        LegPull::Auto => return pull_clear(view, &[limb], p, &feet, None),
        LegPull::Toes => along,
        LegPull::Head => -along,
        LegPull::Outward => {
            // Away from the midline: the side of the leg away from the nose's line along the body.
            let nose = guessed(view, 0).unwrap_or(anchor);
            let off = (anchor - nose) - feet * (anchor - nose).dot(&feet);
            if off.dot(&side) >= 0.0 {
                side
            } else {
                -side
            }
        }
    };
    let mut out = Vec::new();
    for sign in [-1.0, 1.0] {
        let spot = anchor + side * (sign * p.side_offset_m);
        let grasp = quilt_near(view, spot, &[limb], p.inset_px)
            .ok_or(PrimitiveError::NoQuilt(limb.limb))?;
        out.push(manipulation(
            grasp,
            clipped(view, grasp, pull, p.pull_m),
            p.leg_lift_m,
            p,
        ));
    }
    Ok(out)
}

/// How far the quilt reaches behind the limb, pixels: from each limb pixel, back against image direction
/// `e`, across quilt (and limb) pixels to the quilt's edge — the largest of these. Pulling the quilt
/// along `e` by that much brings its trailing edge out from under the whole limb. Gaps of a few pixels
/// in the quilt mask (its pattern, a fold's shadow) do not end the quilt.
pub(crate) fn quilt_behind_px(
    view: &View,
    pixels: &[(i64, i64)],
    limb_set: &[bool],
    e: (f64, f64),
) -> f64 {
    let (w, h) = (view.quilt.width as i64, view.quilt.height as i64);
    let on = |x: f64, y: f64| {
        let (x, y) = (x.floor() as i64, y.floor() as i64);
        // Beyond the image the quilt's edge is unseen: assume it goes on rather than ends there.
        if x < 0 || y < 0 || x >= w || y >= h {
            return true;
        }
        let i = (y * w + x) as usize;
        view.quilt.data.get(i) == Some(&1) || limb_set[i]
    };
    let mut worst = 0.0f64;
    for &(x, y) in pixels.iter().step_by(2) {
        let (mut last, mut gap) = (0usize, 0usize);
        for k in 1..2000usize {
            let (qx, qy) = (
                x as f64 + 0.5 - e.0 * k as f64,
                y as f64 + 0.5 - e.1 * k as f64,
            );
            if on(qx, qy) {
                last = k;
                gap = 0;
            } else {
                gap += 1;
                if gap > 4 {
                    break;
                }
            }
        }
        worst = worst.max(last as f64);
    }
    worst
}

/// The lower-limb primitive, `Auto`: the paper grasps "the cloth nearest to the interference and moves it
/// vertically". In the simulator a leg lying on the quilt holds the cloth under it by friction, and the
/// leg does not move: the interference is gone only once the quilt's trailing edge has slid out from under
/// the whole shin and foot. So the direction that works is the one with the least quilt behind the leg:
/// for every candidate direction the quilt lying behind the leg's pixels (back to the quilt's edge) is
/// measured in the image, and the pull goes the way where that is shortest (a headward pull counts
/// longer: it moves the quilt toward the face; one that cannot fit in the bed counts longer still). Both
/// grasps are in front of the leg in that direction — pulling, never pushing, the cloth out from under
/// it — and each travels the quilt behind the leg plus `margin_m`.
pub(crate) fn pull_clear(
    view: &View,
    limbs: &[&Interference],
    p: &PrimitiveParams,
    feet: &Vector2<f64>,
    only: Option<Vector2<f64>>,
) -> Result<Vec<Manipulation>, PrimitiveError> {
    let Some(first) = limbs.first() else {
        return Err(PrimitiveError::NoBodyAxis);
    };
    let pixels: Vec<(i64, i64)> = limbs.iter().flat_map(|l| limb_pixels(view, l, p)).collect();
    let world: Vec<Vector2<f64>> = pixels
        .iter()
        .step_by(3)
        .filter_map(|&(x, y)| world_of(view, [x as f64 + 0.5, y as f64 + 0.5]).ok())
        .collect();
    if world.is_empty() {
        return Err(PrimitiveError::NoLimbPoint(first.limb));
    }
    let centre = world.iter().sum::<Vector2<f64>>() / world.len() as f64;
    let ppm = px_per_m(view, centre);
    let (w, h) = (view.quilt.width as usize, view.quilt.height as usize);
    let mut limb_set = vec![false; w * h];
    for &(x, y) in &pixels {
        if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
            limb_set[y as usize * w + x as usize] = true;
        }
    }
    let image_dir = |d: Vector2<f64>| {
        let pix = |q: Vector2<f64>| {
            crate::geometry::world_to_pixel(view.camera, nalgebra::Point3::new(q.x, q.y, 0.0))
        };
        let (a, b) = (pix(centre)?, pix(centre + d * 0.05)?);
        let (du, dv) = (b.0 - a.0, b.1 - a.1);
        let n = (du * du + dv * dv).sqrt();
        (n > 1e-9).then(|| (du / n, dv / n))
    };
    // Grasp spots for pulling along d: in front of the limb when it lies across d (at a quarter and three
    // quarters of its width), beside it when it lies along d.
    let spots = |d: Vector2<f64>| {
        let side = Vector2::new(-d.y, d.x);
        let (mut lo, mut hi, mut back, mut lead) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for q in &world {
            let (a, s) = (q.dot(&d), q.dot(&side));
            lo = lo.min(s);
            hi = hi.max(s);
            back = back.min(a);
            lead = lead.max(a);
        }
        if p.grasps < 2 {
            // Kept on the bed: a grasp past its edge is refused by the safety envelope.
            let front = d * lead + side * ((lo + hi) / 2.0);
            vec![clipped(view, front, d, p.leg_ahead_m)]
        } else if hi - lo > 2.0 * p.side_offset_m {
            let at = lead + p.side_offset_m;
            [lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo)]
                .map(|s| d * at + side * s)
                .to_vec()
        } else {
            let at = (lead + back) / 2.0;
            [lo - p.side_offset_m, hi + p.side_offset_m]
                .map(|s| d * at + side * s)
                .to_vec()
        }
    };
    let face: Vec<Vector2<f64>> = (0..5).filter_map(|k| guessed(view, k)).collect();
    let mut best: Option<(f64, Vector2<f64>, f64)> = None;
    let directions: Vec<Vector2<f64>> = match only {
        Some(d) => vec![d],
        None => (0..16)
            .map(|k| {
                let angle = f64::from(k) * std::f64::consts::PI / 8.0;
                Vector2::new(angle.cos(), angle.sin())
            })
            .collect(),
    };
    for d in directions {
        // Never toward the head: the cloth dragged that way ends on the face.
        if d.dot(feet) < -MAX_HEADWARD {
            continue;
        }
        let Some(e) = image_dir(d) else { continue };
        let behind = quilt_behind_px(view, &pixels, &limb_set, e) / ppm;
        let length = behind + p.margin_m;
        // Each grasp spot with its release, clipped to the bed.
        let moves: Vec<(Vector2<f64>, Vector2<f64>)> = spots(d)
            .into_iter()
            .map(|s| (s, clipped(view, s, d, length)))
            .collect();
        let short: f64 = moves
            .iter()
            .map(|(s, r)| length - (r - s).norm())
            .fold(0.0, f64::max);
        let cramped = moves.iter().any(|(s, r)| (r - s).norm() < p.min_travel_m);
        let near_face = moves
            .iter()
            .any(|(_, r)| face.iter().any(|f| (r - f).norm() < p.face_clear_m));
        let cost = behind
            + p.head_penalty_m * (-d.dot(feet)).max(0.0)
            + 3.0 * short
            + if near_face { 10.0 } else { 0.0 }
            + if cramped { 5.0 } else { 0.0 };
        if best.is_none_or(|b| cost < b.0) {
            best = Some((cost, d, length));
        }
    }
    let (_, d, length) = best.ok_or(PrimitiveError::NoBodyAxis)?;
    spots(d)
        .iter()
        .map(|&spot| {
            let grasp = quilt_near(view, spot, limbs, p.inset_px)
                .ok_or(PrimitiveError::NoQuilt(first.limb))?;
            Ok(manipulation(
                grasp,
                clipped(view, grasp, d, length),
                p.leg_lift_m,
                p,
            ))
        })
        .collect()
}

/// Both legs at once (`pull: auto`): one pull that clears the quilt from under every leg given, the way
/// with the least quilt behind all of them. Freeing one leg at a time pulls the quilt sideways from under
/// the first only to leave it under (or folded over) the second, where it is easily missed.
pub fn lower_limbs_together(
    view: &View,
    legs: &[&Interference],
    p: &PrimitiveParams,
) -> Result<Vec<Manipulation>, PrimitiveError> {
    let feet = feet_direction(view, p.min_score)?;
    pull_clear(view, legs, p, &feet, None)
}
