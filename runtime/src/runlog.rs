//! The run log: a folder per run with an append-only `events.jsonl` (one JSON object per line, written and
//! flushed as it happens, so a crash loses nothing already written), image-like blackboard values as PNG files
//! beside it, and `summary.json` at the end.
//!
//! Lines: `{"t", "event": "start"|"tree"|"transition"|"write"|"fault"|"log"|"tick"|"end", ...}`. `tree`
//! lists every node's path in tree order (`nodes`), once the tree is built. A `transition`
//! carries `path`, `from` and `to` for every node, Sequence, Fallback and the decorators included; a `tick`
//! (only with [`RunLog::with_ticks`], `tuck run --log-ticks`) carries the tick's number and the root's
//! `status`, after that tick's transitions. A `write` carries `key`
//! and `type`, and either `value` (small values inline) or `file` (a PNG or JSON file in the folder). In
//! lists and maps, images are PNG files of their own, written `{"file": name}` where the value would be.
//! PNG encodings: Rgb as RGB8; Mask as 8-bit gray 0/255; Depth as 16-bit gray in millimetres (0 = none);
//! Grid as 8-bit gray, level × 8.

use crate::observer::{NodeState, Observer};
use serde_json::{json, Value as Json};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use tuck_api::{Value, GRID_SIZE};

/// Inline values up to this many bytes of JSON; larger ones go to a file.
const INLINE_LIMIT: usize = 2048;

pub struct RunLog {
    dir: PathBuf,
    events: File,
    files_written: usize,
    /// The first I/O error; later events are dropped rather than aborting the run.
    error: Option<String>,
    ticks: bool,
}

