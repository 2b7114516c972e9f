//! The zenoh session of either side: endpoints, mode, scouting, authentication (user/password, TLS with mutual
//! certificates) and access control, from settings or a config file.
//!
//! Every file that decides who may talk to the robot is checked here, before a session opens: zenoh itself
//! treats an empty users file as "no users" and turns authentication off, so a file that is empty, blank,
//! unreadable or malformed is an error naming it.

use serde_json::json;
use std::path::{Path, PathBuf};
use zenoh::Config;

/// Everything that shapes a session.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinkOptions {
    /// A zenoh JSON5 configuration file, read first; the options below override it.
    pub config: Option<PathBuf>,
    /// Endpoints to connect to (`tcp/127.0.0.1:7447`, `tls/127.0.0.1:7447`).
    pub connect: Vec<String>,
    /// Endpoints to listen on. Empty: listen nowhere (zenoh's default would listen on every interface).
    pub listen: Vec<String>,
    /// `peer` (default) or `client`.
    pub mode: Option<String>,
    /// Multicast scouting; off unless asked for (a config file cannot turn it on by itself).
    pub multicast: bool,
    /// A `user:password` file: the credentials this side presents when it connects.
    pub credentials: Option<PathBuf>,
    /// A `user:password`-per-line file: the peers this side accepts. Set, every incoming link must authenticate.
    pub users: Option<PathBuf>,
    /// TLS with mutual certificates, on `tls/` endpoints.
    pub tls: Option<TlsFiles>,
    /// zenoh access control built for this side's role.
    pub access: Option<Access>,
}

/// This side's certificate and key, and the CA that every peer's certificate must be signed by (PEM files).
#[derive(Clone, Debug, PartialEq)]
pub struct TlsFiles {
    pub ca: PathBuf,
    pub certificate: PathBuf,
    pub private_key: PathBuf,
}

/// Who may do what on the robot's keys (`tuck/<robot>/…`); everything else is denied.
#[derive(Clone, Debug, PartialEq)]
pub enum Access {
    /// A robot node (tuck-twin): only operators may read the robot, query `arm/execute` and `twin/*`, and
    /// publish `estop`; no peer may publish on the robot's own keys (camera frames, arm state).
    Robot {
        robot: String,
        /// Certificate common names or usernames. `None`: every user in the users file (TLS needs names).
        operators: Option<Vec<String>>,
    },
    /// tuck's side: only the peer whose TLS certificate carries `robot_name` may publish camera frames and arm
    /// state, declare the robot's tokens and queryables, and answer its queries.
    Client { robot: String, robot_name: String },
}

/// What guards a session, as the ready line and the logs report it.
#[derive(Clone, Debug, PartialEq)]
pub struct AuthSummary {
    /// Every incoming link must authenticate (users file, or mutual TLS on every listen endpoint).
    pub required: bool,
    /// The users file incoming peers authenticate against.
    pub users: Option<String>,
    /// The user this side presents when it connects.
    pub user: Option<String>,
    /// TLS with mutual certificates is configured.
    pub tls: bool,
    /// Access control is on; the names it admits.
    pub access: Option<Vec<String>>,
}

impl AuthSummary {
    /// Nothing at all guards the link: anyone who reaches it is trusted, and anything it reaches is.
    pub fn is_open(&self) -> bool {
        !self.required && self.user.is_none() && !self.tls && self.access.is_none()
    }

    pub fn to_json(&self) -> serde_json::Value {
        json!({
            "required": self.required,
            "users": self.users,
            "user": self.user,
            "tls": if self.tls { "mutual" } else { "off" },
            "access_control": self.access,
        })
    }
}

/// Splits a comma-separated endpoint list, dropping blanks.
pub fn endpoint_list(s: &str) -> Vec<String> {
    s.split(',')
        .map(str::trim)
        .filter(|e| !e.is_empty())
        .map(String::from)
        .collect()
}

