//! Reads a run's MCAP log (the channels of docs/logs.md) back into per-cycle columns.
//!
//! Leniently: the log of a run killed before it finished reads up to its last complete record.
//! The writer (`mcap_log`) puts one message per cycle on each per-cycle channel, in cycle order, in
//! whole chunks; a kill can cut a cycle's messages between two chunks, so the columns are cut to the
//! cycles that every required channel holds.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, anyhow, bail};
use mcap::read::Options;
use serde_json::Value;

use crate::exit;

/// The MCAP magic that starts and ends a complete file.
const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// A run's log as columns, one entry per control cycle. SI units (m, N, rad, s).
#[derive(Clone, Debug, Default)]
pub struct RunLog {
    /// The file.
    pub path: PathBuf,
    /// The file ends with its summary and end magic (false: the writer was killed).
    pub complete: bool,
    /// The `cdpr-run` metadata record (`robot`, `control`, `rate_hz`, limits), if it was read.
    pub meta: BTreeMap<String, String>,
    /// Loop time of the cycle's start, s.
    pub t: Vec<f64>,
    /// Plan segment of the cycle.
    pub phase: Vec<String>,
    /// Commanded cable lengths, m, one per cable (as many as the robot has).
    pub commanded: Vec<Vec<f64>>,
    /// Cable lengths from the encoders, m.
    pub measured: Vec<Vec<f64>>,
    /// Planned tensions, N (NaN where the log has none).
    pub desired: Vec<Vec<f64>>,
    /// Estimated tensions, N (NaN where not sensed).
    pub estimated: Vec<Vec<f64>>,
    /// True tensions of a simulated plant, N; empty for a real robot.
    pub truth: Vec<Vec<f64>>,
    /// Set pose.
    pub pose_set: Vec<Placement>,
    /// Pose from forward kinematics of the encoders.
    pub pose_est: Vec<Placement>,
    /// True pose of a simulated plant; empty for a real robot.
    pub pose_true: Vec<Placement>,
    /// Start-to-start period, s.
    pub period: Vec<f64>,
    /// Lateness against the deadline, s.
    pub jitter: Vec<f64>,
    /// Bus transaction, s.
    pub bus_time: Vec<f64>,
    /// Controller and bookkeeping, s.
    pub compute_time: Vec<f64>,
    /// Per cycle: slack, over-tension, saturated (cable or pose), infeasible, goal mismatch,
    /// estimate lost.
    pub flags: Vec<[bool; 6]>,
    /// The cycle's own tracking error per cycle, m (`/cdpr/pose/error` `tracking`), where logged.
    pub tracking: Vec<f64>,
    /// The run's outcome record (`/cdpr/outcome`): outcome and message, if the run wrote one.
    pub outcome: Option<(String, Option<String>)>,
    /// `/cdpr/events`: loop time (s), level (2 info, 3 warning, 4 error), text.
    pub events: Vec<(f64, u8, String)>,
}

/// A logged pose: the platform's position (m) and orientation (quaternion x, y, z, w), as the log's
/// `foxglove.PoseInFrame` holds it for every robot type.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Placement {
    /// Position, m.
    pub position: [f64; 3],
    /// Orientation quaternion x, y, z, w.
    pub orientation: [f64; 4],
}

impl Placement {
    /// The rotation angle from `other` to this placement, rad (a planar robot's |delta phi|).
    pub fn angle_to(&self, other: &Placement) -> f64 {
        let q = |o: &[f64; 4]| {
            cdpr_core::nalgebra::UnitQuaternion::from_quaternion(cdpr_core::nalgebra::Quaternion::new(
                o[3], o[0], o[1], o[2],
            ))
        };
        q(&self.orientation).angle_to(&q(&other.orientation))
    }

    /// The distance between the two positions, m.
    pub fn distance(&self, other: &Placement) -> f64 {
        (0..3).map(|i| (self.position[i] - other.position[i]).powi(2)).sum::<f64>().sqrt()
    }
}

impl RunLog {
    /// Number of cycles.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Number of cables.
    pub fn cables(&self) -> usize {
        self.commanded.first().map_or(0, Vec::len)
    }

    /// A metadata value parsed as JSON numbers (the limits' arrays), if present and well formed.
    pub fn meta_array(&self, key: &str) -> Option<Vec<f64>> {
        serde_json::from_str(self.meta.get(key)?).ok()
    }
}