impl RunLog {
    /// Creates `dir` (and parents) and opens `events.jsonl` in it.
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let events = File::options()
            .create(true)
            .append(true)
            .open(dir.join("events.jsonl"))?;
        Ok(RunLog {
            dir: dir.to_path_buf(),
            events,
            files_written: 0,
            error: None,
            ticks: false,
        })
    }

    /// Also records each tick of the root (`tick` lines), so a run can be replayed tick by tick.
    pub fn with_ticks(mut self, on: bool) -> Self {
        self.ticks = on;
        self
    }

    /// A fresh folder under `root` named by the UTC time, e.g. `runs/2026-12-13T14-05-09Z`.
    pub fn fresh_dir(root: &Path) -> PathBuf {
        let stamp = utc_stamp(std::time::SystemTime::now());
        let mut dir = root.join(&stamp);
        let mut n = 2;
        while dir.exists() {
            dir = root.join(format!("{stamp}-{n}"));
            n += 1;
        }
        dir
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Appends one event line and flushes it.
    pub fn line(&mut self, t: f64, event: &str, mut fields: Json) {
        if self.error.is_some() {
            return;
        }
        if let Json::Object(map) = &mut fields {
            map.insert("t".into(), json!(round_us(t)));
            map.insert("event".into(), json!(event));
        }
        let mut text = fields.to_string();
        text.push('\n');
        if let Err(e) = self
            .events
            .write_all(text.as_bytes())
            .and_then(|_| self.events.flush())
        {
            self.error = Some(format!("{}: {e}", self.dir.join("events.jsonl").display()));
        }
    }

    /// Writes `summary.json`.
    pub fn write_summary(&mut self, summary: &Json) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(summary).unwrap_or_else(|_| "{}".into());
        std::fs::write(self.dir.join("summary.json"), text + "\n")
    }

    fn store(&mut self, key: &str, value: &Value) -> std::io::Result<Json> {
        match value {
            Value::Bool(b) => return Ok(json!({ "value": b })),
            Value::Int(i) => return Ok(json!({ "value": i })),
            Value::Float(x) => return Ok(json!({ "value": x })),
            Value::Text(t) if t.len() <= INLINE_LIMIT => return Ok(json!({ "value": t })),
            _ => {}
        }
        if let Some(name) = self.store_png(key, value)? {
            return Ok(json!({ "file": name }));
        }
        let tree = self.json_with_files(key, value)?;
        let text = serde_json::to_string(&tree).map_err(std::io::Error::other)?;
        if text.len() <= INLINE_LIMIT {
            return Ok(json!({ "value": tree }));
        }
        let name = format!("{}.json", self.next_stem(key));
        std::fs::write(self.dir.join(&name), text)?;
        self.files_written += 1;
        Ok(json!({ "file": name }))
    }

    /// The next file's name without extension. Files are numbered in write order, so `ls` shows a run's
    /// images in sequence.
    fn next_stem(&self, key: &str) -> String {
        let safe: String = key
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        format!("{:05}_{safe}", self.files_written + 1)
    }

    /// A value as JSON (serde's form), except that images inside lists and maps go to PNG files of their
    /// own and appear as `{"file": name}`: a simulator's truth map holds a score of masks, and as JSON
    /// numbers they made each observation's log 12 MB.
    fn json_with_files(&mut self, key: &str, value: &Value) -> std::io::Result<Json> {
        match value {
            Value::Map(entries) => {
                let mut out = serde_json::Map::new();
                for (k, v) in entries {
                    out.insert(k.clone(), self.json_with_files(&format!("{key}_{k}"), v)?);
                }
                Ok(json!({ "Map": out }))
            }
            Value::List(items) => {
                let mut out = Vec::with_capacity(items.len());
                for (i, v) in items.iter().enumerate() {
                    out.push(self.json_with_files(&format!("{key}_{i}"), v)?);
                }
                Ok(json!({ "List": out }))
            }
            _ => match self.store_png(key, value)? {
                Some(name) => Ok(json!({ "file": name })),
                None => serde_json::to_value(value).map_err(std::io::Error::other),
            },
        }
    }

    /// Writes an image-like value as a PNG and returns its file name; `None` for other values.
    fn store_png(&mut self, key: &str, value: &Value) -> std::io::Result<Option<String>> {
        let png_name = format!("{}.png", self.next_stem(key));
        let png_path = self.dir.join(&png_name);
        let wrote_png = match value {
            Value::Rgb(img) if img.data.len() == (img.width * img.height * 3) as usize => {
                write_png(
                    &png_path,
                    img.width,
                    img.height,
                    png::ColorType::Rgb,
                    png::BitDepth::Eight,
                    &img.data,
                )?;
                true
            }
            Value::Mask(m) if m.data.len() == (m.width * m.height) as usize => {
                let gray: Vec<u8> = m
                    .data
                    .iter()
                    .map(|&b| if b != 0 { 255 } else { 0 })
                    .collect();
                write_png(
                    &png_path,
                    m.width,
                    m.height,
                    png::ColorType::Grayscale,
                    png::BitDepth::Eight,
                    &gray,
                )?;
                true
            }
            Value::Depth(d) if d.data.len() == (d.width * d.height) as usize => {
                let mut be = Vec::with_capacity(d.data.len() * 2);
                for &m in &d.data {
                    let mm = if m.is_finite() && m > 0.0 {
                        (m * 1000.0).round().min(65535.0) as u16
                    } else {
                        0
                    };
                    be.extend_from_slice(&mm.to_be_bytes());
                }
                write_png(
                    &png_path,
                    d.width,
                    d.height,
                    png::ColorType::Grayscale,
                    png::BitDepth::Sixteen,
                    &be,
                )?;
                true
            }
            Value::Grid(g) if g.levels.len() == GRID_SIZE * GRID_SIZE => {
                let gray: Vec<u8> = g.levels.iter().map(|&l| l.saturating_mul(8)).collect();
                let side = GRID_SIZE as u32;
                write_png(
                    &png_path,
                    side,
                    side,
                    png::ColorType::Grayscale,
                    png::BitDepth::Eight,
                    &gray,
                )?;
                true
            }
            _ => false,
        };
        if wrote_png {
            self.files_written += 1;
            Ok(Some(png_name))
        } else {
            Ok(None)
        }
    }
}

impl Observer for RunLog {
    fn on_transition(&mut self, t: f64, path: &str, from: NodeState, to: NodeState) {
        self.line(
            t,
            "transition",
            json!({ "path": path, "from": from, "to": to }),
        );
    }

