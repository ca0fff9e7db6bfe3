//! MCAP logs of a run, written off the control thread (see docs/logs.md for the channels).
//!
//! The control loop sends one [`CycleRecord`] per cycle through a bounded channel (`try_send`: a full
//! channel drops the record and counts it, the loop never waits for the disk). The writer thread
//! serialises JSON messages on Foxglove-compatible channels into uncompressed chunks and finishes the
//! chunk and flushes the file at least every [`FLUSH_EVERY`], so a killed run keeps everything up to
//! the last flush. Chunks are built in memory and written whole (`disable_seeking`), so the file on
//! disk always ends on a complete record except during that one write. [`Logger::finish`] writes the
//! summary section; it runs on every exit path of `run` (and from `Drop`).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use cdpr_core::nalgebra::{Rotation3, SVector, UnitQuaternion};
use cdpr_core::{MotionPattern, Robot};
use mcap::records::MessageHeader;
use serde_json::{Value, json};

use crate::channels::{
    CHANNELS, EVENTS, FLAGS, LENGTHS, OUTCOME, POSE_ERROR, POSE_EST, POSE_SET, POSE_TRUE, SCENE, SERVO, TENSIONS,
    TIMING,
};
use crate::live::Live;

/// Longest time between two flushes of the file.
pub const FLUSH_EVERY: Duration = Duration::from_millis(500);
/// Capacity of the channel from the control loop, records.
const QUEUE: usize = 8192;
/// Rate of `/cdpr/scene`, Hz (every `ceil(rate / SCENE_HZ)`-th cycle).
pub const SCENE_HZ: f64 = 30.0;

/// How often the live view repeats the static scene (frame and path) for clients that join late.
const LIVE_SCENE_EVERY: Duration = Duration::from_secs(1);

/// Everything logged per control cycle (built once, by `cdpr_host::record::Recorder`).
pub use cdpr_host::record::CycleRecord;

enum Msg {
    Cycle(Box<CycleRecord>),
    Event { t: f64, level: &'static str, text: String },
    Outcome { t: f64, record: Value },
    Finish,
}

/// Handle of the log writer.
pub struct Logger {
    tx: Option<SyncSender<Msg>>,
    thread: Option<JoinHandle<anyhow::Result<LogStats>>>,
    dropped: u64,
    path: PathBuf,
}

/// What was written.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LogStats {
    /// File.
    pub path: String,
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Records the loop dropped because the writer fell behind.
    pub dropped: u64,
    /// `/cdpr/scene` gets every n-th cycle.
    pub scene_every: u64,
}

/// Static description of the run for the log's metadata and the scene.
pub struct LogInfo {
    /// Robot name.
    pub robot: String,
    /// Controller name.
    pub control: String,
    /// Target rate, Hz.
    pub rate_hz: f64,
    /// Planned path (positions x, y, z, m) for the scene.
    pub path: Vec<[f64; 3]>,
    /// Samples of the plan (0: not a plan's run).
    pub plan_samples: usize,
}

/// What the log draws and states of a robot, of any type: its anchors and attachments (m, 3-D; z = 0
/// in the plane), its limits, and how a pose of its pattern places the platform.
#[derive(Clone, Debug)]
pub struct Geometry {
    /// Anchors, world frame.
    pub anchors: Vec<[f64; 3]>,
    /// Attachments, platform frame.
    pub attach: Vec<[f64; 3]>,
    /// Tension limits, N, per cable.
    pub f_min: Vec<f64>,
    /// Tension limits, N, per cable.
    pub f_max: Vec<f64>,
    /// The limits for the log's metadata.
    limits: Vec<(String, String)>,
    /// A pose (the pattern's coordinates) to the platform's position and orientation quaternion
    /// (x, y, z, w).
    frame: Frame,
}

/// A pose (its pattern's coordinates) to a position (m) and an orientation quaternion (x, y, z, w).
type Frame = fn(&[f64]) -> ([f64; 3], [f64; 4]);

