//! `tuck-twin`: the simulator served over the robot's zenoh protocol (see hw_backend/PROTOCOL.md).
//!
//! Prints one JSON line when it is ready — `{"ready":true,"robot":…,"locators":[…],"auth":{…}}` — then serves
//! until SIGINT, SIGTERM or SIGHUP. `--listen tcp/127.0.0.1:0` picks a free port; the ready line says which. `auth` says what
//! guards the link (`"required": false` and a warning on stderr when nothing does).

use clap::Parser;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use tuck_hw::link::{endpoint_list, Access, LinkOptions, TlsFiles};
use tuck_twin::{Twin, TwinOptions};

#[derive(Parser)]
#[command(
    name = "tuck-twin",
    version,
    about = "tuck's simulator served over the robot's zenoh protocol"
)]
struct Args {
    /// Scenario name (`tuck sim scenarios` lists them).
    #[arg(long)]
    scenario: String,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Endpoints to listen on, comma-separated (nothing else is listened on).
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    listen: String,
    /// Endpoints to connect to, comma-separated (e.g. a router).
    #[arg(long, default_value = "")]
    connect: String,
    /// Robot id: keys live under tuck/<robot>/.
    #[arg(long, default_value = "robot")]
    robot: String,
    /// A zenoh JSON5 config file, read first.
    #[arg(long)]
    config: Option<PathBuf>,
    /// `user:password` lines: only peers presenting one of these may connect (zenoh usrpwd auth).
    #[arg(long, value_name = "FILE")]
    users: Option<PathBuf>,
    /// One `user:password` line this twin presents when it connects out.
    #[arg(long, value_name = "FILE")]
    credentials: Option<PathBuf>,
    /// TLS (on `tls/` endpoints) with mutual certificates: the CA every peer's certificate must be signed by.
    #[arg(long, value_name = "FILE")]
    tls_ca: Option<PathBuf>,
    /// This twin's certificate (PEM), signed by the CA; its common name is the robot's name peers check.
    #[arg(long, value_name = "FILE")]
    tls_certificate: Option<PathBuf>,
    /// The private key of --tls-certificate (PEM).
    #[arg(long, value_name = "FILE")]
    tls_private_key: Option<PathBuf>,
    /// Who may read the robot, query arm/execute and publish estop (zenoh access control), comma-separated
    /// certificate common names or usernames. Default with --users: every user in the file; TLS needs it.
    #[arg(long, value_name = "NAMES")]
    operators: Option<String>,
    /// Camera frames per second.
    #[arg(long, default_value_t = 10.0)]
    fps: f64,
    /// Wall seconds per simulated second while the arm moves (1: real time; 0: as fast as it computes).
    #[arg(long, default_value_t = 0.0)]
    pace: f64,
    /// Serve no arm (a camera-only robot).
    #[arg(long)]
    no_arm: bool,
    /// Serve no ground truth and pass for a real robot (no `twin/alive` token: tuck asks for neither ground
    /// truth nor captures, and takes the streamed frames).
    #[arg(long)]
    no_truth: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    if !(args.pace >= 0.0 && args.pace.is_finite()) {
        eprintln!("error: --pace must be ≥ 0");
        return ExitCode::from(2);
    }
    let tls = match (args.tls_ca, args.tls_certificate, args.tls_private_key) {
        (Some(ca), Some(certificate), Some(private_key)) => Some(TlsFiles {
            ca,
            certificate,
            private_key,
        }),
        (None, None, None) => None,
        _ => {
            eprintln!(
                "error: TLS needs all three of --tls-ca, --tls-certificate and --tls-private-key"
            );
            return ExitCode::from(2);
        }
    };
    let link = LinkOptions {
        config: args.config,
        connect: endpoint_list(&args.connect),
        listen: endpoint_list(&args.listen),
        mode: None,
        multicast: false,
        credentials: args.credentials,
        users: args.users,
        tls,
        access: Some(Access::Robot {
            robot: args.robot.clone(),
            operators: args.operators.as_deref().map(endpoint_list),
        }),
    };
    // Before the session: every file that decides who may connect is checked, and an open link is said.
    let auth = match link.auth() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if !auth.required {
        eprintln!(
            "warning: authentication is off: any peer that reaches {} may read the camera and command the arm (give --users or --tls-ca/--tls-certificate/--tls-private-key with tls/ endpoints)",
            args.listen
        );
    }
    let options = TwinOptions {
        robot: args.robot.clone(),
        link,
        fps: args.fps,
        pace: args.pace,
        arm: !args.no_arm,
        truth: !args.no_truth,
        ..TwinOptions::new(&args.scenario, args.seed)
    };
    let twin = match Twin::serve(options) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    // Before the ready line, so a peer that stops the twin as soon as it is ready finds the handlers in place.
    // SIGTERM (a service manager's stop) and SIGHUP (a closed terminal) end it as Ctrl-C does: the twin is
    // dropped, so its nodes leave the network cleanly.
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = match signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: cannot handle SIGINT/SIGTERM/SIGHUP: {e}");
            return ExitCode::from(2);
        }
    };
    let ready = serde_json::json!({
        "ready": true,
        "robot": args.robot,
        "scenario": args.scenario,
        "seed": args.seed,
        "locators": twin.locators(),
        "auth": auth.to_json(),
    });
    println!("{ready}");
    let _ = std::io::stdout().flush();
    let _ = signals.forever().next();
    drop(twin);
    ExitCode::SUCCESS
}
