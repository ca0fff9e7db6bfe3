//! `run ... --port DEV --firmware`: the firmware runs the control cycle on its own servo bus; the host
//! uploads the robot over the host link (`cdpr-link`), streams the plan, shows progress from the
//! telemetry, writes the MCAP log from it, and asks for a controlled stop on Ctrl-C.

use std::collections::VecDeque;
use std::io::{Read as _, Write as _};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use cdpr_core::SeedRobot;
use cdpr_core::cycle::{CycleConfig, RunnerConfig};
use cdpr_core::nalgebra::Vector3;
use cdpr_link as link;
use cdpr_link::{Fault, MessageKind, ToFirmware, ToHost};
use serde::Serialize;

use crate::control_loop::{MinMax, Percentiles};
use crate::exit;
use crate::ids::servo_ids;
use crate::mcap_log::{CycleRecord, LogInfo, Logger};
use crate::progress::Progress;
use crate::robot_arg::LoadedRobot;
use crate::traj::Plan;

/// Period of the plan as streamed, s: the firmware interpolates between samples, so the link carries
/// 50 samples a second whatever the loop rate (17 frames of three samples, ~2 kB/s).
pub const PLAN_PERIOD: f64 = 0.02;
/// The firmware stops by itself when the host is silent this long, s.
const WATCHDOG: f64 = 0.5;
/// How often the host proves it is alive, s.
const HEARTBEAT: Duration = Duration::from_millis(100);
/// Longest wait for an answer to one message. An Arduino resets when its port opens and its
/// bootloader waits ~1.5 s before the firmware starts, so the hello is retried for longer.
const ANSWER: Duration = Duration::from_millis(1500);
const HELLO_FOR: Duration = Duration::from_secs(6);

/// The host side of the link: a serial port and a frame decoder.
pub struct Link {
    port: Box<dyn serialport::SerialPort>,
    decoder: link::Decoder<ToHost, 512>,
    queue: VecDeque<ToHost>,
    label: String,
    /// Frames from the firmware that failed their checks.
    pub bad_frames: u64,
}

impl Link {
    /// Opens the port at `baud`.
    pub fn open(path: &str, baud: u32) -> anyhow::Result<Link> {
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(5))
            .open()
            .map_err(|e| exit::coded(exit::BUS, format!("cannot open the firmware's port {path}: {e}")))?;
        Ok(Link { port, decoder: link::Decoder::new(), queue: VecDeque::new(), label: path.to_string(), bad_frames: 0 })
    }

    /// Sends one message.
    pub fn send(&mut self, msg: &ToFirmware) -> anyhow::Result<()> {
        let mut buf = [0u8; link::MAX_FRAME];
        let frame = link::encode(msg, &mut buf).map_err(|e| anyhow::anyhow!("encoding {:?}: {e}", msg.kind()))?;
        self.port.write_all(frame).with_context(|| format!("writing to {}", self.label))?;
        Ok(())
    }

    /// The next message, waiting up to `timeout`.
    pub fn recv(&mut self, timeout: Duration) -> anyhow::Result<Option<ToHost>> {
        let until = Instant::now() + timeout;
        loop {
            if let Some(m) = self.queue.pop_front() {
                return Ok(Some(m));
            }
            let mut buf = [0u8; 256];
            match self.port.read(&mut buf) {
                Ok(n) => {
                    for &b in &buf[..n] {
                        match self.decoder.push(b) {
                            Some(Ok(m)) => self.queue.push_back(m),
                            Some(Err(_)) => self.bad_frames += 1,
                            None => {}
                        }
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) => {
                    return Err(exit::coded(exit::BUS, format!("reading the firmware's port {}: {e}", self.label)));
                }
            }
            if self.queue.is_empty() && Instant::now() >= until {
                return Ok(None);
            }
        }
    }

    /// Sends `msg` and waits for its `Ack` (telemetry meanwhile is dropped); a fault is an error.
    pub fn request(&mut self, msg: &ToFirmware) -> anyhow::Result<()> {
        self.send(msg)?;
        self.wait_ack(msg.kind())
    }

    /// Waits for the `Ack` of a message of `kind` (telemetry meanwhile is dropped); a fault is an error.
    pub fn wait_ack(&mut self, kind: MessageKind) -> anyhow::Result<()> {
        let until = Instant::now() + ANSWER;
        while Instant::now() < until {
            match self.recv(until - Instant::now())? {
                Some(ToHost::Ack { of }) if of == kind => return Ok(()),
                Some(ToHost::Fault(f)) => {
                    return Err(exit::coded(exit::REFUSED, format!("the firmware refused {kind:?}: {}", describe(&f))));
                }
                _ => {}
            }
        }
        Err(exit::coded(exit::BUS, format!("no answer from the firmware on {} to {kind:?}", self.label)))
    }

    /// Opens the session: hello until the firmware answers (it may be booting).
    pub fn hello(&mut self) -> anyhow::Result<link::HelloReply> {
        self.try_hello()?.ok_or_else(|| {
            exit::coded(
                exit::BUS,
                format!("no firmware answers on {} (is it flashed? `cdpr-cli firmware flash`)", self.label),
            )
        })
    }

    /// Hello until the firmware answers or [`HELLO_FOR`] passes (`None`); a refusal is an error.
    fn try_hello(&mut self) -> anyhow::Result<Option<link::HelloReply>> {
        let until = Instant::now() + HELLO_FOR;
        // A delimiter first flushes whatever partial frame the firmware holds from an earlier session.
        self.port.write_all(&[0]).ok();
        while Instant::now() < until {
            self.send(&ToFirmware::Hello { version: link::PROTOCOL_VERSION })?;
            let wait = Instant::now() + Duration::from_millis(300);
            while Instant::now() < wait {
                match self.recv(Duration::from_millis(50))? {
                    Some(ToHost::HelloReply(r)) => return Ok(Some(r)),
                    // A frame that failed its checks is line noise or the remains of other bytes (the
                    // servo frames `detect` follows): the hello is sent again, not refused.
                    Some(ToHost::Fault(Fault::Frame(_))) => {}
                    Some(ToHost::Fault(f)) => {
                        return Err(exit::coded(
                            exit::REFUSED,
                            format!("the firmware refused the hello: {}", describe(&f)),
                        ));
                    }
                    _ => {}
                }
            }
        }
        Ok(None)
    }
}

