//! What an evaluation reports, from its episodes (run here, or merged from shards): `results.csv`,
//! `results.md` (scenario × strategy), the two plots and the JSON summary line.

use super::figures::{job, mean, number, resolution, success, wilson95};
use super::{Episode, Strategy};
use serde_json::{json, Value as Json};
use std::fmt::Write as _;
use std::path::Path;

/// The footnote to †: which strategies read the simulator's ground truth, and through which nodes.
fn ground_truth_note(strategies: &[Strategy]) -> String {
    let marked: Vec<&Strategy> = strategies
        .iter()
        .filter(|s| !s.ground_truth.is_empty())
        .collect();
    if marked.is_empty() {
        return String::new();
    }
    let mut note = String::from(
        "\n† reads the simulator's ground truth, which no robot has (its figures are not a robot's):\n\n",
    );
    for st in marked {
        let _ = writeln!(note, "- {}: {}", st.name, st.ground_truth.join(", "));
    }
    note
}

/// Writes the results of `episodes` into `out`; the exit code is 0, or 2 when any episode ended in error
/// (the results are written all the same, the errors counted in them).
pub(super) fn write(
    out: &Path,
    scenarios: &[String],
    strategies: &[Strategy],
    episodes: &[Episode],
    as_json: bool,
) -> Result<u8, String> {
    // results.csv
    let mut csv = String::from(
        "strategy,scenario,seed,status,safe_cover,safe_cover_failed,score,face_covered,face_covered_any_step,actions,resolution_actions,spreading_actions,interferences_initial,interferences_final,wall_s,error\n",
    );
    for e in episodes {
        let s = &e.summary;
        let list = |j: &Json| {
            j.as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|v| v.as_str())
                        .collect::<Vec<_>>()
                        .join(" ")
                })
                .unwrap_or_default()
        };
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:?}",
            e.strategy,
            e.scenario,
            e.seed,
            s["status"].as_str().unwrap_or(""),
            s["safe_cover"],
            list(&s["safe_cover_failed"]),
            number(&s["score"]),
            s["face_covered"],
            s["face_covered_any_step"],
            s["actions"],
            s["resolution_actions"],
            s["spreading_actions"],
            list(&s["interferences_initial"]),
            list(&s["interferences_final"]),
            number(&s["wall_s"]),
            s["error"].as_str().unwrap_or("")
        );
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let write = |name: &str, text: &str| {
        let p = out.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))
    };
    write("results.csv", &csv)?;
    // results.md: scenario × strategy.
    let mut md = String::from(
        "Success means **safe cover** (the simulator's judgement: the quilt's top edge between the armpit and shoulder lines, nothing within 5 cm of the nose or mouth, the body below the armpits ≥ 90% covered, no limb on the quilt, the face covered at no observation; README, \"The job\"). The paper's score is beside it. Self-judged agreement: how often the robot's own verdict (the run's success or failure) matches it.\n\n| scenario | strategy | episodes | errors | safe cover | 95% interval | self-judged agreement | mean score | face covered at any step | resolution actions per limb | spreading actions | plan s |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for sc in scenarios {
        for st in strategies {
            let rows: Vec<&Episode> = episodes
                .iter()
                .filter(|e| &e.scenario == sc && e.strategy == st.name)
                .collect();
            let n = rows.len();
            let j = job(rows.iter().map(|e| &e.summary));
            let r = resolution(rows.iter().map(|e| &e.summary));
            let (lo, hi) = wilson95(j.safe, n);
            let errors = rows.iter().filter(|e| e.errored()).count();
            let _ = writeln!(
                md,
                "| {sc} | {} | {n} | {errors} | {}/{n} | {:.0}–{:.0}% | {} | {:.1} | {} | {} | {:.2} | {:.3} |",
                st.label(),
                j.safe,
                100.0 * lo,
                100.0 * hi,
                j.agreement()
                    .map_or("—".to_string(), |a| format!("{:.0}%", 100.0 * a)),
                mean(
                    &rows
                        .iter()
                        .map(|e| number(&e.summary["score"]))
                        .collect::<Vec<_>>()
                ),
                j.face_covered_any_step,
                if r.limbs == 0 {
                    "—".to_string()
                } else {
                    format!("{:.2}", r.resolution_per_limb())
                },
                mean(&j.spreading_actions),
                mean(
                    &rows
                        .iter()
                        .flat_map(|e| e.plan_s.iter().copied())
                        .collect::<Vec<_>>()
                ),
            );
        }
    }
    // Interference resolution by ground truth (episodes that started with a limb on the quilt).
    md.push_str("\n| scenario | strategy | episodes with interference | freed | freed 95% interval | actions per limb |\n|---|---|---|---|---|---|\n");
    for sc in scenarios.iter().map(Some).chain([None]) {
        for st in strategies {
            let r = resolution(
                episodes
                    .iter()
                    .filter(|e| e.strategy == st.name && sc.is_none_or(|sc| &e.scenario == sc))
                    .map(|e| &e.summary),
            );
            if r.episodes == 0 {
                continue;
            }
            let (lo, hi) = wilson95(r.freed, r.episodes);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {}/{} | {:.0}–{:.0}% | {:.2} |",
                sc.map_or("**all**", |s| s.as_str()),
                st.label(),
                r.episodes,
                r.freed,
                r.episodes,
                100.0 * lo,
                100.0 * hi,
                r.per_limb()
            );
        }
    }
    let errored: Vec<&Episode> = episodes.iter().filter(|e| e.errored()).collect();
    if !errored.is_empty() {
        let _ = writeln!(
            md,
            "\n**{} of {} episodes ended in error** (their scores are not results):\n\n| strategy | scenario | seed | error |\n|---|---|---|---|",
            errored.len(),
            episodes.len()
        );
        for e in &errored {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} |",
                e.strategy,
                e.scenario,
                e.seed,
                e.summary["error"]
                    .as_str()
                    .unwrap_or("")
                    .replace('|', "\\|")
                    .replace('\n', " ")
            );
        }
    }
    md.push_str(&ground_truth_note(strategies));
    md.push_str("\nPlots: `score_over_steps.png` (mean score after each action), `strategies.png` (mean final score); legend in the plot.\n");
    write("results.md", &md)?;
    // Plots.
    let mut curves = Vec::new();
    let mut bars = Vec::new();
    for st in strategies {
        let rows: Vec<&Episode> = episodes.iter().filter(|e| e.strategy == st.name).collect();
        let histories: Vec<Vec<f64>> = rows
            .iter()
            .map(|e| {
                e.summary["score_history"]
                    .as_array()
                    .map(|a| a.iter().map(number).collect())
                    .unwrap_or_default()
            })
            .collect();
        let len = histories.iter().map(Vec::len).max().unwrap_or(0);
        // An episode that stopped early keeps its last score for the later steps.
        let curve: Vec<f64> = (0..len)
            .map(|i| {
                mean(
                    &histories
                        .iter()
                        .filter(|h| !h.is_empty())
                        .map(|h| h[i.min(h.len() - 1)])
                        .collect::<Vec<_>>(),
                )
            })
            .collect();
        curves.push((st.name.clone(), curve));
        bars.push((
            st.name.clone(),
            mean(
                &rows
                    .iter()
                    .map(|e| number(&e.summary["score"]))
                    .collect::<Vec<_>>(),
            ),
        ));
    }
    super::plots::plot_score_over_steps(&out.join("score_over_steps.png"), &curves)?;
    super::plots::plot_strategies(&out.join("strategies.png"), &bars)?;
    let n = episodes.len();
    let successes = episodes.iter().filter(|e| success(&e.summary)).count();
    let r = resolution(episodes.iter().map(|e| &e.summary));
    let j = job(episodes.iter().map(|e| &e.summary));
    let (success_lo, success_hi) = wilson95(successes, n);
    let (freed_lo, freed_hi) = wilson95(r.freed, r.episodes);
    let summary = json!({
        "episodes": n,
        "success_rate": successes as f64 / n.max(1) as f64,
        "success_ci95": [success_lo, success_hi],
        "safe_cover_rate": j.rate(),
        "safe_cover_ci95": [success_lo, success_hi],
        "self_judged_agreement": j.agreement(),
        "face_covered_any_step": j.face_covered_any_step,
        "resolution_actions_per_limb": r.resolution_per_limb(),
        "spreading_actions_mean": mean(&j.spreading_actions),
        "interference_episodes": r.episodes,
        "freed_rate": r.freed as f64 / r.episodes.max(1) as f64,
        "freed_ci95": [freed_lo, freed_hi],
        "actions_per_limb": r.per_limb(),
        "mean_score": mean(&episodes.iter().map(|e| number(&e.summary["score"])).collect::<Vec<_>>()),
        "face_violations": episodes.iter().filter(|e| e.summary["face_covered"] == true).count(),
        "mean_actions": mean(&episodes.iter().map(|e| number(&e.summary["actions"])).collect::<Vec<_>>()),
        "mean_plan_s": mean(&episodes.iter().flat_map(|e| e.plan_s.iter().copied()).collect::<Vec<_>>()),
        "errors": errored.len(),
        "error_episodes": errored.iter().map(|e| json!({
            "strategy": e.strategy, "scenario": e.scenario, "seed": e.seed, "error": e.summary["error"],
        })).collect::<Vec<_>>(),
        "strategies": strategies.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        "out": out,
    });
    if !as_json {
        eprint!("{md}");
    }
    println!("{summary}");
    if errored.is_empty() {
        Ok(0)
    } else {
        eprintln!(
            "error: {} of {n} episodes ended in error; results.md lists them (first: {} {} seed {}: {})",
            errored.len(),
            errored[0].strategy,
            errored[0].scenario,
            errored[0].seed,
            errored[0].summary["error"].as_str().unwrap_or("")
        );
        Ok(2)
    }
}