/// Reads `path`. Errors name the file and what is wrong: not MCAP, no control cycles, a message that
/// is not the JSON of its channel.
pub fn read(path: &Path) -> anyhow::Result<RunLog> {
    let bytes = std::fs::read(path).map_err(|e| exit::coded(exit::USAGE, format!("{}: {e}", path.display())))?;
    read_bytes(path, &bytes).map_err(|e| exit::coded(exit::USAGE, format!("{}: {e:#}", path.display())))
}

fn read_bytes(path: &Path, bytes: &[u8]) -> anyhow::Result<RunLog> {
    if !bytes.starts_with(MAGIC) {
        bail!("not an MCAP file (it does not start with the MCAP magic bytes)");
    }
    let complete = bytes.len() >= 2 * MAGIC.len() && bytes.ends_with(MAGIC);
    let mut log = RunLog { path: path.to_path_buf(), complete, ..RunLog::default() };
    // A complete file is read strictly; a cut one up to its first damaged record.
    let opts = if complete { Default::default() } else { Options::IgnoreEndMagic.into() };

    // Metadata records sit between the chunks; the linear reader sees them.
    if let Ok(records) = mcap::read::LinearReader::new_with_options(bytes, opts) {
        for r in records {
            match r {
                Ok(mcap::records::Record::Metadata(m)) if m.name == "cdpr-run" => log.meta = m.metadata,
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }

    let mut topics: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
    let stream = mcap::MessageStream::new_with_options(bytes, opts).context("reading the MCAP records")?;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            // The cut end of a killed run's log: keep what was read.
            Err(_) if !complete => break,
            Err(e) => return Err(anyhow!(e).context("reading the MCAP messages")),
        };
        let topic = m.channel.topic.clone();
        let v: Value = serde_json::from_slice(&m.data)
            .with_context(|| format!("a message on {topic} is not JSON (is this a cdpr-cli run log?)"))?;
        topics.entry(topic).or_default().push((m.log_time, v));
    }
    let need =
        ["/cdpr/cables/length", "/cdpr/cables/tension", "/cdpr/pose/set", "/cdpr/pose/estimated", "/cdpr/timing"];
    let n = need.iter().map(|t| topics.get(*t).map_or(0, Vec::len)).min().unwrap_or(0);
    if n == 0 {
        let missing: Vec<&str> = need.iter().copied().filter(|t| topics.get(*t).is_none_or(Vec::is_empty)).collect();
        bail!(
            "no control cycles in the log (no messages on {}){}",
            missing.join(", "),
            if complete { "" } else { "; the file was cut short" }
        );
    }
    let empty = Vec::new();
    let get = |t: &str| topics.get(t).unwrap_or(&empty);
    let field = |topic: &str, k: usize, v: &Value, key: &str| -> anyhow::Result<f64> {
        v.get(key).and_then(Value::as_f64).ok_or_else(|| anyhow!("{topic} message {k} has no number `{key}`"))
    };
    for (k, (_, v)) in get("/cdpr/timing").iter().take(n).enumerate() {
        let tp = "/cdpr/timing";
        log.t.push(field(tp, k, v, "t")?);
        log.period.push(field(tp, k, v, "period")?);
        log.jitter.push(field(tp, k, v, "jitter")?);
        log.bus_time.push(field(tp, k, v, "bus_time")?);
        log.compute_time.push(field(tp, k, v, "compute_time")?);
    }
    for (k, (_, v)) in get("/cdpr/cables/length").iter().take(n).enumerate() {
        let tp = "/cdpr/cables/length";
        log.phase.push(v.get("phase").and_then(Value::as_str).unwrap_or("").to_string());
        let m = log.commanded.first().map(Vec::len);
        let commanded = numbers(&v["commanded"], m).ok_or_else(|| anyhow!("{tp} message {k}: no `commanded`"))?;
        let m = Some(commanded.len());
        log.commanded.push(commanded);
        log.measured.push(numbers(&v["measured"], m).ok_or_else(|| anyhow!("{tp} message {k}: no `measured`"))?);
    }
    let m = log.cables();
    for (_, v) in get("/cdpr/cables/tension").iter().take(n) {
        log.desired.push(numbers(&v["desired"], Some(m)).unwrap_or_else(|| vec![f64::NAN; m]));
        log.estimated.push(numbers(&v["estimated"], Some(m)).unwrap_or_else(|| vec![f64::NAN; m]));
        if let Some(f) = numbers(&v["true"], Some(m)) {
            log.truth.push(f);
        }
    }
    // A real robot's log has `true: null` on every cycle; a simulated one has it on all or none.
    if log.truth.len() != n {
        log.truth.clear();
    }
    let pose = |topic: &str, k: usize, v: &Value| -> anyhow::Result<Placement> {
        let p = &v["pose"];
        let num = |x: &Value| x.as_f64().ok_or_else(|| anyhow!("{topic} message {k}: no pose"));
        let (o, x) = (&p["orientation"], &p["position"]);
        Ok(Placement {
            position: [num(&x["x"])?, num(&x["y"])?, num(&x["z"])?],
            orientation: [num(&o["x"])?, num(&o["y"])?, num(&o["z"])?, num(&o["w"])?],
        })
    };
    for (topic, out) in [
        ("/cdpr/pose/set", &mut log.pose_set),
        ("/cdpr/pose/estimated", &mut log.pose_est),
        ("/cdpr/pose/true", &mut log.pose_true),
    ] {
        for (k, (_, v)) in get(topic).iter().take(n).enumerate() {
            out.push(pose(topic, k, v)?);
        }
    }
    if log.pose_true.len() != n {
        log.pose_true.clear();
    }
    let flags = get("/cdpr/flags");
    for k in 0..n {
        let f = flags.get(k).map(|(_, v)| v);
        let mask = |key: &str| f.and_then(|v| v[key].as_u64()).unwrap_or(0) != 0;
        let on = |key: &str| f.and_then(|v| v[key].as_bool()).unwrap_or(false);
        log.flags.push([
            mask("slack"),
            mask("over_tension"),
            mask("saturated") || on("pose_saturated"),
            on("infeasible"),
            mask("goal_mismatch"),
            on("estimate_lost"),
        ]);
    }
    for (_, v) in get("/cdpr/pose/error").iter().take(n) {
        if let Some(t) = v.get("tracking").and_then(Value::as_f64) {
            log.tracking.push(t);
        }
    }
    if log.tracking.len() != n {
        log.tracking.clear();
    }
    if let Some((_, v)) = get("/cdpr/outcome").last() {
        let outcome = v.get("outcome").and_then(Value::as_str).unwrap_or("").to_string();
        let message = v.get("message").and_then(Value::as_str).map(str::to_string);
        log.outcome = Some((outcome, message));
    }
    // Events carry wall-clock stamps (the run's start plus loop time): the first cycle's stamp and
    // loop time put them on the loop's clock.
    let t0_ns = get("/cdpr/timing").first().map_or(0, |(ns, _)| *ns);
    for (ns, v) in get("/cdpr/events") {
        let t = log.t[0] + (*ns as f64 - t0_ns as f64) * 1e-9;
        let level = v["level"].as_u64().unwrap_or(2) as u8;
        log.events.push((t, level, v["message"].as_str().unwrap_or("").to_string()));
    }
    Ok(log)
}

