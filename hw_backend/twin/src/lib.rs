//! The digital twin: tuck's simulator (`SimBackend`) served over exactly the robot's protocol, so the hardware
//! path is tested end to end. One zenoh session carries two nodes, each with its liveliness token: the camera
//! (frames at a set rate) and the arm (the execute queryable, the e-stop subscriber, the state publisher).
//! Two twin-only queryables add what a simulator has and a robot has not: ground truth and the episode score.
//!
//! Frames. The twin renders a frame when the world has changed and the arm is at rest, and republishes it at the
//! set rate with a fresh `seq` and stamp (the world is static between manipulations, so the image is still
//! true). While the arm moves the camera sends nothing: rendering mid-motion at wall-clock times would make the
//! simulated sensor noise, and with it perception, depend on timing; this way a run over the twin is as
//! deterministic as one on the simulator.
//!
//! Captures. The simulator seeds each frame's sensor noise with the number of frames rendered before it, and
//! in process it renders one per observation. So that an episode over the twin is the episode in process, a
//! frame counts (advances that number) only when an observer claims it on `twin/capture`: the stream's own
//! renders are drawn as the next capture would be and leave the count alone, and a second capture of an
//! unchanged world renders afresh, as a second observation in process does.

mod arm;
mod camera;

use arm::{execute, reply};
use camera::stream;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tuck_api::{Backend, BackendOptions, Value};
use tuck_hw::link::LinkOptions;
use tuck_hw::protocol::{
    self, ArmMode, ArmState, CameraInfo, Capture, ExecuteRequest, ExecuteStatus, Keys, Report,
    Truth, TruthRequest,
};
use tuck_sim::world::World;
use tuck_sim::SimBackend;
use zenoh::bytes::ZBytes;
use zenoh::qos::CongestionControl;
use zenoh::query::Query;
use zenoh::{Session, Wait};

#[derive(Clone, Debug)]
pub struct TwinOptions {
    pub scenario: String,
    pub seed: u64,
    pub robot: String,
    pub link: LinkOptions,
    /// Camera frames per second.
    pub fps: f64,
    /// Wall seconds per simulated second while the arm moves (1 = real time, 0 = as fast as it computes).
    pub pace: f64,
    /// Serve the arm (false: a camera-only robot, for the 'unavailable' path).
    pub arm: bool,
    /// Serve ground truth on `twin/truth`.
    pub truth: bool,
}

impl TwinOptions {
    pub fn new(scenario: &str, seed: u64) -> TwinOptions {
        TwinOptions {
            scenario: scenario.into(),
            seed,
            robot: "robot".into(),
            link: LinkOptions::default(),
            fps: 10.0,
            pace: 0.0,
            arm: true,
            truth: true,
        }
    }
}

/// The latest render and the first frame `seq` published from it.
struct Render {
    rgb: ZBytes,
    depth: ZBytes,
    info: CameraInfo,
    width: u32,
    height: u32,
    truth: BTreeMap<String, Value>,
    first_seq: Option<u64>,
    /// The world with this frame counted (see "Captures" above), until an observer claims the frame.
    uncounted: Option<Box<World>>,
}

struct WorldState {
    sim: SimBackend,
    /// The world changed since `render`.
    dirty: bool,
    moving: Option<(u64, f32)>,
    render: Option<Render>,
    seq: u64,
    /// A capture waits for the camera to publish it.
    publish_now: bool,
}

struct Shared {
    world: Mutex<WorldState>,
    /// Wakes the camera early (a capture to publish, or quitting).
    wake: Condvar,
    epoch: Instant,
    estop: AtomicBool,
    quit: AtomicBool,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, WorldState> {
        self.world.lock().unwrap_or_else(|p| p.into_inner())
    }
    fn now_ns(&self) -> u64 {
        self.epoch.elapsed().as_nanos() as u64
    }
}

/// A running twin; dropping it stops its threads and closes the session.
pub struct Twin {
    session: Session,
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
    _keep: Vec<Box<dyn std::any::Any + Send + Sync>>,
}

