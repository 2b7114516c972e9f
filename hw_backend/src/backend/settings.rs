//! The `zenoh` backend's settings: their names and docs, parsing, and the link they make.

use super::*;

/// Every setting the `zenoh` backend reads from `BackendOptions.settings`.
pub const SETTINGS: &[(&str, &str)] = &[
    (
        "robot",
        "robot id: keys live under tuck/<robot>/ (default `robot`)",
    ),
    (
        "connect",
        "comma-separated endpoints to connect to, e.g. tcp/127.0.0.1:7447",
    ),
    (
        "listen",
        "comma-separated endpoints to listen on (default: none)",
    ),
    (
        "config",
        "a zenoh JSON5 config file, read first (TLS, routers, …)",
    ),
    ("mode", "`peer` (default) or `client`"),
    (
        "multicast",
        "`true` turns multicast scouting on (default off)",
    ),
    (
        "credentials",
        "a file holding one `user:password` line (zenoh usrpwd auth)",
    ),
    (
        "tls_ca",
        "TLS (tls/ endpoints) with mutual certificates: the CA the robot's certificate must be signed by (PEM)",
    ),
    (
        "tls_certificate",
        "this client's certificate (PEM), signed by the CA the robot trusts; its common name must be one of the robot's operators",
    ),
    ("tls_private_key", "the private key of tls_certificate (PEM)"),
    (
        "tls_robot_name",
        "the common name of the robot's certificate: only that peer may publish frames and answer (required with TLS)",
    ),
    (
        "connect_timeout_ms",
        "how long to wait for the first frame set when the backend is created (3000)",
    ),
    (
        "frame_timeout_ms",
        "how long observe waits for a fresh frame set (2000)",
    ),
    (
        "stale_ms",
        "a frame set older than this (host receive time) is stale (1000)",
    ),
    (
        "accept_timeout_ms",
        "how long the arm has to accept or reject a request (2000)",
    ),
    (
        "progress_timeout_ms",
        "longest silence of the arm while it moves (2000)",
    ),
    ("action_timeout_ms", "longest manipulation (120000)"),
    (
        "stop_timeout_ms",
        "how long stop waits for the arm to confirm (2000)",
    ),
    (
        "truth",
        "`auto` (default): ask a twin for ground truth; `off`: never",
    ),
    (
        "capture",
        "`auto` (default): ask a twin for a fresh capture per observation, as the simulator renders one in process; `off`: take the newest streamed frame",
    ),
];

#[derive(Clone, Debug, PartialEq)]
pub struct ZenohSettings {
    pub robot: String,
    pub link: LinkOptions,
    pub connect_timeout: Duration,
    pub frame_timeout: Duration,
    pub stale: Duration,
    pub accept_timeout: Duration,
    pub progress_timeout: Duration,
    pub action_timeout: Duration,
    pub stop_timeout: Duration,
    pub truth: bool,
    pub capture: bool,
}

impl ZenohSettings {
    pub fn from_settings(settings: &BTreeMap<String, String>) -> Result<ZenohSettings, String> {
        for key in settings.keys() {
            if !SETTINGS.iter().any(|(k, _)| k == key) {
                let known: Vec<&str> = SETTINGS.iter().map(|(k, _)| *k).collect();
                return Err(format!(
                    "unknown zenoh setting `{key}`; known: {}",
                    known.join(", ")
                ));
            }
        }
        let get = |k: &str| settings.get(k).map(String::as_str);
        let ms = |k: &str, default: u64| -> Result<Duration, String> {
            match get(k) {
                None => Ok(Duration::from_millis(default)),
                Some(v) => v
                    .trim()
                    .parse::<u64>()
                    .map(Duration::from_millis)
                    .map_err(|_| format!("{k} = `{v}`: expected milliseconds")),
            }
        };
        let multicast = match get("multicast") {
            None | Some("false") => false,
            Some("true") => true,
            Some(v) => return Err(format!("multicast = `{v}`: expected true or false")),
        };
        let truth = match get("truth") {
            None | Some("auto") => true,
            Some("off") => false,
            Some(v) => return Err(format!("truth = `{v}`: expected auto or off")),
        };
        let capture = match get("capture") {
            None | Some("auto") => true,
            Some("off") => false,
            Some(v) => return Err(format!("capture = `{v}`: expected auto or off")),
        };
        let robot = get("robot").unwrap_or("robot").to_string();
        Keys::new(&robot)?;
        let path = |k: &str| get(k).map(PathBuf::from);
        let (tls, access) = match (
            path("tls_ca"),
            path("tls_certificate"),
            path("tls_private_key"),
        ) {
            (None, None, None) => {
                if get("tls_robot_name").is_some() {
                    return Err(
                        "tls_robot_name needs tls_ca, tls_certificate and tls_private_key".into(),
                    );
                }
                (None, None)
            }
            (Some(ca), Some(certificate), Some(private_key)) => {
                let robot_name = get("tls_robot_name").ok_or(
                    "tls_robot_name is required with TLS: the common name of the robot's certificate (the CA alone would admit any peer it signed, and zenoh's TLS also trusts the Web PKI roots)",
                )?;
                (
                    Some(TlsFiles {
                        ca,
                        certificate,
                        private_key,
                    }),
                    Some(Access::Client {
                        robot: robot.clone(),
                        robot_name: robot_name.to_string(),
                    }),
                )
            }
            _ => {
                return Err(
                    "TLS needs all three of tls_ca, tls_certificate and tls_private_key".into(),
                )
            }
        };
        Ok(ZenohSettings {
            robot,
            link: LinkOptions {
                config: get("config").map(PathBuf::from),
                connect: get("connect").map(endpoint_list).unwrap_or_default(),
                listen: get("listen").map(endpoint_list).unwrap_or_default(),
                mode: get("mode").map(String::from),
                multicast,
                credentials: get("credentials").map(PathBuf::from),
                users: None,
                tls,
                access,
            },
            connect_timeout: ms("connect_timeout_ms", 3000)?,
            frame_timeout: ms("frame_timeout_ms", 2000)?,
            stale: ms("stale_ms", 1000)?,
            accept_timeout: ms("accept_timeout_ms", 2000)?,
            progress_timeout: ms("progress_timeout_ms", 2000)?,
            action_timeout: ms("action_timeout_ms", 120_000)?,
            stop_timeout: ms("stop_timeout_ms", 2000)?,
            truth,
            capture,
        })
    }
}

/// Said once a process: a backend with neither credentials nor a TLS certificate trusts whatever answers.
pub(super) fn warn_unauthenticated() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        eprintln!("warning: zenoh backend without authentication (no credentials, no TLS certificate): it will drive any robot that answers, and an authenticating robot will refuse it");
    });
}
