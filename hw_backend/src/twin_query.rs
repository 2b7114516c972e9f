//! Queries to a twin (a capture, ground truth, the episode report). Each is idempotent, so one whose replies
//! end with none before its deadline — it reached no queryable: a declaration still on its way, a link being
//! re-established under load — is asked again until the deadline while the twin's liveliness token is still
//! there, rather than taken for a twin gone; once the token is gone, at once.

use std::time::{Duration, Instant};
use zenoh::query::{ConsolidationMode, Reply};
use zenoh::{Session, Wait};

/// The pause between tries: short beside the deadline, long enough not to spin.
const PAUSE: Duration = Duration::from_millis(20);

/// What came of [`ask`]: the first reply (`None` when none came by the deadline), and how many queries it took.
pub(crate) struct Asked {
    pub reply: Option<Reply>,
    pub tries: usize,
}

/// Asks `key` (with `payload`, if any) until a reply comes, `timeout` has passed, or `still_there` says the
/// twin is gone.
pub(crate) fn ask(
    session: &Session,
    key: &str,
    payload: Option<&[u8]>,
    timeout: Duration,
    still_there: &dyn Fn() -> bool,
) -> Result<Asked, zenoh::Error> {
    let deadline = Instant::now() + timeout;
    let mut tries = 0;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Ok(Asked { reply: None, tries });
        }
        let get = session
            .get(key)
            .consolidation(ConsolidationMode::None)
            .timeout(left);
        let replies = match payload {
            Some(p) => get.payload(p.to_vec()).wait()?,
            None => get.wait()?,
        };
        tries += 1;
        if let Ok(reply) = replies.recv() {
            return Ok(Asked {
                reply: Some(reply),
                tries,
            });
        }
        // A link that closed ends the query and drops the token together; give the token's loss a moment.
        std::thread::sleep(PAUSE.min(deadline.saturating_duration_since(Instant::now())));
        if !still_there() {
            return Ok(Asked { reply: None, tries });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn session() -> Session {
        let mut config = zenoh::Config::default();
        for (key, value) in [
            ("listen/endpoints", "[]"),
            ("connect/endpoints", "[]"),
            ("scouting/multicast/enabled", "false"),
        ] {
            config.insert_json5(key, value).unwrap();
        }
        zenoh::open(config).wait().unwrap()
    }

    #[test]
    fn a_query_that_reached_no_queryable_is_asked_again_until_its_deadline() {
        let session = session();
        let key = "tuck/test/twin_query/late";
        let nobody = ask(&session, key, None, Duration::from_millis(200), &|| true).unwrap();
        assert!(nobody.reply.is_none());
        assert!(nobody.tries >= 2, "asked {} times", nobody.tries);

        // The queryable comes after the first query has ended with no reply (a declaration on its way).
        let (keep_tx, keep_rx) = std::sync::mpsc::channel::<()>();
        let late = session.clone();
        let server = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(300));
            let _queryable = late
                .declare_queryable(key)
                .callback(|q| {
                    let _ = q.reply(q.key_expr().clone(), "here").wait();
                })
                .wait()
                .unwrap();
            let _ = keep_rx.recv();
        });
        let asked = ask(
            &session,
            key,
            Some(b"payload"),
            Duration::from_secs(30),
            &|| true,
        )
        .unwrap();
        keep_tx.send(()).unwrap();
        server.join().unwrap();
        let reply = asked.reply.expect("a reply once the queryable is there");
        let text = reply
            .result()
            .unwrap()
            .payload()
            .try_to_string()
            .unwrap()
            .into_owned();
        assert_eq!(text, "here");
        assert!(asked.tries >= 2, "asked {} times", asked.tries);
    }

    #[test]
    fn a_twin_gone_is_not_asked_again() {
        let session = session();
        let started = Instant::now();
        let gone = ask(
            &session,
            "tuck/test/twin_query/gone",
            None,
            Duration::from_secs(30),
            &|| false,
        )
        .unwrap();
        assert!(gone.reply.is_none());
        assert_eq!(gone.tries, 1);
        assert!(started.elapsed() < Duration::from_secs(30));
    }
}