fn render(sim: &mut SimBackend) -> Result<Render, String> {
    let obs = sim.observe().map_err(|e| e.to_string())?;
    Ok(Render {
        width: obs.rgb.width,
        height: obs.rgb.height,
        rgb: ZBytes::from(obs.rgb.data),
        depth: ZBytes::from(protocol::depth_to_bytes(&obs.depth.data)),
        info: CameraInfo {
            seq: 0,
            stamp_ns: 0,
            camera: obs.camera,
            workspace: obs.workspace,
        },
        truth: obs.ground_truth,
        first_seq: None,
        uncounted: None,
    })
}

/// Renders the world as it is now into the frame the camera republishes, without counting the frame: the
/// world keeps its frame count, and the world with the frame counted waits in the render for a capture.
fn rerender(w: &mut WorldState) {
    let before = w.sim.world.clone();
    match render(&mut w.sim) {
        Ok(mut r) => {
            r.uncounted = Some(Box::new(std::mem::replace(&mut w.sim.world, before)));
            w.render = Some(r);
        }
        Err(e) => {
            w.sim.world = before;
            eprintln!("tuck-twin: render failed: {e}");
        }
    }
    w.dirty = false;
}

/// One observer's capture: the frame the in-process simulator would render for this observation. Returns the
/// first frame-set `seq` that shows it.
fn capture(w: &mut WorldState) -> Result<u64, String> {
    if w.moving.is_some() {
        return Err("the arm is moving: the twin captures the world at rest".into());
    }
    if w.dirty || w.render.is_none() {
        rerender(w);
    }
    let next_seq = w.seq + 1;
    let counted = w.render.as_mut().and_then(|r| r.uncounted.take());
    let from_seq = match counted {
        // The frame being streamed, unclaimed: it was drawn as this capture, so it becomes it.
        Some(world) => {
            w.sim.world = *world;
            w.render
                .as_ref()
                .and_then(|r| r.first_seq)
                .unwrap_or(next_seq)
        }
        // Claimed by an earlier observation: a new frame, with noise of its own.
        None => {
            w.render = Some(render(&mut w.sim)?);
            next_seq
        }
    };
    w.publish_now = true;
    Ok(from_seq)
}

impl Twin {
    pub fn serve(options: TwinOptions) -> Result<Twin, String> {
        let keys = Keys::new(&options.robot)?;
        if !(options.fps > 0.0 && options.fps <= 100.0) {
            return Err(format!("fps {} must be in (0, 100]", options.fps));
        }
        let sim = SimBackend::new(&BackendOptions {
            scenario: Some(options.scenario.clone()),
            seed: options.seed,
            settings: BTreeMap::new(),
        })
        .map_err(|e| format!("scenario `{}`: {e}", options.scenario))?;
        let mut config = options.link.to_config()?;
        // A frame set (2 MB, many fragments) may take up to a second to go out on a loaded machine before it is
        // dropped (zenoh's default deadline, 50 ms, drops most of them there); it never stalls the link.
        config
            .insert_json5(
                "transport/link/tx/queue/congestion_control/drop/max_wait_before_drop_fragments",
                "1000000",
            )
            .map_err(|e| format!("zenoh config: {e}"))?;
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| format!("cannot open the zenoh session: {e}"))?;
        let mut world = WorldState {
            sim,
            dirty: true,
            moving: None,
            render: None,
            seq: 0,
            publish_now: false,
        };
        rerender(&mut world);
        let shared = Arc::new(Shared {
            world: Mutex::new(world),
            wake: Condvar::new(),
            epoch: Instant::now(),
            estop: AtomicBool::new(false),
            quit: AtomicBool::new(false),
        });
        let zerr = |what: &str| {
            let what = what.to_string();
            move |e: zenoh::Error| format!("{what}: {e}")
        };
        let mut keep: Vec<Box<dyn std::any::Any + Send + Sync>> = Vec::new();
        let mut threads = Vec::new();