/// Whether cdpr firmware answers a hello on `port` at `baud` (a port where no servo answered; the
/// firmware's faults for the servo frames it got are passed over by the hello).
pub fn detect(port: &str, baud: u32) -> anyhow::Result<bool> {
    Ok(Link::open(port, baud)?.try_hello()?.is_some())
}

/// A fault in words.
pub fn describe(f: &Fault) -> String {
    match f {
        Fault::Frame(k) => format!("a frame from the host failed its checks ({k:?})"),
        Fault::Version { expected, received } => {
            format!("protocol version {received} from the host, the firmware speaks {expected}")
        }
        Fault::OutOfOrder { message, stage } => format!("{message:?} is not taken in stage {stage:?}"),
        Fault::Missing { part, index: Some(i) } => format!("{part:?} {} was never uploaded", i + 1),
        Fault::Missing { part, index: None } => format!("{part:?} was never uploaded"),
        Fault::Invalid { cable, field, problem, value } => {
            let at = cable.map_or(String::new(), |c| format!("cable {}: ", c + 1));
            format!("{at}{field}: {problem:?} ({value})")
        }
        Fault::SampleOrder { expected, received } => format!("plan sample {received} sent, {expected} expected"),
        Fault::PlanOverflow { first, capacity } => {
            format!("plan samples from {first} overflow the firmware's ring of {capacity}")
        }
        Fault::PlanUnderrun { needed, received } => {
            format!("the plan ran dry: sample {needed} needed, {received} received")
        }
        Fault::Watchdog { silent } => format!("the host was silent for {:.0} ms (watchdog)", silent * 1e3),
        Fault::Bus { servo, error } => format!("servo {servo}: {error:?}"),
    }
}