impl Geometry {
    /// The positions along `plan` for the scene (at most about 2000 points).
    pub fn path<const N: usize>(&self, plan: &cdpr_core::session::SampledPlan<N>) -> Vec<[f64; 3]> {
        let every = (plan.samples.len() / 2000).max(1);
        plan.samples.iter().step_by(every).map(|s| self.frame(s.pose.as_slice()).0).collect()
    }

    /// The geometry of `robot`.
    pub fn of<P: MotionPattern<N>, const N: usize, const M: usize>(robot: &Robot<P, N, M>) -> Geometry {
        let v = |a: &cdpr_core::nalgebra::Vector3<f64>| [a.x, a.y, a.z];
        Geometry {
            anchors: robot.anchors().iter().map(v).collect(),
            attach: robot.attachments().iter().map(v).collect(),
            f_min: robot.cables().iter().map(|c| c.f_min).collect(),
            f_max: robot.cables().iter().map(|c| c.f_max).collect(),
            limits: limits_metadata(robot),
            frame: frame_of::<P, N>,
        }
    }

    /// Where pose `p` places the platform: position and orientation quaternion (x, y, z, w).
    pub fn frame(&self, p: &[f64]) -> ([f64; 3], [f64; 4]) {
        (self.frame)(p)
    }
}

/// The placement of pose `p` of pattern `P` (the origin for a pose of another size). A planar
/// pattern turns about z by its angle coordinate (the one its moment m_z is), taken as it is.
fn frame_of<P: MotionPattern<N>, const N: usize>(p: &[f64]) -> ([f64; 3], [f64; 4]) {
    if p.len() != N {
        return ([0.0; 3], [0.0, 0.0, 0.0, 1.0]);
    }
    let (pos, rot) = P::placement(&SVector::from_column_slice(p));
    let q = if P::PLANAR {
        let phi = P::AXES.iter().position(|&a| a == 5).map_or(0.0, |i| p[i]);
        [0.0, 0.0, (phi / 2.0).sin(), (phi / 2.0).cos()]
    } else {
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
        [q.i, q.j, q.k, q.w]
    };
    ([pos.x, pos.y, pos.z], q)
}

/// Finishes `logger`, if there is one: its statistics, or why the file could not be finished (a log
/// that cannot be finished does not hide a run's outcome, so this is a message, not an error).
pub fn finish(logger: Option<Logger>) -> (Option<LogStats>, Option<String>) {
    match logger.map(Logger::finish) {
        Some(Ok(s)) => (Some(s), None),
        Some(Err(e)) => (None, Some(format!("finishing the MCAP log failed: {e:#}"))),
        None => (None, None),
    }
}

impl Logger {
    /// Creates the file (if any) and starts the writer thread for it, the live view (if any), or both:
    /// every message goes to each.
    pub fn start(path: Option<&Path>, geometry: Geometry, info: LogInfo, live: Option<Live>) -> anyhow::Result<Logger> {
        let file = match path {
            Some(p) => Some(File::create(p).with_context(|| format!("cannot create log file {}", p.display()))?),
            None => None,
        };
        let (tx, rx) = sync_channel(QUEUE);
        let p = path.map_or(String::new(), |p| p.display().to_string());
        let sinks = Sinks { file, live };
        let thread =
            std::thread::Builder::new().name("cdpr-mcap".into()).spawn(move || writer(sinks, rx, info, geometry, p))?;
        Ok(Logger {
            tx: Some(tx),
            thread: Some(thread),
            dropped: 0,
            path: path.map(Path::to_path_buf).unwrap_or_default(),
        })
    }