fn read_text(what: &str, path: &Path) -> Result<String, String> {
    let bytes =
        std::fs::read(path).map_err(|e| format!("cannot read {what} {}: {e}", path.display()))?;
    String::from_utf8(bytes).map_err(|_| format!("{what} {} is not UTF-8 text", path.display()))
}

/// The `user:password` entries of a file, with their line numbers; an empty or blank file is an error.
fn read_user_lines(what: &str, path: &Path) -> Result<Vec<(usize, String, String)>, String> {
    let text = read_text(what, path)?;
    let mut entries = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let malformed = |why: &str| {
            format!(
                "{what} {} line {}: {why} (expected `user:password`)",
                path.display(),
                i + 1
            )
        };
        let (user, password) = line.split_once(':').ok_or_else(|| malformed("no `:`"))?;
        let (user, password) = (user.trim(), password.trim());
        if user.is_empty() {
            return Err(malformed("empty user"));
        }
        if password.is_empty() {
            return Err(malformed("empty password"));
        }
        entries.push((i + 1, user.to_string(), password.to_string()));
    }
    if entries.is_empty() {
        return Err(format!(
            "{what} {} is empty: it must hold `user:password` lines (an empty file would turn authentication off)",
            path.display()
        ));
    }
    Ok(entries)
}

/// Reads a `user:password` credentials file: exactly one such line.
pub fn read_credentials(path: &Path) -> Result<(String, String), String> {
    let mut entries = read_user_lines("credentials", path)?;
    if entries.len() > 1 {
        return Err(format!(
            "credentials {} line {}: a second entry; the file must be one `user:password` line",
            path.display(),
            entries[1].0
        ));
    }
    let (_, user, password) = entries.remove(0);
    Ok((user, password))
}

/// Reads a users file (one `user:password` per line, as zenoh's `dictionary_file`): the user names.
pub fn read_users(path: &Path) -> Result<Vec<String>, String> {
    let entries = read_user_lines("users file", path)?;
    let mut names: Vec<String> = Vec::new();
    for (line, user, _) in entries {
        if names.contains(&user) {
            return Err(format!(
                "users file {} line {line}: user `{user}` is listed twice",
                path.display()
            ));
        }
        names.push(user);
    }
    Ok(names)
}

/// Checks that a PEM file holds the block it should (`CERTIFICATE`, `PRIVATE KEY`).
fn check_pem(what: &str, path: &Path, block: &str) -> Result<(), String> {
    let text = read_text(what, path)?;
    let found = text.lines().any(|l| {
        l.trim().starts_with("-----BEGIN ") && l.trim().ends_with(&format!("{block}-----"))
    });
    if !found {
        return Err(format!(
            "{what} {} holds no PEM `{block}` block",
            path.display()
        ));
    }
    Ok(())
}

fn json_list(items: &[String]) -> String {
    serde_json::to_string(items).expect("strings serialise")
}

fn quote(s: &str) -> String {
    serde_json::to_string(s).expect("a string")
}

fn set(config: &mut Config, key: &str, value: &str) -> Result<(), String> {
    config
        .insert_json5(key, value)
        .map_err(|e| format!("zenoh config `{key}` = {value}: {e}"))
}

/// A string setting of the built config (from a config file or from these options), if set.
fn get_string(config: &Config, key: &str) -> Option<String> {
    config
        .get_json(key)
        .ok()
        .and_then(|j| serde_json::from_str::<Option<String>>(&j).ok().flatten())
}

fn get_bool(config: &Config, key: &str) -> Option<bool> {
    config
        .get_json(key)
        .ok()
        .and_then(|j| serde_json::from_str::<Option<bool>>(&j).ok().flatten())
}

/// One ACL rule: `allow` these messages, in this flow, on these keys.
fn rule(id: &str, flow: &str, messages: &[&str], keys: &[String]) -> serde_json::Value {
    json!({
        "id": id,
        "permission": "allow",
        "flows": [flow],
        "messages": messages,
        "key_exprs": keys,
    })
}

