//! What the ground-truth search examples share: replaying a run's pick-and-places (the body's frame is
//! `World::part_centre` and `World::feet_direction`).
// Each example is its own crate and uses only part of this.
#![allow(dead_code)]
use tuck_sim::backend::{pick_place, GRASP_RADIUS_M};
use tuck_sim::body::Part;
use tuck_sim::geometry::Shape;
use tuck_sim::world::World;

/// Applies pick-and-places given as `GX,GY,RX,RY,LIFT` (world metres), as a run executed them; exits
/// with a message on a malformed one.
pub fn replay<'a>(world: &mut World, steps: impl IntoIterator<Item = &'a String>) {
    for step in steps {
        let v: Vec<f32> = step.split(',').filter_map(|x| x.parse().ok()).collect();
        let [gx, gy, rx, ry, lift] = v[..] else {
            eprintln!("a pick-and-place is GX,GY,RX,RY,LIFT: {step}");
            std::process::exit(2);
        };
        if let Some(g) = world.grasp(gx, gy, GRASP_RADIUS_M) {
            world.run(pick_place(g, [rx, ry], lift, 0.3));
        }
    }
}

/// The pick-and-places a run executed (`GX,GY,RX,RY,LIFT`, world metres) before its first write of
/// `until_key` (recover.ron's spreading writes `loss` first): read from the run log in `run_dir`, each
/// `step K of N` log line executing step K of the plan written last. Exits with a message when the log
/// cannot be read.
pub fn executed_before(run_dir: &str, until_key: &str) -> Vec<String> {
    let fail = |why: String| -> ! {
        eprintln!("{run_dir}: {why}");
        std::process::exit(2);
    };
    let log = std::fs::read_dir(run_dir)
        .unwrap_or_else(|e| fail(e.to_string()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "jsonl"))
        .unwrap_or_else(|| fail("no run log (*.jsonl) here".into()));
    let text = std::fs::read_to_string(&log).unwrap_or_else(|e| fail(e.to_string()));
    let mut plan: Vec<serde_json::Value> = Vec::new();
    let mut steps = Vec::new();
    for line in text.lines() {
        let Ok(e) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        let key = e["key"].as_str().unwrap_or("");
        match e["event"].as_str() {
            Some("write") if key == until_key => break,
            Some("write") if e["value"]["Plan"].is_object() => {
                plan = e["value"]["Plan"]["steps"]
                    .as_array()
                    .cloned()
                    .unwrap_or_default();
            }
            Some("log") => {
                let msg = e["message"].as_str().unwrap_or("");
                let Some(k) = msg
                    .strip_prefix("step ")
                    .and_then(|m| m.split(" of ").next())
                    .and_then(|k| k.parse::<usize>().ok())
                else {
                    continue;
                };
                let Some(s) = plan.get(k.wrapping_sub(1)) else {
                    continue;
                };
                let (g, r) = (&s["grasp"]["World"], &s["release"]["World"]);
                if !(g.is_object() && r.is_object()) {
                    fail(format!("step {k} of a plan is not in world coordinates"));
                }
                steps.push(format!(
                    "{},{},{},{},{}",
                    g["x"], g["y"], r["x"], r["y"], s["lift_m"]
                ));
            }
            _ => {}
        }
    }
    steps
}

/// Points on the outline of both shins and feet, on the bed.
pub fn leg_points(world: &World) -> Vec<[f32; 2]> {
    [
        Part::LeftShin,
        Part::RightShin,
        Part::LeftFoot,
        Part::RightFoot,
    ]
    .iter()
    .flat_map(|&part| match world.body.shape(part) {
        Shape::Capsule { a, b, radius } => (0..=8)
            .flat_map(|k| {
                let t = k as f32 / 8.0;
                let c = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                let r = *radius;
                [
                    [c[0] - r, c[1]],
                    [c[0] + r, c[1]],
                    [c[0], c[1] - r],
                    [c[0], c[1] + r],
                ]
            })
            .collect::<Vec<_>>(),
        other => {
            let (lo, hi) = other.aabb();
            vec![
                [lo[0], lo[1]],
                [hi[0], hi[1]],
                [lo[0], hi[1]],
                [hi[0], lo[1]],
            ]
        }
    })
    .collect()
}