    /// Queues one cycle; never blocks.
    pub fn cycle(&mut self, r: CycleRecord) {
        if let Some(tx) = &self.tx {
            match tx.try_send(Msg::Cycle(Box::new(r))) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => self.dropped += 1,
            }
        }
    }

    /// Queues an event line (`/cdpr/events`).
    pub fn event(&mut self, t: f64, level: &'static str, text: impl Into<String>) {
        if let Some(tx) = &self.tx {
            // Events are rare; waiting for room is fine.
            let _ = tx.send(Msg::Event { t, level, text: text.into() });
        }
    }

    /// Records how the run ended (`/cdpr/outcome`, what `report` reads): the outcome, its interrupt
    /// or stop reason, and `message`, at loop time `t` (s).
    pub fn outcome(&mut self, t: f64, outcome: &cdpr_core::session::Outcome, message: Option<&str>) {
        use cdpr_core::session::Outcome as O;
        let (interrupt, reason, cable) = match outcome {
            O::Interrupted(i) => (Some(i.name()), None, None),
            O::SafetyStop(r) => (None, Some(reason_kind(r)), reason_cable(r)),
            O::BusLost { cable } => (None, None, Some(cable + 1)),
            _ => (None, None, None),
        };
        let record = json!({ "outcome": outcome.name(), "interrupt": interrupt, "reason": reason, "cable": cable,
                             "message": message, "t": t });
        if let Some(tx) = &self.tx {
            let _ = tx.send(Msg::Outcome { t, record });
        }
    }

    /// Writes the summary section and closes the file.
    pub fn finish(mut self) -> anyhow::Result<LogStats> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> anyhow::Result<LogStats> {
        if let Some(tx) = self.tx.take() {
            let _ = tx.send(Msg::Finish);
        }
        let mut stats = match self.thread.take() {
            Some(t) => t.join().map_err(|_| anyhow::anyhow!("the log writer thread panicked"))??,
            None => LogStats::default(),
        };
        stats.dropped = self.dropped;
        let _ = &self.path;
        Ok(stats)
    }
}

impl Drop for Logger {
    fn drop(&mut self) {
        let _ = self.finish_inner();
    }
}

/// The robot's limits for the log's metadata (`report` draws them): JSON arrays of cables 1-M, N and
/// m; and its characteristic length, m.
fn limits_metadata<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
) -> Vec<(String, String)> {
    let per_cable = |get: fn(&cdpr_core::robot::Cable) -> f64| -> String {
        serde_json::to_string(&robot.cables().iter().map(get).collect::<Vec<f64>>()).unwrap_or_default()
    };
    vec![
        ("f_min_n".into(), per_cable(|c| c.f_min)),
        ("f_max_n".into(), per_cable(|c| c.f_max)),
        ("length_min_m".into(), per_cable(|c| c.length_min)),
        ("length_max_m".into(), per_cable(|c| c.length_max)),
        // The tracking error weighs rotation by it (`cdpr_core::cycle::pose_distance`).
        ("characteristic_length_m".into(), format!("{}", robot.characteristic_length())),
    ]
}

/// A stop reason's kind, as the outcome record names it.
fn reason_kind(r: &cdpr_core::cycle::StopReason) -> &'static str {
    use cdpr_core::cycle::StopReason as R;
    match r {
        R::Slack { .. } => "slack",
        R::OverTension { .. } => "over_tension",
        R::Alarm { .. } => "alarm",
        R::GoalNotHeld { .. } => "goal_not_held",
        R::Tracking { .. } => "tracking",
        R::EstimateLost { .. } => "estimate_lost",
        R::NoTensionEstimate => "no_tension_estimate",
        R::Controller(_) => "controller",
    }
}

/// The cable (1-based) a stop reason concerns, if one.
fn reason_cable(r: &cdpr_core::cycle::StopReason) -> Option<usize> {
    use cdpr_core::cycle::StopReason as R;
    match r {
        R::Slack { cable, .. }
        | R::OverTension { cable, .. }
        | R::Alarm { cable, .. }
        | R::GoalNotHeld { cable, .. } => Some(cable + 1),
        _ => None,
    }
}