/// zenoh's access control: everything denied but `rules`, which one policy grants to every subject.
fn deny_but(
    rules: Vec<serde_json::Value>,
    subjects: Vec<serde_json::Value>,
    policy: &str,
) -> serde_json::Value {
    let ids = |items: &[serde_json::Value]| -> Vec<serde_json::Value> {
        items.iter().map(|i| i["id"].clone()).collect()
    };
    json!({
        "enabled": true,
        "default_permission": "deny",
        "policies": [{"id": policy, "rules": ids(&rules), "subjects": ids(&subjects)}],
        "rules": rules,
        "subjects": subjects,
    })
}

/// What an operator's session does: read the robot, command the arm, press the e-stop; `flow` is `ingress`
/// on the robot, `egress` on the operator's side.
fn operator_rules(r: &str, who: &str, flow: &str) -> Vec<serde_json::Value> {
    vec![
        rule(
            &format!("{who}-reads"),
            flow,
            &[
                "declare_subscriber",
                "declare_liveliness_subscriber",
                "liveliness_query",
            ],
            &[format!("{r}/**")],
        ),
        rule(
            &format!("{who}-commands"),
            flow,
            &["query"],
            &[format!("{r}/arm/execute"), format!("{r}/twin/**")],
        ),
        rule(
            &format!("{who}-estop"),
            flow,
            &["put"],
            &[format!("{r}/estop")],
        ),
    ]
}

/// What the robot does: publish frames and arm state, answer the arm's and twin's queries, hold its tokens,
/// hear the e-stop; `flow` is `egress` on the robot, `ingress` on the operator's side.
fn robot_rules(r: &str, flow: &str) -> Vec<serde_json::Value> {
    vec![
        rule(
            "robot-publishes",
            flow,
            &["put"],
            &[format!("{r}/camera/**"), format!("{r}/arm/state")],
        ),
        rule(
            "robot-answers",
            flow,
            &["reply", "declare_queryable"],
            &[format!("{r}/arm/execute"), format!("{r}/twin/**")],
        ),
        rule(
            "robot-tokens",
            flow,
            &["liveliness_token"],
            &[format!("{r}/*/alive")],
        ),
        rule(
            "robot-hears-estop",
            flow,
            &["declare_subscriber"],
            &[format!("{r}/estop")],
        ),
    ]
}

impl Access {
    /// The `access_control` section. `users` are the names in the users file (for operators: `None`).
    fn to_json(
        &self,
        tls: bool,
        users: Option<&[String]>,
    ) -> Result<(serde_json::Value, Vec<String>), String> {
        let robot_keys = |robot: &str| {
            crate::protocol::Keys::new(robot)?;
            Ok::<_, String>(format!("tuck/{robot}"))
        };
        match self {
            Access::Robot { robot, operators } => {
                let r = robot_keys(robot)?;
                let names: Vec<String> = match (operators, users) {
                    (Some(names), _) => {
                        if names.is_empty() || names.iter().any(|n| n.trim().is_empty()) {
                            return Err("operators: an empty name".into());
                        }
                        names.clone()
                    }
                    (None, _) if tls => {
                        return Err("TLS needs operators: the certificate common names that may command the arm (any certificate the CA signed would do otherwise)".into())
                    }
                    (None, Some(users)) => users.to_vec(),
                    (None, None) => {
                        return Err("access control needs users or TLS to name the operators".into())
                    }
                };
                let mut subjects = Vec::new();
                if tls {
                    subjects
                        .push(json!({"id": "operator-certificates", "cert_common_names": names}));
                }
                if users.is_some() {
                    subjects.push(json!({"id": "operator-users", "usernames": names}));
                }
                // What an operator's session asks of the robot, and what the robot sends it. No ingress `put`
                // but the e-stop: no peer publishes camera frames or arm state into the robot.
                let mut rules = operator_rules(&r, "operator", "ingress");
                rules.extend(robot_rules(&r, "egress"));
                Ok((deny_but(rules, subjects, "operators"), names))
            }
            Access::Client { robot, robot_name } => {
                if !tls {
                    return Err("the robot's name can only be checked over TLS (a certificate's common name)".into());
                }
                if robot_name.trim().is_empty() {
                    return Err("the robot's certificate name is empty".into());
                }
                let r = robot_keys(robot)?;
                let mut rules = robot_rules(&r, "ingress");
                rules.extend(operator_rules(&r, "client", "egress"));
                let robot = vec![json!({"id": "robot", "cert_common_names": [robot_name]})];
                Ok((deny_but(rules, robot, "robot"), vec![robot_name.clone()]))
            }
        }
    }
}