/// A stop reason in words, cables counted from 1.
fn stop_reason(r: &link::StopReason) -> String {
    use link::StopReason as R;
    match r {
        R::Slack { cable, tension, seconds } => {
            format!("cable {} slack ({tension:.2} N) for {:.0} ms", cable + 1, seconds * 1e3)
        }
        R::OverTension { cable, tension, limit } => {
            format!("cable {} over-tension ({tension:.2} N above {limit:.2} N)", cable + 1)
        }
        R::Alarm { cable, bits } => format!("cable {}: servo alarm bits {bits:#04x}", cable + 1),
        R::GoalNotHeld { cable, sent, reported } => {
            format!("cable {}: the servo holds goal {reported}, {sent} was sent", cable + 1)
        }
        R::Tracking { error, limit } => {
            format!("tracking error {:.1} mm above the limit of {:.1} mm", error * 1e3, limit * 1e3)
        }
        R::EstimateLost { seconds } => {
            format!("the encoder lengths fit no pose (forward kinematics) for {:.0} ms", seconds * 1e3)
        }
        R::NoTensionEstimate => "no tension estimate from the servo loads".into(),
        R::Controller(e) => format!("controller: {e:?}"),
    }
}

/// What the firmware run measured (the `--json` summary's `firmware` part).
#[derive(Serialize)]
pub struct FirmwareStats {
    /// The board, as its hello names it.
    pub board: String,
    /// Its CPU clock, Hz.
    pub cpu_hz: u32,
    /// `completed`, `interrupted`, `safety_stop` or `bus_lost`.
    pub outcome: String,
    /// Why it stopped early, if it did.
    pub message: Option<String>,
    /// Telemetry messages received.
    pub telemetry: u64,
    /// Plan samples (ramp plus trajectory) at the streamed period.
    pub plan_samples: usize,
    /// Firmware loop time of the run, s.
    pub duration_s: f64,
    /// Target loop rate, Hz.
    pub rate_hz: f64,
    /// Loop rate the firmware achieved (mean of its measured periods), Hz.
    pub achieved_rate_hz: f64,
    /// Measured periods, µs.
    pub period_us: Percentiles,
    /// The control cycle's compute time on the microcontroller, µs.
    pub compute_us: Percentiles,
    /// The bus transaction's time (goals out, the last reply in), µs.
    pub bus_us: Percentiles,
    /// Encoding and writing one telemetry frame to the host link, µs.
    pub host_us: Percentiles,
    /// Ticks the loop missed because a cycle overran its period.
    pub overruns: u32,
    /// Least stack never touched, bytes (stack painting), if the board measures it.
    pub min_stack_free: Option<u32>,
    /// Largest |set - FK estimate| the firmware reported, m.
    pub max_tracking_error_m: f64,
    /// Estimated tensions, N.
    pub tension_estimated_n: Option<MinMax>,
    /// Faults the firmware reported, in order.
    pub faults: Vec<String>,
    /// Frames from the firmware that failed their checks.
    pub bad_frames: u64,
    /// Plan chunks sent again because the firmware received them damaged.
    pub resent_chunks: u64,
}

/// The outcome, as `run` maps it to an exit code.
pub enum Ended {
    /// The plan ran to its end.
    Completed,
    /// Stopped on request.
    Interrupted,
    /// Stopped by supervision.
    SafetyStop(String),
    /// The bus or the link failed.
    Lost(String),
}

fn percentiles(v: &mut [f64]) -> Percentiles {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| if v.is_empty() { 0.0 } else { v[((v.len() - 1) as f64 * q).round() as usize] };
    Percentiles { p50: at(0.5), p99: at(0.99), max: at(1.0) }
}

/// Everything `run` has settled before the bus: the robot, its configuration and the plan builder.
pub struct Setup<'a> {
    /// The robot.
    pub loaded: &'a LoadedRobot,
    /// Cycle configuration (kind, rate, platform).
    pub config: CycleConfig,
    /// Runner configuration.
    pub runner: RunnerConfig,
    /// Controller name for logs.
    pub control: String,
    /// Log file.
    pub log: Option<std::path::PathBuf>,
    /// Serve the log's channels live on this address (`--live`).
    pub live: Option<String>,
    /// No progress output.
    pub quiet: bool,
}