/// `to`, brought back along the way from `from` to stay `margin` metres inside the bed.
pub fn clip(world: &World, from: [f32; 2], to: [f32; 2], margin: f32) -> [f32; 2] {
    let ws = &world.workspace;
    let half = (ws.size / 2.0) as f32 - margin;
    let (cx, cy) = (ws.center_x as f32, ws.center_y as f32);
    let mut t: f32 = 1.0;
    for (i, c) in [(0, cx), (1, cy)] {
        let d = to[i] - from[i];
        if d.abs() < 1e-9 {
            continue;
        }
        let lim = if d > 0.0 { c + half } else { c - half };
        t = t.min(((lim - from[i]) / d).max(0.0));
    }
    [
        from[0] + t * (to[0] - from[0]),
        from[1] + t * (to[1] - from[1]),
    ]
}

/// The legs seen along a pull direction `d`: their band across it, their back and front along it, and the
/// quilt's trailing edge behind them within that band (world metres, along `d`).
pub struct Band {
    pub d: [f32; 2],
    pub side: [f32; 2],
    pub mid: f32,
    pub back: f32,
    pub lead: f32,
    pub trailing: f32,
}

impl Band {
    /// The quilt lying behind the legs along the direction.
    pub fn behind(&self) -> f32 {
        self.back - self.trailing
    }

    /// The point `along` the direction, on the band's middle line.
    pub fn at(&self, along: f32) -> [f32; 2] {
        [
            self.d[0] * along + self.side[0] * self.mid,
            self.d[1] * along + self.side[1] * self.mid,
        ]
    }
}

pub fn band(world: &World, legs: &[[f32; 2]], d: [f32; 2]) -> Band {
    let side = [-d[1], d[0]];
    let (mut lo, mut hi, mut back, mut lead) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    for &q in legs {
        lo = lo.min(dot(q, side));
        hi = hi.max(dot(q, side));
        back = back.min(dot(q, d));
        lead = lead.max(dot(q, d));
    }
    let trailing = world
        .cloth
        .pos
        .iter()
        .map(|p| [p[0], p[1]])
        .filter(|&p| (lo..=hi).contains(&dot(p, side)) && dot(p, d) < back)
        .map(|p| dot(p, d))
        .fold(back, f32::min);
    Band {
        d,
        side,
        mid: (lo + hi) / 2.0,
        back,
        lead,
        trailing,
    }
}

pub fn dot(p: [f32; 2], v: [f32; 2]) -> f32 {
    p[0] * v[0] + p[1] * v[1]
}

/// The 16 pull directions (`k` × 22.5°, world frame), without those leaning toward the head more than
/// `headward` (the cosine with the head direction, `-feet`).
pub fn pull_directions(feet: [f32; 2], headward: f32) -> Vec<(usize, [f32; 2])> {
    (0..16)
        .map(|k| {
            let a = k as f32 * std::f32::consts::PI / 8.0;
            (k, [a.cos(), a.sin()])
        })
        .filter(|&(_, d)| dot(d, feet) >= -headward)
        .collect()
}

/// `run(seed)` for seeds `first..first + seeds`, on two threads (even and odd), in seed order.
pub fn per_seed<T: Send>(first: u64, seeds: u64, run: impl Fn(u64) -> T + Sync) -> Vec<T> {
    let run = &run;
    let (even, odd) = std::thread::scope(|s| {
        let odd = s.spawn(move || {
            (1..seeds)
                .step_by(2)
                .map(|k| run(first + k))
                .collect::<Vec<_>>()
        });
        let even: Vec<T> = (0..seeds).step_by(2).map(|k| run(first + k)).collect();
        (even, odd.join().unwrap_or_default())
    });
    let mut out = Vec::with_capacity(even.len() + odd.len());
    let (mut e, mut o) = (even.into_iter(), odd.into_iter());
    loop {
        match (e.next(), o.next()) {
            (None, None) => break,
            (a, b) => out.extend(a.into_iter().chain(b)),
        }
    }
    out
}