fn stamp(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

/// A placement (position, quaternion x y z w) as a `foxglove.Pose`.
fn placed_json((p, q): ([f64; 3], [f64; 4])) -> Value {
    json!({ "position": { "x": p[0], "y": p[1], "z": p[2] },
            "orientation": { "x": q[0], "y": q[1], "z": q[2], "w": q[3] } })
}

fn pt3(p: &[f64; 3]) -> Value {
    json!({ "x": p[0], "y": p[1], "z": p[2] })
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({ "r": r, "g": g, "b": b, "a": a })
}

fn identity() -> Value {
    placed_json(([0.0; 3], [0.0, 0.0, 0.0, 1.0]))
}

fn line(kind: u8, points: Vec<Value>, thickness: f64, c: Value, colors: Vec<Value>) -> Value {
    json!({ "type": kind, "pose": identity(), "thickness": thickness, "scale_invariant": false,
            "points": points, "color": c, "colors": colors, "indices": [] })
}

fn entity(ns: u64, id: &str, lifetime_ns: u64, lines: Vec<Value>, cubes: Vec<Value>) -> Value {
    json!({ "timestamp": stamp(ns), "frame_id": "world", "id": id, "lifetime": stamp(lifetime_ns), "frame_locked": false,
            "metadata": [], "arrows": [], "cubes": cubes, "spheres": [], "cylinders": [], "lines": lines,
            "triangles": [], "texts": [], "models": [] })
}

/// The static part of the scene: the frame through the anchors and the planned path (m), kept
/// for ever (lifetime 0). `ns`: Unix epoch, ns.
pub fn frame_scene(ns: u64, anchors: &[[f64; 3]], path: &[[f64; 3]]) -> Value {
    let frame_pts: Vec<Value> = anchors.iter().map(pt3).collect();
    let path_pts: Vec<Value> = path.iter().map(pt3).collect();
    let mut static_lines = vec![line(1, frame_pts, 0.01, color(0.6, 0.6, 0.6, 1.0), vec![])];
    if path_pts.len() >= 2 {
        static_lines.push(line(0, path_pts, 0.004, color(0.2, 0.5, 1.0, 0.8), vec![]));
    }
    json!({ "deletions": [], "entities": [entity(ns, "frame", 0, static_lines, vec![])] })
}

/// The robot of `g` at pose `p`: cables from the anchors to the attachments coloured by `tensions` (N;
/// green low, red at the largest f_max), the platform, and a red cube at `set`.
pub fn robot_scene(ns: u64, g: &Geometry, p: &[f64], tensions: &[f64], set: Option<&[f64]>) -> Value {
    let (anchors, attach) = (&g.anchors, &g.attach);
    let f_max = g.f_max.iter().copied().fold(0.0, f64::max);
    let placed = g.frame(p);
    let (pos, q) = placed;
    let rot = UnitQuaternion::from_quaternion(cdpr_core::nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
    let world = |b: &[f64; 3]| {
        let r = rot * cdpr_core::nalgebra::Vector3::from(*b);
        [pos[0] + r.x, pos[1] + r.y, pos[2] + r.z]
    };
    let mut pts = Vec::new();
    let mut cols = Vec::new();
    for i in 0..attach.len().min(anchors.len()) {
        let b = world(&attach[i]);
        pts.push(pt3(&anchors[i]));
        pts.push(pt3(&b));
        let u = (tensions.get(i).copied().unwrap_or(0.0) / f_max).clamp(0.0, 1.0);
        let col = color(u, 0.8 * (1.0 - u), 0.2, 1.0);
        cols.push(col.clone());
        cols.push(col);
    }
    let cables = line(2, pts, 0.003, color(1.0, 0.6, 0.0, 1.0), cols);
    let size = attach.iter().fold(0.0f64, |m, b| m.max(b[0].abs()).max(b[1].abs())) * 2.0;
    let mut cubes = vec![
        json!({ "pose": placed_json(placed), "size": { "x": size, "y": size, "z": 0.005 }, "color": color(0.1, 0.7, 0.9, 0.8) }),
    ];
    if let Some(q) = set {
        cubes.push(json!({ "pose": placed_json(g.frame(q)), "size": { "x": 0.01, "y": 0.01, "z": 0.01 }, "color": color(1.0, 0.1, 0.1, 1.0) }));
    }
    json!({ "deletions": [], "entities": [entity(ns, "robot", 0, vec![cables], cubes)] })
}

/// A `foxglove.PoseInFrame` message in frame `world` of pose `p` of `g`'s pattern.
pub fn pose_message(ns: u64, g: &Geometry, p: &[f64]) -> Value {
    json!({ "timestamp": stamp(ns), "frame_id": "world", "pose": placed_json(g.frame(p)) })
}

/// Where the writer's messages go.
struct Sinks {
    file: Option<File>,
    live: Option<Live>,
}

fn writer(sinks: Sinks, rx: Receiver<Msg>, info: LogInfo, g: Geometry, path: String) -> anyhow::Result<LogStats> {
    let opts = mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .library(concat!("cdpr-cli ", env!("CARGO_PKG_VERSION")))
        .disable_seeking(true)
        .chunk_size(Some(256 * 1024));
    let live = sinks.live;
    let mut file = match sinks.file {
        Some(f) => Some(opts.create(BufWriter::new(f)).context("cannot start the MCAP file")?),
        None => None,
    };
    // The file's channel ids, in the order of CHANNELS.
    let mut ids = [0u16; CHANNELS.len()];
    if let Some(w) = file.as_mut() {
        let no_meta = BTreeMap::new();
        for (k, (topic, schema, body)) in CHANNELS.iter().enumerate() {
            let sid = w.add_schema(schema, "jsonschema", body.as_bytes())?;
            ids[k] = w.add_channel(sid, topic, "json", &no_meta)?;
        }
        let mut meta = BTreeMap::new();
        meta.insert("robot".to_string(), info.robot.clone());
        meta.insert("control".to_string(), info.control.clone());
        meta.insert("rate_hz".to_string(), format!("{}", info.rate_hz));
        meta.insert("plan_samples".to_string(), format!("{}", info.plan_samples));
        meta.extend(g.limits.iter().cloned());
        w.write_metadata(&mcap::records::Metadata { name: "cdpr-run".into(), metadata: meta })?;
    }

    let epoch_ns = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
    let scene_every = (info.rate_hz / SCENE_HZ).ceil().max(1.0) as u64;
    let mut stats = LogStats { path, scene_every, ..LogStats::default() };
    let mut seq = [0u32; CHANNELS.len()];
    let mut put = |file: &mut Option<mcap::Writer<BufWriter<File>>>,
                   stats: &mut LogStats,
                   channel: usize,
                   ns: u64,
                   v: &Value|
     -> anyhow::Result<()> {
        seq[channel] += 1;
        let data = serde_json::to_vec(v)?;
        if let Some(w) = file.as_mut() {
            w.write_to_known_channel(
                &MessageHeader { channel_id: ids[channel], sequence: seq[channel], log_time: ns, publish_time: ns },
                &data,
            )?;
        }
        if let Some(l) = &live {
            l.publish(channel, ns, &data);
        }
        *stats.messages.entry(CHANNELS[channel].0.to_string()).or_insert(0) += 1;
        Ok(())
    };

    let scene0 = frame_scene(epoch_ns, &g.anchors, &info.path);
    put(&mut file, &mut stats, SCENE, epoch_ns, &scene0)?;
    let scene0_bytes = serde_json::to_vec(&scene0)?;

    let mut last_flush = Instant::now();
    let mut last_scene = Instant::now();
    loop {
        let msg = match rx.recv_timeout(FLUSH_EVERY / 2) {
            Ok(m) => Some(m),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => Some(Msg::Finish),
        };
        match msg {
            None => {}
            Some(Msg::Finish) => break,
            Some(Msg::Event { t, level, text }) => {
                let ns = epoch_ns + (t.max(0.0) * 1e9) as u64;
                let lv = match level {
                    "warning" => 3,
                    "error" => 4,
                    _ => 2,
                };
                put(
                    &mut file,
                    &mut stats,
                    EVENTS,
                    ns,
                    &json!({ "timestamp": stamp(ns), "level": lv, "message": text, "name": "cdpr-cli", "file": "", "line": 0 }),
                )?;
            }
            Some(Msg::Outcome { t, mut record }) => {
                let ns = epoch_ns + (t.max(0.0) * 1e9) as u64;
                record["timestamp"] = stamp(ns);
                put(&mut file, &mut stats, OUTCOME, ns, &record)?;
            }
            Some(Msg::Cycle(r)) => {
                let ns = epoch_ns + (r.t.max(0.0) * 1e9) as u64;
                put(
                    &mut file,
                    &mut stats,
                    LENGTHS,
                    ns,
                    &json!({
                    "timestamp": stamp(ns), "cycle": r.cycle, "phase": r.phase,
                    "commanded": r.commanded, "measured": r.measured,
                    "commanded_steps": r.commanded_steps, "measured_steps": r.measured_steps }),
                )?;
                put(
                    &mut file,
                    &mut stats,
                    TENSIONS,
                    ns,
                    &json!({
                    "timestamp": stamp(ns), "cycle": r.cycle, "desired": r.tension_set, "estimated": r.tension_est, "true": r.tension_true,
                    "f_min": g.f_min, "f_max": g.f_max }),
                )?;
                let f = r.flags;
                put(
                    &mut file,
                    &mut stats,
                    FLAGS,
                    ns,
                    &json!({
                    "timestamp": stamp(ns), "cycle": r.cycle, "slack": f.slack, "over_tension": f.over_tension,
                    "alarm": f.alarm, "goal_mismatch": f.goal_mismatch, "saturated": f.saturated,
                    "pose_saturated": f.pose_saturated, "infeasible": f.infeasible, "tracking": f.tracking,
                    "estimate_lost": f.estimate_lost }),
                )?;
                put(&mut file, &mut stats, POSE_SET, ns, &pose_message(ns, &g, &r.pose_set))?;
                put(&mut file, &mut stats, POSE_EST, ns, &pose_message(ns, &g, &r.pose_est))?;
                if let Some(p) = &r.pose_true {
                    put(&mut file, &mut stats, POSE_TRUE, ns, &pose_message(ns, &g, p))?;
                }
                // The errors the live view and the plots want, computed once here (Foxglove's plots
                // cannot subtract two topics): estimate and truth minus the set pose, in the
                // pattern's coordinates (m and rad).
                let minus = |a: &Vec<f64>| a.iter().zip(&r.pose_set).map(|(a, s)| a - s).collect::<Vec<f64>>();
                put(
                    &mut file,
                    &mut stats,
                    POSE_ERROR,
                    ns,
                    &json!({ "timestamp": stamp(ns), "cycle": r.cycle, "estimate": minus(&r.pose_est),
                             "true": r.pose_true.as_ref().map(minus), "tracking": r.tracking_error }),
                )?;
                put(
                    &mut file,
                    &mut stats,
                    TIMING,
                    ns,
                    &json!({
                    "timestamp": stamp(ns), "cycle": r.cycle, "t": r.t, "period": r.period, "jitter": r.jitter,
                    "bus_time": r.bus_time, "compute_time": r.compute_time }),
                )?;
                let servos: Vec<Value> = r.servo.iter().enumerate().map(|(i, s)| {
                    json!({ "id": i + 1, "position": r.measured_steps.get(i), "speed": s.speed, "load": s.load,
                            "current": s.current, "voltage": s.voltage, "temperature": s.temperature, "status": s.status })
                }).collect();
                put(
                    &mut file,
                    &mut stats,
                    SERVO,
                    ns,
                    &json!({ "timestamp": stamp(ns), "cycle": r.cycle, "servos": servos }),
                )?;
                if r.cycle % scene_every == 0 {
                    let f = r.tension_est.as_ref().unwrap_or(&r.tension_set);
                    let scene = robot_scene(ns, &g, &r.pose_est, f, Some(&r.pose_set));
                    put(&mut file, &mut stats, SCENE, ns, &scene)?;
                }
            }
        }
        if last_flush.elapsed() >= FLUSH_EVERY {
            if let Some(w) = file.as_mut() {
                w.flush()?;
            }
            last_flush = Instant::now();
        }
        // Entities of lifetime 0 stay in a client once received: a client that connected after the
        // start gets the frame and the path from this repeat (the file has it once).
        if let Some(l) = live.as_ref().filter(|_| last_scene.elapsed() >= LIVE_SCENE_EVERY) {
            l.publish(SCENE, epoch_ns, &scene0_bytes);
            last_scene = Instant::now();
        }
    }
    if let Some(w) = file.as_mut() {
        w.finish()?;
    }
    Ok(stats)
}
