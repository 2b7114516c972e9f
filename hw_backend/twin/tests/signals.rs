//! `tuck-twin` ends cleanly (exit 0, its nodes dropped) on SIGTERM and SIGHUP as on Ctrl-C: a service
//! manager's stop or a closed terminal must not kill it mid-frame. (`tuck run`'s own signal handling is
//! tested against a twin in cli/tests/signals.rs, where the built `tuck` binary is at hand.)

mod common;

use common::TwinProcess;
use std::sync::mpsc;
use std::time::Duration;

#[test]
fn sigint_sigterm_and_sighup_end_the_twin_with_exit_0() {
    for (signal, name) in [
        (libc::SIGINT, "SIGINT"),
        (libc::SIGTERM, "SIGTERM"),
        (libc::SIGHUP, "SIGHUP"),
    ] {
        let twin = TwinProcess::spawn(&format!("sig{signal}"), "right_arm", 1, &[]);
        // Sent right after the ready line: the handlers are in place before it is printed.
        twin.signal(signal);
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut twin = twin;
            let _ = tx.send(twin.child.wait());
        });
        let status = rx
            .recv_timeout(Duration::from_secs(10))
            .unwrap_or_else(|_| panic!("tuck-twin still running 10 s after {name}"))
            .unwrap();
        assert_eq!(status.code(), Some(0), "{name}: {status:?}");
    }
}
