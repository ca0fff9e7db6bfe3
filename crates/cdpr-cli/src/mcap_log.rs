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
use cdpr_core::SeedRobot;
use mcap::records::MessageHeader;
use serde_json::{Value, json};

use crate::live::Live;

/// Longest time between two flushes of the file.
pub const FLUSH_EVERY: Duration = Duration::from_millis(500);
/// Capacity of the channel from the control loop, records.
const QUEUE: usize = 8192;
/// Rate of `/cdpr/scene`, Hz (every `ceil(rate / SCENE_HZ)`-th cycle).
pub const SCENE_HZ: f64 = 30.0;

/// The channels of the log and of the live view, in one place: topic, schema name, JSON Schema. The
/// writer refers to them by their index here ([`LENGTHS`], ...).
pub const CHANNELS: [(&str, &str, &str); 11] = [
    ("/cdpr/cables/length", "cdpr.CableLengths", schemas::CABLE_LENGTHS),
    ("/cdpr/cables/tension", "cdpr.CableTensions", schemas::CABLE_TENSIONS),
    ("/cdpr/pose/set", "foxglove.PoseInFrame", schemas::POSE_IN_FRAME),
    ("/cdpr/pose/estimated", "foxglove.PoseInFrame", schemas::POSE_IN_FRAME),
    ("/cdpr/pose/true", "foxglove.PoseInFrame", schemas::POSE_IN_FRAME),
    ("/cdpr/timing", "cdpr.LoopTiming", schemas::LOOP_TIMING),
    ("/cdpr/flags", "cdpr.CycleFlags", schemas::CYCLE_FLAGS),
    ("/cdpr/servo/status", "cdpr.ServoStatus", schemas::SERVO_STATUS),
    ("/cdpr/scene", "foxglove.SceneUpdate", schemas::SCENE_UPDATE),
    ("/cdpr/events", "foxglove.Log", schemas::LOG),
    ("/cdpr/pose/error", "cdpr.PoseError", schemas::POSE_ERROR),
];
const LENGTHS: usize = 0;
pub const TENSIONS: usize = 1;
const POSE_SET: usize = 2;
const POSE_EST: usize = 3;
pub const POSE_TRUE: usize = 4;
const TIMING: usize = 5;
const FLAGS: usize = 6;
const SERVO: usize = 7;
pub const SCENE: usize = 8;
const EVENTS: usize = 9;
const POSE_ERROR: usize = 10;
/// How often the live view repeats the static scene (frame and path) for clients that join late.
const LIVE_SCENE_EVERY: Duration = Duration::from_secs(1);

/// Everything logged per control cycle. SI units.
#[derive(Clone, Debug)]
pub struct CycleRecord {
    /// Cycle number from 0.
    pub cycle: u64,
    /// Loop time of the cycle's start, s.
    pub t: f64,
    /// Plan segment (`ramp`, `circle`, `stop`, `hold`, ...).
    pub phase: &'static str,
    /// Commanded (rest) lengths, m.
    pub commanded: [f64; 4],
    /// Commanded winch steps.
    pub commanded_steps: [i32; 4],
    /// Lengths from the encoders, m.
    pub measured: [f64; 4],
    /// Encoder steps.
    pub measured_steps: [i32; 4],
    /// Planned tensions, N.
    pub tension_set: [f64; 4],
    /// Estimated tensions (from the servo loads), N, if sensed.
    pub tension_est: Option<[f64; 4]>,
    /// True tensions of the simulated plant, N, if known.
    pub tension_true: Option<[f64; 4]>,
    /// Set pose (x, y, phi).
    pub pose_set: [f64; 3],
    /// Pose from FK on the encoder lengths.
    pub pose_est: [f64; 3],
    /// True pose of the simulated plant, if known.
    pub pose_true: Option<[f64; 3]>,
    /// The cycle's flags (`control_loop::flag_bits`): slack, over-tension, alarm, goal-mismatch and
    /// saturated masks, then pose-saturated, infeasible, tracking and estimate-lost as 0/1.
    pub flags: [u32; 9],
    /// Period since the previous cycle, s.
    pub period: f64,
    /// Lateness of the cycle's start against its deadline, s.
    pub jitter: f64,
    /// Bus transaction time, s.
    pub bus_time: f64,
    /// Controller and bookkeeping time, s.
    pub compute_time: f64,
    /// Per servo: speed (steps/s), load (0.1 %), current (6.5 mA counts), voltage (0.1 V), temperature
    /// (degC), status bits.
    pub servo: [[i32; 6]; 4],
}