/// Builds the plan (its name and samples) from where the firmware finds the platform.
pub type PlanFor<'a> = &'a dyn Fn(&Vector3<f64>) -> anyhow::Result<(&'static str, Plan)>;

/// What a firmware run gives back: how it ended, what it measured, the plan it followed, and the
/// log's statistics or why it could not be finished.
pub struct Finished {
    /// How it ended.
    pub ended: Ended,
    /// What the firmware measured.
    pub stats: FirmwareStats,
    /// The plan.
    pub plan: Plan,
    /// The MCAP log's statistics.
    pub log: Option<crate::mcap_log::LogStats>,
    /// Why the log could not be finished.
    pub log_error: Option<String>,
}

/// Uploads, plans from where the firmware finds the platform, streams, follows the telemetry.
pub fn execute(
    port: &str,
    baud: u32,
    setup: Setup<'_>,
    plan_for: PlanFor<'_>,
    interrupts: &crate::signals::Interrupts,
) -> anyhow::Result<Finished> {
    let robot: &SeedRobot = &setup.loaded.robot;
    let mut link = Link::open(port, baud)?;
    let hello = link.hello()?;
    let ids = servo_ids().map(|id| id.get());
    let rate = 1.0 / setup.config.period;
    let telemetry_every = (rate / 50.0).ceil().max(1.0) as u16;
    for msg in link::host::upload(
        robot,
        &setup.loaded.sensor_or_nominal(),
        &setup.config,
        &setup.runner,
        ids,
        WATCHDOG,
        telemetry_every,
    ) {
        link.request(&msg)?;
    }
    link.send(&ToFirmware::Commit)?;
    let current = wait_armed(&mut link)?;
    let (name, plan) = plan_for(&current)?;
    // The same channels as a host-driven run, filled from the telemetry: file, live view, or both.
    let live = setup.live.as_deref().map(crate::live::Live::start_for_log).transpose()?;
    let mut logger = match (&setup.log, live) {
        (None, None) => None,
        (p, live) => {
            let path_xy = plan.path_xy();
            let info =
                LogInfo { robot: setup.loaded.name.clone(), control: setup.control.clone(), rate_hz: rate, path_xy };
            Some(Logger::start(p.as_deref(), robot, info, live)?)
        }
    };
    let mut progress = Progress::new(plan.samples.len(), setup.quiet);
    progress.note(&format!(
        "{name} on {} ({} at {:.0} MHz, firmware loop {rate} Hz): {} plan samples every {} ms, platform at x = {:.4} m, y = {:.4} m",
        port,
        hello.board,
        hello.cpu_hz as f64 * 1e-6,
        plan.samples.len(),
        plan.period * 1e3,
        current[0],
        current[1]
    ));
    let capacity = hello.plan_capacity as usize;
    let result = follow(&mut link, robot, &plan, capacity, logger.as_mut(), &mut progress, interrupts);
    progress.finish();
    let (log_stats, log_error) = crate::mcap_log::finish(logger.take());
    let (ended, mut stats) = result?;
    stats.board = hello.board.to_string();
    stats.cpu_hz = hello.cpu_hz;
    stats.rate_hz = rate;
    stats.bad_frames = link.bad_frames;
    Ok(Finished { ended, stats, plan, log: log_stats, log_error })
}

/// Waits for the firmware's answer to `Commit`: where it finds the platform.
fn wait_armed(link: &mut Link) -> anyhow::Result<Vector3<f64>> {
    let until = Instant::now() + ANSWER;
    while Instant::now() < until {
        match link.recv(until - Instant::now())? {
            Some(ToHost::Armed { pose, .. }) => {
                return Ok(Vector3::new(pose[0] as f64, pose[1] as f64, pose[2] as f64));
            }
            Some(ToHost::Fault(f)) => {
                return Err(exit::coded(exit::REFUSED, format!("the firmware refused the robot: {}", describe(&f))));
            }
            _ => {}
        }
    }
    Err(exit::coded(exit::BUS, "no answer from the firmware to Commit"))
}

/// Streams the plan and follows the run to its end.
fn follow(
    link: &mut Link,
    robot: &SeedRobot,
    plan: &Plan,
    capacity: usize,
    mut logger: Option<&mut Logger>,
    progress: &mut Progress,
    interrupts: &crate::signals::Interrupts,
) -> anyhow::Result<(Ended, FirmwareStats)> {
    let n = plan.samples.len();
    link.request(&ToFirmware::PlanHeader { period: plan.period as f32, len: n as u32 })?;
    // Stop-and-wait per chunk: one frame in flight at a time fits the smallest board's receive ring.
    let mut sent = 0usize;
    let mut consumed = 0usize;
    let send_chunk = |link: &mut Link, sent: &mut usize| -> anyhow::Result<()> {
        let k = (*sent..n.min(*sent + link::SampleChunk::CAPACITY)).collect::<Vec<_>>();
        let samples: Vec<link::PlanSample> = k
            .iter()
            .map(|&i| link::host::sample(&plan.samples[i].pose, &plan.samples[i].vel, &plan.samples[i].acc))
            .collect();
        let chunk = link::SampleChunk::new(&samples).context("an empty chunk")?;
        link.send(&ToFirmware::Samples { first: *sent as u32, samples: chunk })?;
        *sent += samples.len();
        Ok(())
    };
    // The firmware's ring keeps its present sample and the `capacity - 1` after it: a chunk may go
    // once it ends within that window.
    let chunk = link::SampleChunk::CAPACITY;
    let fits = |sent: usize, consumed: usize| sent < n && sent + chunk.min(n - sent) <= consumed + capacity;
    while sent < n && fits(sent, 0) {
        send_chunk(link, &mut sent)?;
        link.wait_ack(MessageKind::Samples)?;
    }
    link.request(&ToFirmware::Start)?;
    let mut stats = FirmwareStats {
        board: String::new(),
        cpu_hz: 0,
        outcome: String::new(),
        message: None,
        telemetry: 0,
        plan_samples: n,
        duration_s: 0.0,
        rate_hz: 0.0,
        achieved_rate_hz: 0.0,
        period_us: Percentiles { p50: 0.0, p99: 0.0, max: 0.0 },
        compute_us: Percentiles { p50: 0.0, p99: 0.0, max: 0.0 },
        bus_us: Percentiles { p50: 0.0, p99: 0.0, max: 0.0 },
        host_us: Percentiles { p50: 0.0, p99: 0.0, max: 0.0 },
        overruns: 0,
        min_stack_free: None,
        max_tracking_error_m: 0.0,
        tension_estimated_n: None,
        faults: Vec::new(),
        bad_frames: 0,
        resent_chunks: 0,
    };
    let (mut periods, mut computes, mut buses, mut hosts) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut in_flight = false;
    let mut chunk_start = 0usize;
    let mut last_beat = Instant::now();
    let mut stop_sent = false;
    let mut last_heard = Instant::now();
    let ended = loop {
        if interrupts.ints() > 0 && !stop_sent {
            link.send(&ToFirmware::Stop)?;
            stop_sent = true;
            progress.note("stopping (Ctrl-C): the firmware decelerates along the plan");
        }
        if !in_flight && sent < n && fits(sent, consumed) {
            chunk_start = sent;
            send_chunk(link, &mut sent)?;
            in_flight = true;
        }
        if last_beat.elapsed() >= HEARTBEAT {
            link.send(&ToFirmware::Heartbeat)?;
            last_beat = Instant::now();
        }
        let Some(msg) = link.recv(Duration::from_millis(10))? else {
            if last_heard.elapsed() > Duration::from_secs(2) {
                break Ended::Lost(format!("the firmware on {} went silent", link.label));
            }
            continue;
        };
        last_heard = Instant::now();
        match msg {
            ToHost::Ack { of: MessageKind::Samples } => in_flight = false,
            ToHost::Ack { .. } | ToHost::HelloReply(_) | ToHost::Armed { .. } => {}
            ToHost::Telemetry(t) => {
                stats.telemetry += 1;
                consumed = consumed.max(t.consumed as usize);
                if t.period_us > 0 {
                    periods.push(t.period_us as f64);
                }
                computes.push(t.compute_us as f64);
                buses.push(t.bus_us as f64);
                if t.host_us > 0 {
                    hosts.push(t.host_us as f64);
                }
                stats.overruns = t.overruns;
                stats.duration_s = t.time as f64;
                if t.stack_free > 0 {
                    stats.min_stack_free =
                        Some(stats.min_stack_free.map_or(t.stack_free as u32, |m| m.min(t.stack_free as u32)));
                }
                let set = plan_at(plan, t.progress as f64);
                let est = Vector3::new(t.pose_est[0] as f64, t.pose_est[1] as f64, t.pose_est[2] as f64);
                let err = (est - set).fixed_rows::<2>(0).norm();
                stats.max_tracking_error_m = stats.max_tracking_error_m.max(err);
                for &x in &t.tensions_est {
                    tmin = tmin.min(x as f64);
                    tmax = tmax.max(x as f64);
                }
                let phase = match t.phase {
                    link::Phase::Follow => plan.segment_of(t.consumed as usize),
                    link::Phase::Stop => "stop",
                    link::Phase::Hold => "hold",
                };
                progress.update(t.consumed as usize, phase, 1e6 / (t.period_us.max(1) as f64), err);
                if let Some(l) = logger.as_deref_mut() {
                    l.cycle(record(robot, &t, set, phase, stats.telemetry));
                }
            }
            // The chunk in flight did not arrive whole (a byte lost on the serial line): send it again.
            ToHost::Fault(Fault::Frame(_)) if in_flight => {
                sent = chunk_start;
                in_flight = false;
                stats.resent_chunks += 1;
            }
            ToHost::Fault(f) => {
                let text = describe(&f);
                if let Some(l) = logger.as_deref_mut() {
                    l.event(stats.duration_s, "error", text.clone());
                }
                progress.note(&format!("firmware: {text}"));
                stats.faults.push(text);
            }
            ToHost::Done(o) => {
                break match o {
                    link::Outcome::Completed => Ended::Completed,
                    link::Outcome::Interrupted => Ended::Interrupted,
                    link::Outcome::SafetyStop(r) => Ended::SafetyStop(stop_reason(&r)),
                    link::Outcome::BusLost { servo } => {
                        Ended::Lost(format!("servo {servo} stopped answering the firmware"))
                    }
                };
            }
        }
    };
    stats.outcome = match &ended {
        Ended::Completed => "completed",
        Ended::Interrupted => "interrupted",
        Ended::SafetyStop(_) => "safety_stop",
        Ended::Lost(_) => "bus_lost",
    }
    .into();
    stats.message = match &ended {
        Ended::SafetyStop(m) | Ended::Lost(m) => Some(m.clone()),
        _ => None,
    };
    stats.period_us = percentiles(&mut periods);
    stats.achieved_rate_hz =
        if stats.period_us.p50 > 0.0 { 1e6 / (periods.iter().sum::<f64>() / periods.len().max(1) as f64) } else { 0.0 };
    stats.compute_us = percentiles(&mut computes);
    stats.bus_us = percentiles(&mut buses);
    stats.host_us = percentiles(&mut hosts);
    stats.tension_estimated_n = (tmin <= tmax).then_some(MinMax { min: tmin, max: tmax });
    Ok((ended, stats))
}

/// The plan at fractional sample `u` (as the firmware's runner interpolates it).
fn plan_at(plan: &Plan, u: f64) -> Vector3<f64> {
    let last = plan.samples.len().saturating_sub(1);
    let u = if u.is_finite() { u.clamp(0.0, last as f64) } else { 0.0 };
    let k = (u as usize).min(last);
    let f = u - k as f64;
    let a = plan.samples[k].pose;
    let b = plan.samples[(k + 1).min(last)].pose;
    a + (b - a) * f
}

/// One telemetry message as a log record (what the firmware does not report stays zero).
fn record(robot: &SeedRobot, t: &link::Telemetry, set: Vector3<f64>, phase: &'static str, n: u64) -> CycleRecord {
    let f = &t.flags;
    let commanded: [f64; 4] = std::array::from_fn(|i| robot.cable(i).winch.length(t.goals[i]));
    let measured: [f64; 4] = std::array::from_fn(|i| robot.cable(i).winch.length(t.positions[i]));
    CycleRecord {
        cycle: n,
        t: t.time as f64,
        phase,
        commanded,
        commanded_steps: t.goals,
        measured,
        measured_steps: t.positions,
        tension_set: t.tensions_set.map(|x| x as f64),
        tension_est: Some(t.tensions_est.map(|x| x as f64)),
        tension_true: None,
        pose_set: set.into(),
        pose_est: t.pose_est.map(|x| x as f64),
        pose_true: None,
        flags: [
            f.slack as u32,
            f.over_tension as u32,
            f.alarm as u32,
            f.goal_mismatch as u32,
            f.saturated as u32,
            f.pose_saturated as u32,
            f.infeasible as u32,
            f.tracking as u32,
            f.estimate_lost as u32,
        ],
        period: t.period_us as f64 * 1e-6,
        jitter: 0.0,
        bus_time: 0.0,
        compute_time: t.compute_us as f64 * 1e-6,
        servo: [[0; 6]; 4],
    }
}