/// The numbers of a JSON array, one per cable, `m` of them if given (a `null` entry, which is how a
/// NaN was written, reads as NaN); `None` for `null`, an empty array, another count or anything else.
fn numbers(v: &Value, m: Option<usize>) -> Option<Vec<f64>> {
    let a = v.as_array()?;
    if a.is_empty() || m.is_some_and(|m| a.len() != m) {
        return None;
    }
    Some(a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_that_is_not_mcap_is_refused_by_name() {
        let e = read_bytes(Path::new("x.csv"), b"t,x\n0,1\n").unwrap_err();
        assert!(format!("{e:#}").contains("not an MCAP file"), "{e:#}");
    }

    #[test]
    fn numbers_reads_nulls_as_nan_and_refuses_other_shapes() {
        let v: Value = serde_json::from_str("[1.0, null, 3, 4]").unwrap();
        let f = numbers(&v, Some(4)).unwrap();
        assert_eq!((f[0], f[2], f[3]), (1.0, 3.0, 4.0));
        assert!(f[1].is_nan());
        assert!(numbers(&Value::Null, None).is_none());
        // Another cable count than the log's first cycle, or none at all, is not this robot's.
        assert!(numbers(&serde_json::json!([1.0, 2.0]), Some(4)).is_none());
        assert!(numbers(&serde_json::json!([]), None).is_none());
        assert_eq!(
            numbers(&serde_json::json!([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]), None).map(|v| v.len()),
            Some(8)
        );
    }

    #[test]
    fn a_planar_turn_reads_back_as_its_angle() {
        // The writer's planar quaternion: (0, 0, sin(phi/2), cos(phi/2)).
        let at =
            |phi: f64| Placement { position: [0.0; 3], orientation: [0.0, 0.0, (phi / 2.0).sin(), (phi / 2.0).cos()] };
        // Rounding of the quaternion's four products: 1e-12 rad.
        assert!((at(0.3).angle_to(&at(-0.1)) - 0.4).abs() < 1e-12);
    }
}