impl LinkOptions {
    pub fn to_config(&self) -> Result<Config, String> {
        self.config_and_auth().map(|(config, _)| config)
    }

    /// What guards the session these options make (users, credentials, TLS, access control).
    pub fn auth(&self) -> Result<AuthSummary, String> {
        self.config_and_auth().map(|(_, auth)| auth)
    }

    /// The session's config, and what guards it.
    pub fn config_and_auth(&self) -> Result<(Config, AuthSummary), String> {
        let mut config = match &self.config {
            Some(path) => Config::from_file(path)
                .map_err(|e| format!("zenoh config {}: {e}", path.display()))?,
            None => Config::default(),
        };
        if let Some(mode) = &self.mode {
            if mode != "peer" && mode != "client" {
                return Err(format!("mode `{mode}`: expected `peer` or `client`"));
            }
            set(&mut config, "mode", &format!("\"{mode}\""))?;
        }
        set(&mut config, "listen/endpoints", &json_list(&self.listen))?;
        if !self.connect.is_empty() || self.config.is_none() {
            set(&mut config, "connect/endpoints", &json_list(&self.connect))?;
        }
        set(
            &mut config,
            "scouting/multicast/enabled",
            if self.multicast { "true" } else { "false" },
        )?;
        if let Some(path) = &self.credentials {
            let (user, password) = read_credentials(path)?;
            set(&mut config, "transport/auth/usrpwd/user", &quote(&user))?;
            set(
                &mut config,
                "transport/auth/usrpwd/password",
                &quote(&password),
            )?;
        }
        if let Some(path) = &self.users {
            set(
                &mut config,
                "transport/auth/usrpwd/dictionary_file",
                &quote(&path.display().to_string()),
            )?;
        }
        if let Some(tls) = &self.tls {
            check_pem("TLS CA certificate", &tls.ca, "CERTIFICATE")?;
            check_pem("TLS certificate", &tls.certificate, "CERTIFICATE")?;
            check_pem("TLS private key", &tls.private_key, "PRIVATE KEY")?;
            let file = |p: &Path| quote(&p.display().to_string());
            let t = "transport/link/tls";
            set(
                &mut config,
                &format!("{t}/root_ca_certificate"),
                &file(&tls.ca),
            )?;
            // One certificate serves both directions: the robot's when it listens, the client's when it
            // connects; with mTLS on, each side proves itself to the other.
            for dir in ["listen", "connect"] {
                set(
                    &mut config,
                    &format!("{t}/{dir}_certificate"),
                    &file(&tls.certificate),
                )?;
                set(
                    &mut config,
                    &format!("{t}/{dir}_private_key"),
                    &file(&tls.private_key),
                )?;
            }
            set(&mut config, &format!("{t}/enable_mtls"), "true")?;
        }

        // Checked on the built config, so a users file named by a config file gets the same checks.
        let users_file = get_string(&config, "transport/auth/usrpwd/dictionary_file");
        let users = match &users_file {
            Some(path) => Some(read_users(Path::new(path))?),
            None => None,
        };
        let user = get_string(&config, "transport/auth/usrpwd/user");
        let mtls = get_bool(&config, "transport/link/tls/enable_mtls").unwrap_or(false)
            && get_string(&config, "transport/link/tls/root_ca_certificate").is_some();
        if self.tls.is_none() && self.listen.iter().any(|e| e.starts_with("tls/")) && !mtls {
            return Err(format!(
                "listening on {} without mutual TLS: give the CA, certificate and private key",
                self.listen.join(", ")
            ));
        }
        let all_tls = !self.listen.is_empty() && self.listen.iter().all(|e| e.starts_with("tls/"));
        let mut access = None;
        if let Some(a) = &self.access {
            let authenticated = users.is_some() || mtls;
            match a {
                Access::Robot {
                    operators: None, ..
                } if !authenticated => {}
                Access::Robot { .. } if !authenticated => {
                    return Err(
                        "operators need users or TLS: an unauthenticated peer has no name to check"
                            .into(),
                    )
                }
                _ => {
                    let (acl, names) = a.to_json(mtls, users.as_deref())?;
                    set(&mut config, "access_control", &acl.to_string())?;
                    access = Some(names);
                }
            }
        }
        let auth = AuthSummary {
            required: users.is_some() || (mtls && all_tls),
            users: users_file,
            user,
            tls: mtls,
            access,
        };
        Ok((config, auth))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("tuck-hw-link-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn users_files_are_read_strictly_with_the_line_named() {
        let ok = file("ok", "\n a : b \n\nc:d\r\n");
        assert_eq!(read_users(&ok).unwrap(), ["a", "c"]);
        let twice = file("twice", "a:b\na:c\n");
        let e = read_users(&twice).unwrap_err();
        assert!(e.contains("line 2") && e.contains("twice"), "{e}");
        let bad = file("bad", "a:b\nnocolon\n");
        let e = read_users(&bad).unwrap_err();
        assert!(
            e.contains("line 2") && e.contains(bad.to_str().unwrap()),
            "{e}"
        );
        let e = read_credentials(&ok).unwrap_err();
        assert!(e.contains("second entry"), "{e}");
    }

    #[test]
    fn access_control_is_on_exactly_when_there_is_a_name_to_check() {
        let robot = |operators: Option<Vec<String>>| {
            Some(Access::Robot {
                robot: "bed1".into(),
                operators,
            })
        };
        // No authentication, no operators: an open robot, said so.
        let open = LinkOptions {
            access: robot(None),
            ..Default::default()
        };
        let auth = open.auth().unwrap();
        assert!(auth.is_open() && !auth.required, "{auth:?}");
        // Operators with nothing to authenticate them: refused.
        let e = LinkOptions {
            access: robot(Some(vec!["alice".into()])),
            ..Default::default()
        }
        .auth()
        .unwrap_err();
        assert!(e.contains("operators"), "{e}");
        // A users file: every user is an operator unless narrowed, and zenoh takes the section.
        let users = file("users", "alice:x\nbob:y\n");
        let guarded = LinkOptions {
            users: Some(users.clone()),
            access: robot(None),
            ..Default::default()
        };
        let (config, auth) = guarded.config_and_auth().unwrap();
        assert_eq!(auth.access, Some(vec!["alice".into(), "bob".into()]));
        assert!(auth.required);
        assert_eq!(config.get_json("access_control/enabled").unwrap(), "true");
        assert_eq!(
            config
                .get_json("access_control/default_permission")
                .unwrap(),
            "\"deny\""
        );
        // tuck's side pins the robot's certificate name, which needs TLS.
        let e = LinkOptions {
            access: Some(Access::Client {
                robot: "bed1".into(),
                robot_name: "robot".into(),
            }),
            ..Default::default()
        }
        .auth()
        .unwrap_err();
        assert!(e.contains("TLS"), "{e}");
    }
}