        // The twin's own token first: a peer that sees its frames then knows a twin serves it (see
        // `Keys::twin_alive`). Without ground truth the twin passes for a real robot and declares none.
        if options.truth {
            keep.push(Box::new(
                session
                    .liveliness()
                    .declare_token(keys.twin_alive())
                    .wait()
                    .map_err(zerr("twin token"))?,
            ));
        }
        // The camera node.
        keep.push(Box::new(
            session
                .liveliness()
                .declare_token(keys.camera_alive())
                .wait()
                .map_err(zerr("camera token"))?,
        ));
        // Dropping, as a real camera does (PROTOCOL.md, "Frames"): a reader that falls behind loses frame sets,
        // never the link. Blocking stalled the link under load until zenoh closed it after 5 s, and every query
        // in flight (ground truth, the report) ended with no reply.
        let publisher = |key: String| {
            session
                .declare_publisher(key.clone())
                .congestion_control(CongestionControl::Drop)
                .wait()
                .map_err(zerr(&key))
        };
        let (rgb_pub, depth_pub, info_pub) = (
            publisher(keys.rgb())?,
            publisher(keys.depth())?,
            publisher(keys.info())?,
        );
        // The camera starts streaming last, once every queryable is declared: a peer that sees frames can
        // also reach the twin's capture and truth.
        let camera = {
            let shared = shared.clone();
            let period = Duration::from_secs_f64(1.0 / options.fps);
            move || stream(&shared, period, [rgb_pub, depth_pub, info_pub])
        };

        // The arm node.
        if options.arm {
            keep.push(Box::new(
                session
                    .liveliness()
                    .declare_token(keys.arm_alive())
                    .wait()
                    .map_err(zerr("arm token"))?,
            ));
            let state_pub = Arc::new(
                session
                    .declare_publisher(keys.arm_state())
                    .wait()
                    .map_err(zerr("arm state"))?,
            );
            {
                let shared = shared.clone();
                keep.push(Box::new(
                    session
                        .declare_subscriber(keys.estop())
                        .callback(move |sample| {
                            if protocol::decode::<protocol::EStop>(
                                &sample.payload().to_bytes(),
                                "e-stop",
                            )
                            .is_ok()
                            {
                                shared.estop.store(true, Ordering::SeqCst);
                            }
                        })
                        .wait()
                        .map_err(zerr("e-stop"))?,
                ));
            }
            let busy = Arc::new(AtomicBool::new(false));
            let (tx, rx) = mpsc::channel::<(Query, ExecuteRequest)>();
            {
                let busy = busy.clone();
                let shared = shared.clone();
                keep.push(Box::new(
                    session
                        .declare_queryable(keys.execute())
                        .callback(move |query| {
                            let decoded = query
                                .payload()
                                .ok_or_else(|| "execute request without a payload".to_string())
                                .and_then(|p| {
                                    protocol::decode::<ExecuteRequest>(
                                        &p.to_bytes(),
                                        "execute request",
                                    )
                                    .map_err(|e| e.to_string())
                                });
                            let reject = |id, reason: String| {
                                reply(&query, id, shared.now_ns(), ExecuteStatus::Rejected(reason))
                            };
                            match decoded {
                                Err(e) => reject(0, e),
                                Ok(req) if busy.swap(true, Ordering::SeqCst) => reject(
                                    req.id,
                                    "the arm is busy with another manipulation".into(),
                                ),
                                Ok(req) => {
                                    let _ = tx.send((query, req));
                                }
                            }
                        })
                        .wait()
                        .map_err(zerr("execute"))?,
                ));
            }
            {
                let shared = shared.clone();
                let state_pub = state_pub.clone();
                let pace = options.pace;
                threads.push(std::thread::spawn(move || {
                    while let Ok((query, req)) = rx.recv() {
                        let last = execute(&shared, &query, &req, pace, &|mode| {
                            let _ = state_pub
                                .put(protocol::encode(&ArmState {
                                    stamp_ns: shared.now_ns(),
                                    mode,
                                }))
                                .wait();
                        });
                        // Free before the final reply: a caller may send its next request the moment it
                        // has it.
                        busy.store(false, Ordering::SeqCst);
                        reply(&query, req.id, shared.now_ns(), last);
                        drop(query);
                    }
                }));
            }
            {
                // The state heartbeat.
                let shared = shared.clone();
                threads.push(std::thread::spawn(move || {
                    while !shared.quit.load(Ordering::SeqCst) {
                        let mode = match shared.lock().moving {
                            Some((id, progress)) => ArmMode::Moving { id, progress },
                            None => ArmMode::Idle,
                        };
                        let _ = state_pub
                            .put(protocol::encode(&ArmState {
                                stamp_ns: shared.now_ns(),
                                mode,
                            }))
                            .wait();
                        for _ in 0..10 {
                            if shared.quit.load(Ordering::SeqCst) {
                                break;
                            }
                            std::thread::sleep(Duration::from_millis(50));
                        }
                    }
                }));
            }
        }