    fn on_write(&mut self, t: f64, key: &str, value: &Value) {
        if self.error.is_some() {
            return;
        }
        match self.store(key, value) {
            Ok(Json::Object(mut fields)) => {
                fields.insert("key".into(), json!(key));
                fields.insert("type".into(), json!(value.ty().to_string()));
                self.line(t, "write", Json::Object(fields));
            }
            Ok(_) => {}
            Err(e) => self.error = Some(format!("{}: {e}", self.dir.display())),
        }
    }

    fn on_fault(&mut self, t: f64, path: &str, message: &str) {
        self.line(t, "fault", json!({ "path": path, "message": message }));
    }

    fn on_log(&mut self, t: f64, path: &str, message: &str) {
        self.line(t, "log", json!({ "path": path, "message": message }));
    }

    fn on_tick(&mut self, t: f64, tick: u64, status: tuck_api::Status) {
        if self.ticks {
            let status = NodeState::from(status);
            self.line(t, "tick", json!({ "tick": tick, "status": status }));
        }
    }
}

fn write_png(
    path: &Path,
    w: u32,
    h: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> std::io::Result<()> {
    let file = std::io::BufWriter::new(File::create(path)?);
    let mut encoder = png::Encoder::new(file, w, h);
    encoder.set_color(color);
    encoder.set_depth(depth);
    let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
    writer
        .write_image_data(data)
        .map_err(std::io::Error::other)?;
    writer.finish().map_err(std::io::Error::other)
}

fn round_us(t: f64) -> f64 {
    (t * 1e6).round() / 1e6
}

/// A one-line description of a value for the console and log lines.
/// Every number a run log in `dir` recorded as written to blackboard key `key`, in order (empty when the
/// log cannot be read). The reports (`tuck plan`, `tuck eval`) read planning times and losses this way.
pub fn numbers_written(dir: &Path, key: &str) -> Vec<f64> {
    let Ok(text) = std::fs::read_to_string(dir.join("events.jsonl")) else {
        return Vec::new();
    };
    text.lines()
        .filter_map(|l| serde_json::from_str::<Json>(l).ok())
        .filter(|e| e["event"] == "write" && e["key"] == key)
        .filter_map(|e| e["value"].as_f64().or_else(|| e["value"]["Float"].as_f64()))
        .collect()
}

pub fn brief(value: &Value) -> String {
    match value {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Float(x) => format!("{x}"),
        Value::Text(s) => s.clone(),
        Value::Rgb(i) => format!("Rgb {}×{}", i.width, i.height),
        Value::Depth(i) => format!("Depth {}×{}", i.width, i.height),
        Value::Mask(m) => format!(
            "Mask {}×{} ({} set)",
            m.width,
            m.height,
            m.data.iter().filter(|&&b| b != 0).count()
        ),
        Value::Keypoints(k) => format!("Keypoints ({})", k.points.len()),
        Value::Grid(_) => "Grid".into(),
        Value::Plan(p) => format!("Plan ({} steps)", p.steps.len()),
        Value::Interferences(v) => format!("Interferences ({})", v.len()),
        other => serde_json::to_string(other).unwrap_or_else(|_| format!("{:?}", other.ty())),
    }
}

/// `YYYY-MM-DDTHH-MM-SSZ` (no colons, so it is a valid folder name everywhere).
pub fn utc_stamp(time: std::time::SystemTime) -> String {
    let secs = time
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}-{:02}-{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, UNIX_EPOCH};

    #[test]
    fn utc_stamps_match_known_dates() {
        assert_eq!(utc_stamp(UNIX_EPOCH), "1970-01-01T00-00-00Z");
        assert_eq!(
            utc_stamp(UNIX_EPOCH + Duration::from_secs(951_782_400)),
            "2000-02-29T00-00-00Z"
        );
        assert_eq!(
            utc_stamp(UNIX_EPOCH + Duration::from_secs(1_797_171_909)),
            "2026-12-13T14-25-09Z"
        );
    }
}