enum Msg {
    Cycle(Box<CycleRecord>),
    Event { t: f64, level: &'static str, text: String },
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
    /// Planned path (x, y) for the scene.
    pub path_xy: Vec<[f64; 2]>,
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
    pub fn start(path: Option<&Path>, robot: &SeedRobot, info: LogInfo, live: Option<Live>) -> anyhow::Result<Logger> {
        let file = match path {
            Some(p) => Some(File::create(p).with_context(|| format!("cannot create log file {}", p.display()))?),
            None => None,
        };
        let (tx, rx) = sync_channel(QUEUE);
        let anchors: Vec<[f64; 2]> = (0..4).map(|i| [robot.cable(i).anchor.x, robot.cable(i).anchor.y]).collect();
        let attach: Vec<[f64; 2]> =
            (0..4).map(|i| [robot.cable(i).attachment.x, robot.cable(i).attachment.y]).collect();
        let f_max = robot.cable(0).f_max;
        let bounds = Bounds {
            f_min: std::array::from_fn(|i| robot.cable(i).f_min),
            f_max: std::array::from_fn(|i| robot.cable(i).f_max),
        };
        let limits = limits_metadata(robot);
        let p = path.map_or(String::new(), |p| p.display().to_string());
        let sinks = Sinks { file, live, bounds };
        let thread = std::thread::Builder::new()
            .name("cdpr-mcap".into())
            .spawn(move || writer(sinks, rx, info, limits, anchors, attach, f_max, p))?;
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

/// The robot's limits for the log's metadata (`report` draws them): JSON arrays of cables 1-4, N and
/// m; and its characteristic length, m.
fn limits_metadata(robot: &SeedRobot) -> Vec<(String, String)> {
    let per_cable = |get: fn(&cdpr_core::robot::Cable) -> f64| -> String {
        serde_json::to_string(&(0..4).map(|i| get(robot.cable(i))).collect::<Vec<f64>>()).unwrap_or_default()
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

fn stamp(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn quat(phi: f64) -> Value {
    json!({ "x": 0.0, "y": 0.0, "z": (phi / 2.0).sin(), "w": (phi / 2.0).cos() })
}

fn pose_json(p: &[f64; 3]) -> Value {
    json!({ "position": { "x": p[0], "y": p[1], "z": 0.0 }, "orientation": quat(p[2]) })
}

fn pt(x: f64, y: f64) -> Value {
    json!({ "x": x, "y": y, "z": 0.0 })
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({ "r": r, "g": g, "b": b, "a": a })
}

fn identity() -> Value {
    pose_json(&[0.0, 0.0, 0.0])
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

/// The static part of the scene: the frame through the anchors and the planned path (x, y, m), kept
/// for ever (lifetime 0). `ns`: Unix epoch, ns.
pub fn frame_scene(ns: u64, anchors: &[[f64; 2]], path_xy: &[[f64; 2]]) -> Value {
    let frame_pts: Vec<Value> = anchors.iter().map(|a| pt(a[0], a[1])).collect();
    let path_pts: Vec<Value> = path_xy.iter().map(|p| pt(p[0], p[1])).collect();
    let mut static_lines = vec![line(1, frame_pts, 0.01, color(0.6, 0.6, 0.6, 1.0), vec![])];
    if path_pts.len() >= 2 {
        static_lines.push(line(0, path_pts, 0.004, color(0.2, 0.5, 1.0, 0.8), vec![]));
    }
    json!({ "deletions": [], "entities": [entity(ns, "frame", 0, static_lines, vec![])] })
}

/// The robot at pose `p` (x, y, phi): cables from the anchors to the attachments (platform frame, m)
/// coloured by `tensions` (N; green low, red at `f_max`), the platform, and a red cube at `set`.
pub fn robot_scene(
    ns: u64,
    anchors: &[[f64; 2]],
    attach: &[[f64; 2]],
    f_max: f64,
    p: &[f64; 3],
    tensions: &[f64; 4],
    set: Option<&[f64; 3]>,
) -> Value {
    let (c, s) = (p[2].cos(), p[2].sin());
    let world = |b: &[f64; 2]| [p[0] + c * b[0] - s * b[1], p[1] + s * b[0] + c * b[1]];
    let mut pts = Vec::new();
    let mut cols = Vec::new();
    for i in 0..4 {
        let b = world(&attach[i]);
        pts.push(pt(anchors[i][0], anchors[i][1]));
        pts.push(pt(b[0], b[1]));
        let u = (tensions[i] / f_max).clamp(0.0, 1.0);
        let col = color(u, 0.8 * (1.0 - u), 0.2, 1.0);
        cols.push(col.clone());
        cols.push(col);
    }
    let cables = line(2, pts, 0.003, color(1.0, 0.6, 0.0, 1.0), cols);
    let size = attach.iter().fold(0.0f64, |m, b| m.max(b[0].abs()).max(b[1].abs())) * 2.0;
    let mut cubes = vec![
        json!({ "pose": pose_json(p), "size": { "x": size, "y": size, "z": 0.005 }, "color": color(0.1, 0.7, 0.9, 0.8) }),
    ];
    if let Some(q) = set {
        cubes.push(json!({ "pose": pose_json(q), "size": { "x": 0.01, "y": 0.01, "z": 0.01 }, "color": color(1.0, 0.1, 0.1, 1.0) }));
    }
    json!({ "deletions": [], "entities": [entity(ns, "robot", 0, vec![cables], cubes)] })
}

/// A `foxglove.PoseInFrame` message in frame `world`.
pub fn pose_message(ns: u64, p: &[f64; 3]) -> Value {
    json!({ "timestamp": stamp(ns), "frame_id": "world", "pose": pose_json(p) })
}

/// Where the writer's messages go.
struct Sinks {
    file: Option<File>,
    live: Option<Live>,
    bounds: Bounds,
}

/// The cables' tension limits, N, repeated in every tension message so that a plot of the live view
/// (or of the file) can draw them beside the tensions.
struct Bounds {
    f_min: [f64; 4],
    f_max: [f64; 4],
}

#[allow(clippy::too_many_arguments)]
fn writer(
    sinks: Sinks,
    rx: Receiver<Msg>,
    info: LogInfo,
    limits: Vec<(String, String)>,
    anchors: Vec<[f64; 2]>,
    attach: Vec<[f64; 2]>,
    f_max: f64,
    path: String,
) -> anyhow::Result<LogStats> {
    let opts = mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .library(concat!("cdpr-cli ", env!("CARGO_PKG_VERSION")))
        .disable_seeking(true)
        .chunk_size(Some(256 * 1024));
    let (live, bounds) = (sinks.live, sinks.bounds);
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
        meta.extend(limits);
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

    let scene0 = frame_scene(epoch_ns, &anchors, &info.path_xy);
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
                    "f_min": bounds.f_min, "f_max": bounds.f_max }),
                )?;
                let f = r.flags;
                put(
                    &mut file,
                    &mut stats,
                    FLAGS,
                    ns,
                    &json!({
                    "timestamp": stamp(ns), "cycle": r.cycle, "slack": f[0], "over_tension": f[1], "alarm": f[2],
                    "goal_mismatch": f[3], "saturated": f[4], "pose_saturated": f[5] != 0, "infeasible": f[6] != 0,
                    "tracking": f[7] != 0, "estimate_lost": f[8] != 0 }),
                )?;
                put(&mut file, &mut stats, POSE_SET, ns, &pose_message(ns, &r.pose_set))?;
                put(&mut file, &mut stats, POSE_EST, ns, &pose_message(ns, &r.pose_est))?;
                if let Some(p) = r.pose_true {
                    put(&mut file, &mut stats, POSE_TRUE, ns, &pose_message(ns, &p))?;
                }
                // The errors the live view and the plots want, computed once here (Foxglove's plots
                // cannot subtract two topics): estimate and truth minus the set pose, m and rad.
                let minus = |a: &[f64; 3]| [a[0] - r.pose_set[0], a[1] - r.pose_set[1], a[2] - r.pose_set[2]];
                put(
                    &mut file,
                    &mut stats,
                    POSE_ERROR,
                    ns,
                    &json!({ "timestamp": stamp(ns), "cycle": r.cycle, "estimate": minus(&r.pose_est),
                             "true": r.pose_true.as_ref().map(minus) }),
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
                let servos: Vec<Value> = (0..4).map(|i| {
                    let s = r.servo[i];
                    json!({ "id": i + 1, "position": r.measured_steps[i], "speed": s[0], "load": s[1], "current": s[2],
                            "voltage": s[3] as f64 / 10.0, "temperature": s[4], "status": s[5] })
                }).collect();
                put(
                    &mut file,
                    &mut stats,
                    SERVO,
                    ns,
                    &json!({ "timestamp": stamp(ns), "cycle": r.cycle, "servos": servos }),
                )?;
                if r.cycle % scene_every == 0 {
                    let f: [f64; 4] = r.tension_est.unwrap_or(r.tension_set);
                    let scene = robot_scene(ns, &anchors, &attach, f_max, &r.pose_est, &f, Some(&r.pose_set));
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

/// JSON Schemas of the channels (Foxglove's for `foxglove.*`, abridged to the fields we write).
mod schemas {
    pub const CABLE_LENGTHS: &str = r#"{"title":"cdpr.CableLengths","description":"Commanded and measured cable lengths (m) and winch steps, cables 1-4","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"phase":{"type":"string"},"commanded":{"type":"array","items":{"type":"number"}},"measured":{"type":"array","items":{"type":"number"}},"commanded_steps":{"type":"array","items":{"type":"integer"}},"measured_steps":{"type":"array","items":{"type":"integer"}}}}"#;
    pub const CABLE_TENSIONS: &str = r#"{"title":"cdpr.CableTensions","description":"Desired (planned), estimated and (simulated plant only) true cable tensions (N), cables 1-4; null when not known; the cables' limits f_min and f_max (N)","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"desired":{"type":["array","null"],"items":{"type":"number"}},"estimated":{"type":["array","null"],"items":{"type":"number"}},"true":{"type":["array","null"],"items":{"type":"number"}},"f_min":{"type":"array","items":{"type":"number"}},"f_max":{"type":"array","items":{"type":"number"}}}}"#;
    pub const POSE_ERROR: &str = r#"{"title":"cdpr.PoseError","description":"Pose errors of the cycle against its set pose: estimate (FK on the encoders) minus set, and (simulated plant only) true minus set; [dx, dy, dphi] in m, m, rad","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"estimate":{"type":"array","items":{"type":"number"}},"true":{"type":["array","null"],"items":{"type":"number"}}}}"#;
    pub const CYCLE_FLAGS: &str = r#"{"title":"cdpr.CycleFlags","description":"Flags of the control cycle: per-cable bit masks (bit i = cable i+1) of slack, over-tension (estimate above f_max), servo alarm, goal not held and saturated force-loop correction; whole-robot booleans for a saturated position-loop correction, infeasible planned tensions, tracking error above the limit and a lost pose estimate","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"slack":{"type":"integer"},"over_tension":{"type":"integer"},"alarm":{"type":"integer"},"goal_mismatch":{"type":"integer"},"saturated":{"type":"integer"},"pose_saturated":{"type":"boolean"},"infeasible":{"type":"boolean"},"tracking":{"type":"boolean"},"estimate_lost":{"type":"boolean"}}}"#;
    pub const LOOP_TIMING: &str = r#"{"title":"cdpr.LoopTiming","description":"Control-loop timing, s","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"t":{"type":"number"},"period":{"type":"number"},"jitter":{"type":"number"},"bus_time":{"type":"number"},"compute_time":{"type":"number"}}}"#;
    pub const SERVO_STATUS: &str = r#"{"title":"cdpr.ServoStatus","description":"Feedback of servos 1-4: position (steps), speed (steps/s), load (0.1 % duty), current (6.5 mA counts), voltage (V), temperature (degC), status (alarm bits of register 65)","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"cycle":{"type":"integer"},"servos":{"type":"array","items":{"type":"object","properties":{"id":{"type":"integer"},"position":{"type":"integer"},"speed":{"type":"integer"},"load":{"type":"integer"},"current":{"type":"integer"},"voltage":{"type":"number"},"temperature":{"type":"integer"},"status":{"type":"integer"}}}}}}"#;
    const TIME: &str = r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#;
    const VEC3: &str =
        r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#;
    const QUAT: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"#;
    const COLOR: &str = r#"{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}"#;
    macro_rules! pose {
        () => {
            concat!(r#"{"type":"object","properties":{"position":"#, r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#, r#","orientation":"#, r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"#, "}}")
        };
    }
    pub const POSE_IN_FRAME: &str = concat!(
        r#"{"title":"foxglove.PoseInFrame","description":"A timestamped pose for an object or reference frame in 3D space","type":"object","properties":{"timestamp":"#,
        r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#,
        r#","frame_id":{"type":"string"},"pose":"#,
        pose!(),
        "}}"
    );
    pub const LOG: &str = r#"{"title":"foxglove.Log","description":"A log message","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"level":{"type":"integer","enum":[0,1,2,3,4,5]},"message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},"line":{"type":"integer","minimum":0}}}"#;
    pub const SCENE_UPDATE: &str = concat!(
        r#"{"title":"foxglove.SceneUpdate","description":"An update to the entities displayed in a 3D scene","type":"object","properties":{"deletions":{"type":"array","items":{"type":"object"}},"entities":{"type":"array","items":{"type":"object","properties":{"timestamp":"#,
        r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#,
        r#","frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":"#,
        r#"{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}}"#,
        r#","frame_locked":{"type":"boolean"},"metadata":{"type":"array"},"arrows":{"type":"array"},"spheres":{"type":"array"},"cylinders":{"type":"array"},"triangles":{"type":"array"},"texts":{"type":"array"},"models":{"type":"array"},"cubes":{"type":"array","items":{"type":"object","properties":{"pose":"#,
        pose!(),
        r#","size":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"color":{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}}}},"lines":{"type":"array","items":{"type":"object","properties":{"type":{"type":"integer","enum":[0,1,2]},"pose":"#,
        pose!(),
        r#","thickness":{"type":"number"},"scale_invariant":{"type":"boolean"},"points":{"type":"array","items":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}},"color":{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}},"colors":{"type":"array"},"indices":{"type":"array","items":{"type":"integer"}}}}}}}}}}"#
    );
    #[allow(dead_code)]
    const _UNUSED: [&str; 4] = [TIME, VEC3, QUAT, COLOR];

    #[cfg(test)]
    mod tests {
        /// Every series of the Foxglove layout in docs/ names a channel of the log and a field of its
        /// schema (a renamed field would leave an empty plot in the user's Foxglove).
        #[test]
        fn the_foxglove_layout_plots_fields_that_the_channels_have() {
            let layout: serde_json::Value =
                serde_json::from_str(include_str!("../../../docs/foxglove-layout.json")).expect("layout is JSON");
            let mut n = 0;
            for (id, panel) in layout["configById"].as_object().unwrap() {
                for path in panel["paths"].as_array().into_iter().flatten() {
                    let v = path["value"].as_str().unwrap();
                    let (topic, field) = v.split_once('.').unwrap();
                    let field = field.split('[').next().unwrap();
                    let (_, _, schema) = super::super::CHANNELS
                        .iter()
                        .find(|c| c.0 == topic)
                        .unwrap_or_else(|| panic!("{id}: no channel {topic}"));
                    let s: serde_json::Value = serde_json::from_str(schema).unwrap();
                    assert!(s["properties"][field].is_object(), "{id}: {topic} has no field {field}");
                    n += 1;
                }
            }
            assert!(n >= 15, "{n} series");
            let scene = &layout["configById"]["3D!cdprscene"]["topics"]["/cdpr/scene"]["visible"];
            assert_eq!(scene, true);
        }

        #[test]
        fn schemas_are_json() {
            for s in [
                super::CABLE_LENGTHS,
                super::CABLE_TENSIONS,
                super::POSE_ERROR,
                super::LOOP_TIMING,
                super::SERVO_STATUS,
                super::POSE_IN_FRAME,
                super::LOG,
                super::SCENE_UPDATE,
            ] {
                serde_json::from_str::<serde_json::Value>(s).unwrap_or_else(|e| panic!("{e}: {s}"));
            }
        }
    }
}
