//! The zenoh session of either side: endpoints, mode, scouting and credentials, from settings or a config file.

use std::path::{Path, PathBuf};
use zenoh::Config;

/// Everything that shapes a session.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinkOptions {
    /// A zenoh JSON5 configuration file, read first; the options below override it.
    pub config: Option<PathBuf>,
    /// Endpoints to connect to (`tcp/127.0.0.1:7447`).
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
}

/// Splits a comma-separated endpoint list, dropping blanks.
pub fn endpoint_list(s: &str) -> Vec<String> {
    s.split(',')
        .map(str::trim)
        .filter(|e| !e.is_empty())
        .map(String::from)
        .collect()
}

/// Reads a `user:password` credentials file (first non-empty line).
pub fn read_credentials(path: &Path) -> Result<(String, String), String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read credentials {}: {e}", path.display()))?;
    let line = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .ok_or_else(|| format!("credentials {} are empty", path.display()))?;
    let (user, password) = line.split_once(':').ok_or_else(|| {
        format!(
            "credentials {} must be one `user:password` line",
            path.display()
        )
    })?;
    if user.trim().is_empty() || password.trim().is_empty() {
        return Err(format!(
            "credentials {}: empty user or password",
            path.display()
        ));
    }
    Ok((user.trim().to_string(), password.trim().to_string()))
}

fn json_list(items: &[String]) -> String {
    serde_json::to_string(items).expect("strings serialise")
}

fn set(config: &mut Config, key: &str, value: &str) -> Result<(), String> {
    config
        .insert_json5(key, value)
        .map_err(|e| format!("zenoh config `{key}` = {value}: {e}"))
}

impl LinkOptions {
    pub fn to_config(&self) -> Result<Config, String> {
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
            let quote = |s: &str| serde_json::to_string(s).expect("a string");
            set(&mut config, "transport/auth/usrpwd/user", &quote(&user))?;
            set(
                &mut config,
                "transport/auth/usrpwd/password",
                &quote(&password),
            )?;
        }
        if let Some(path) = &self.users {
            if !path.is_file() {
                return Err(format!("users file {} does not exist", path.display()));
            }
            set(
                &mut config,
                "transport/auth/usrpwd/dictionary_file",
                &serde_json::to_string(&path.display().to_string()).expect("a string"),
            )?;
        }
        Ok(config)
    }
}
