//! `tuck monitor`: a local web page over one run log folder — the tree with each node's state, the camera
//! frame with masks, keypoints and the planned grasp → release, the figures over time and the faults. It
//! reads `events.jsonl` as it grows, so it follows a run in progress (`tuck run --monitor`) and replays a
//! finished one with a time slider. The page (`page.html`) does the drawing; this serves it, the log's lines
//! from a given one on, and the log's own files.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

const PAGE: &str = include_str!("monitor/page.html");

/// At most this many lines per `/events` answer, so a long run's log arrives in pieces.
const MAX_LINES: usize = 2000;

/// A monitor serving `run_dir` on a bound address.
pub struct Monitor {
    server: Arc<tiny_http::Server>,
    run_dir: PathBuf,
}

impl Monitor {
    /// Binds `addr` (port 0: any free one). Only a loopback address is accepted unless `public` is set: the
    /// page shows a camera looking at an infant.
    pub fn bind(run_dir: &Path, addr: SocketAddr, public: bool) -> Result<Monitor, String> {
        if !addr.ip().is_loopback() && !public {
            return Err(format!(
                "{addr} is not a loopback address; the monitor shows the camera, so it serves 127.0.0.1 unless --public is given"
            ));
        }
        let server = tiny_http::Server::http(addr)
            .map_err(|e| format!("cannot serve the monitor on {addr}: {e}"))?;
        Ok(Monitor {
            server: Arc::new(server),
            run_dir: run_dir.to_path_buf(),
        })
    }

    /// The page's address.
    pub fn url(&self) -> String {
        match self.server.server_addr().to_ip() {
            Some(a) => format!("http://{a}/"),
            None => "http://127.0.0.1/".into(),
        }
    }

    /// Answers requests until the process ends.
    pub fn serve(self) {
        for request in self.server.incoming_requests() {
            let response = route(&self.run_dir, request.url());
            if let Err(e) = request.respond(response) {
                tracing::debug!("monitor: a reply was cut short: {e}");
            }
        }
    }

    /// [`Monitor::serve`] on a thread of its own.
    pub fn spawn(self) -> std::thread::JoinHandle<()> {
        std::thread::spawn(move || self.serve())
    }
}

type Reply = tiny_http::Response<std::io::Cursor<Vec<u8>>>;

fn reply(status: u16, content_type: &str, body: Vec<u8>) -> Reply {
    let header = tiny_http::Header::from_bytes("Content-Type", content_type)
        .unwrap_or_else(|_| tiny_http::Header::from_bytes("Content-Type", "text/plain").unwrap());
    tiny_http::Response::from_data(body)
        .with_status_code(status)
        .with_header(header)
}

fn route(run_dir: &Path, url: &str) -> Reply {
    let (path, query) = url.split_once('?').unwrap_or((url, ""));
    match path {
        "/" | "/index.html" => reply(200, "text/html; charset=utf-8", PAGE.as_bytes().to_vec()),
        "/events" => {
            let from = query
                .split('&')
                .find_map(|kv| kv.strip_prefix("from="))
                .and_then(|n| n.parse().ok())
                .unwrap_or(0);
            match events_from(run_dir, from) {
                Ok(body) => reply(200, "application/json", body.into_bytes()),
                Err(e) => reply(500, "text/plain", e.into_bytes()),
            }
        }
        _ => match path.strip_prefix("/file/") {
            Some(name) => file(run_dir, name),
            None => reply(404, "text/plain", b"not found".to_vec()),
        },
    }
}

/// `{"lines": [...], "next": n, "done": bool}`: the log's complete lines from number `from` on (a line still
/// being written is left for the next ask), and whether the run has ended (its summary is written).
fn events_from(run_dir: &Path, from: usize) -> Result<String, String> {
    let path = run_dir.join("events.jsonl");
    let file = std::fs::File::open(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = Vec::new();
    let mut next = from;
    for (i, line) in BufReader::new(file).split(b'\n').enumerate().skip(from) {
        let Ok(bytes) = line else { break };
        if lines.len() >= MAX_LINES {
            break;
        }
        // Only complete JSON: the last line may be half-written while the run goes on.
        let Ok(value) = serde_json::from_slice::<serde_json::Value>(&bytes) else {
            break;
        };
        lines.push(value);
        next = i + 1;
    }
    let done = run_dir.join("summary.json").exists();
    Ok(serde_json::json!({ "lines": lines, "next": next, "done": done }).to_string())
}

/// A file the run log wrote (a PNG or JSON value), by its plain name only.
fn file(run_dir: &Path, name: &str) -> Reply {
    let plain = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "._-#".contains(c))
        && !name.starts_with('.');
    if !plain {
        return reply(400, "text/plain", b"a run log file name only".to_vec());
    }
    let content_type = match Path::new(name).extension().and_then(|e| e.to_str()) {
        Some("png") => "image/png",
        Some("json") => "application/json",
        _ => "application/octet-stream",
    };
    match std::fs::read(run_dir.join(name)) {
        Ok(bytes) => reply(200, content_type, bytes),
        Err(_) => reply(404, "text/plain", b"no such file".to_vec()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_log_is_served_in_complete_lines_and_files_by_plain_name_only() {
        let dir = std::env::temp_dir().join(format!("tuck-monitor-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("events.jsonl"),
            "{\"event\":\"start\"}\n{\"event\":\"tick\",\"tick\":1}\n{\"event\":\"ti",
        )
        .unwrap();
        let v: serde_json::Value = serde_json::from_str(&events_from(&dir, 0).unwrap()).unwrap();
        assert_eq!(
            v["lines"].as_array().unwrap().len(),
            2,
            "the half line waits"
        );
        assert_eq!(v["next"], 2);
        assert_eq!(v["done"], false);
        let v: serde_json::Value = serde_json::from_str(&events_from(&dir, 1).unwrap()).unwrap();
        assert_eq!(v["lines"][0]["tick"], 1);
        std::fs::write(dir.join("summary.json"), "{}").unwrap();
        let v: serde_json::Value = serde_json::from_str(&events_from(&dir, 2).unwrap()).unwrap();
        assert_eq!(v["done"], true);

        assert_eq!(file(&dir, "summary.json").status_code().0, 200);
        for bad in ["../secret", "a/b.png", ".hidden", ""] {
            assert_eq!(file(&dir, bad).status_code().0, 400, "{bad}");
        }
        assert_eq!(file(&dir, "missing.png").status_code().0, 404);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_public_address_needs_asking_for() {
        let e = Monitor::bind(Path::new("."), "0.0.0.0:0".parse().unwrap(), false)
            .err()
            .unwrap();
        assert!(e.contains("not a loopback address"), "{e}");
    }
}