        // Twin-only queryables.
        {
            let shared = shared.clone();
            keep.push(Box::new(
                session
                    .declare_queryable(keys.twin_report())
                    .callback(move |query| {
                        let shared = shared.clone();
                        std::thread::spawn(move || {
                            let figures = shared.lock().sim.episode_report();
                            let _ = query
                                .reply(
                                    query.key_expr().clone(),
                                    protocol::encode(&Report { figures }),
                                )
                                .wait();
                        });
                    })
                    .wait()
                    .map_err(zerr("report"))?,
            ));
        }
        {
            let shared = shared.clone();
            keep.push(Box::new(
                session
                    .declare_queryable(keys.twin_capture())
                    .callback(move |query| {
                        let shared = shared.clone();
                        // Rendering takes a while: off zenoh's threads.
                        std::thread::spawn(move || {
                            let captured = capture(&mut shared.lock());
                            shared.wake.notify_all();
                            let _ = match captured {
                                Ok(from_seq) => query
                                    .reply(
                                        query.key_expr().clone(),
                                        protocol::encode(&Capture { from_seq }),
                                    )
                                    .wait(),
                                Err(e) => query.reply_err(e).wait(),
                            };
                        });
                    })
                    .wait()
                    .map_err(zerr("capture"))?,
            ));
        }
        if options.truth {
            let shared = shared.clone();
            keep.push(Box::new(
                session
                    .declare_queryable(keys.twin_truth())
                    .callback(move |query| {
                        let shared = shared.clone();
                        std::thread::spawn(move || {
                            let Some(Ok(req)) = query.payload().map(|p| {
                                protocol::decode::<TruthRequest>(&p.to_bytes(), "truth request")
                            }) else {
                                let _ = query.reply_err("malformed truth request").wait();
                                return;
                            };
                            let w = shared.lock();
                            let truth = w.render.as_ref().and_then(|r| {
                                (w.moving.is_none()
                                    && !w.dirty
                                    && r.first_seq.is_some_and(|f| f <= req.seq)
                                    && req.seq <= w.seq)
                                    .then(|| r.truth.clone())
                            });
                            drop(w);
                            let _ = query
                                .reply(
                                    query.key_expr().clone(),
                                    protocol::encode(&Truth {
                                        seq: req.seq,
                                        truth,
                                    }),
                                )
                                .wait();
                        });
                    })
                    .wait()
                    .map_err(zerr("truth"))?,
            ));
        }
        threads.push(std::thread::spawn(camera));
        Ok(Twin {
            session,
            shared,
            threads,
            _keep: keep,
        })
    }

    /// Where the twin listens (`tcp/127.0.0.1:PORT`), as peers should connect.
    pub fn locators(&self) -> Vec<String> {
        self.session
            .info()
            .locators()
            .wait()
            .iter()
            .map(|l| l.to_string())
            .collect()
    }

    /// The twin's clock (the one its frame stamps and `settled_ns` are on), nanoseconds.
    pub fn now_ns(&self) -> u64 {
        self.shared.now_ns()
    }

    /// The simulator's episode figures now.
    pub fn report(&self) -> BTreeMap<String, Value> {
        self.shared.lock().sim.episode_report()
    }
}

impl Drop for Twin {
    fn drop(&mut self) {
        self.shared.quit.store(true, Ordering::SeqCst);
        self.shared.wake.notify_all();
        self._keep.clear();
        for t in self.threads.drain(..) {
            // The arm worker ends when the queryable (and with it the channel's sender) is gone.
            let _ = t.join();
        }
        let _ = self.session.close().wait();
    }
}
