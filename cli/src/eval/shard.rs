//! Evaluations spread over machines: `--shard I/N` runs every N-th episode from the I-th, and each run
//! (sharded or not) leaves its episodes in `episodes.jsonl` and what it evaluated in `eval.json`;
//! `tuck eval merge DIR…` reads them back and writes the results one run of all the episodes would.

use super::{report, Episode, Strategy};
use serde_json::{json, Value as Json};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Shard `index` of `count` (0 ≤ index < count).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("`{s}`: write I/N with 0 ≤ I < N, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// Whether the episode at `job` (in the evaluation's fixed order) is this shard's.
    pub fn takes(&self, job: usize) -> bool {
        job % self.count == self.index
    }
}

const EPISODES: &str = "episodes.jsonl";
const HEADER: &str = "eval.json";

/// Writes `episodes.jsonl` (one episode a line) and `eval.json` (strategies, scenarios, shard) into `out`;
/// returns the episodes file.
pub(super) fn save(
    out: &Path,
    strategies: &[Strategy],
    scenarios: &[String],
    episodes: &[Episode],
    shard: Option<Shard>,
) -> Result<PathBuf, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let header = json!({
        "strategies": strategies.iter().map(|s| json!({
            "name": s.name, "ground_truth": s.ground_truth,
        })).collect::<Vec<_>>(),
        "scenarios": scenarios,
        "shard": shard.map(|s| json!({"index": s.index, "count": s.count})),
    });
    let mut lines = String::new();
    for e in episodes {
        lines.push_str(
            &json!({
                "strategy": e.strategy, "scenario": e.scenario, "seed": e.seed,
                "plan_s": e.plan_s, "summary": e.summary,
            })
            .to_string(),
        );
        lines.push('\n');
    }
    let write = |name: &str, text: &str| {
        let p = out.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
        Ok::<PathBuf, String>(p)
    };
    write(HEADER, &format!("{header}\n"))?;
    write(EPISODES, &lines)
}

fn read_json(path: &Path) -> Result<Json, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn episode(line: &str) -> Option<Episode> {
    let j: Json = serde_json::from_str(line).ok()?;
    Some(Episode {
        strategy: j["strategy"].as_str()?.to_string(),
        scenario: j["scenario"].as_str()?.to_string(),
        seed: j["seed"].as_u64()?,
        plan_s: j["plan_s"]
            .as_array()?
            .iter()
            .filter_map(Json::as_f64)
            .collect(),
        summary: j["summary"].clone(),
    })
}

/// One shard's folder, read back.
struct Part {
    strategies: Vec<Strategy>,
    scenarios: Vec<String>,
    episodes: Vec<Episode>,
}

fn read_part(dir: &Path) -> Result<Part, String> {
    let header = read_json(&dir.join(HEADER))
        .map_err(|e| format!("{e} (is {} a `tuck eval` output folder?)", dir.display()))?;
    let strategies = header["strategies"]
        .as_array()
        .ok_or_else(|| format!("{}: no strategies", dir.join(HEADER).display()))?
        .iter()
        .map(|s| Strategy {
            name: s["name"].as_str().unwrap_or_default().to_string(),
            tree: PathBuf::new(),
            overrides: Vec::new(),
            folder: String::new(),
            ground_truth: s["ground_truth"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|v| v.as_str().map(String::from))
                        .collect()
                })
                .unwrap_or_default(),
        })
        .collect();
    let scenarios = header["scenarios"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    let path = dir.join(EPISODES);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let episodes = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(k, l)| {
            episode(l).ok_or_else(|| format!("{}:{}: not an episode record", path.display(), k + 1))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Part {
        strategies,
        scenarios,
        episodes,
    })
}

/// `tuck eval merge`: the shards must have evaluated the same strategies on the same scenarios, and no
/// episode may appear twice.
pub fn merge(dirs: &[PathBuf], out: &Path, as_json: bool) -> Result<u8, String> {
    let mut parts = dirs.iter().map(|d| read_part(d).map(|p| (d, p)));
    let Some(first) = parts.next() else {
        return Err("merge needs at least one folder".into());
    };
    let (first_dir, mut all) = first?;
    let mut seen: BTreeSet<(String, String, u64)> = BTreeSet::new();
    let mut check_new = |dir: &Path, e: &Episode| {
        if seen.insert((e.strategy.clone(), e.scenario.clone(), e.seed)) {
            Ok(())
        } else {
            Err(format!(
                "{}: {} {} seed {} is in two of the folders (the same shard given twice?)",
                dir.display(),
                e.strategy,
                e.scenario,
                e.seed
            ))
        }
    };
    for e in &all.episodes {
        check_new(first_dir, e)?;
    }
    for part in parts {
        let (dir, part) = part?;
        if part.strategies != all.strategies || part.scenarios != all.scenarios {
            return Err(format!(
                "{} evaluated other strategies or scenarios than {}: shards of one evaluation only",
                dir.display(),
                first_dir.display()
            ));
        }
        for e in part.episodes {
            check_new(dir, &e)?;
            all.episodes.push(e);
        }
    }
    all.episodes.sort_by(|a, b| {
        (&a.strategy, &a.scenario, a.seed).cmp(&(&b.strategy, &b.scenario, b.seed))
    });
    save(out, &all.strategies, &all.scenarios, &all.episodes, None)?;
    report::write(out, &all.scenarios, &all.strategies, &all.episodes, as_json)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shard_is_i_of_n_and_the_shards_take_every_episode_once() {
        let shards: Vec<Shard> = (0..3).map(|i| format!("{i}/3").parse().unwrap()).collect();
        for job in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.takes(job)).count(), 1, "{job}");
        }
        for bad in ["3/3", "1/0", "a/2", "2", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn an_episode_survives_the_file() {
        let e = Episode {
            strategy: "recover/ga".into(),
            scenario: "left_arm".into(),
            seed: 9003,
            summary: json!({"status": "failure", "score": 81.5, "safe_cover_failed": ["arms"]}),
            plan_s: vec![1.25, 0.5],
        };
        let line = json!({
            "strategy": e.strategy, "scenario": e.scenario, "seed": e.seed,
            "plan_s": e.plan_s, "summary": e.summary,
        })
        .to_string();
        assert_eq!(episode(&line), Some(e));
        assert_eq!(episode("{\"strategy\": 3}"), None);
    }
}
