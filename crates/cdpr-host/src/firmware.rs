//! The host side of the firmware's link (`cdpr-link`): the firmware runs the session on its own servo
//! bus; the host uploads the robot, streams the plan from where the firmware finds the platform,
//! records each telemetry message as a cycle record, asks for stops, and maps the firmware's outcome
//! to the session's one outcome enum.

use std::collections::VecDeque;
use std::io::{Read as _, Write as _};
use std::time::{Duration, Instant};

use cdpr_core::SeedRobot;
use cdpr_core::cycle::{CycleConfig, StopReason};
use cdpr_core::error::CoreError;
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::{Interrupt, Outcome, Phase, SampledPlan, SessionConfig};
use cdpr_link as link;
use cdpr_link::{Fault, MessageKind, ToFirmware, ToHost};
use cdpr_servo::ServoId;
use serde::Serialize;

use crate::error::{HostError, Kind};
use crate::record::{CycleRecord, ServoStatus};
use crate::stats::{MinMax, Percentiles, Stats, percentiles_us};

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
/// A firmware silent this long during a run is lost.
const SILENT: Duration = Duration::from_secs(2);

fn bus(message: impl Into<String>) -> HostError {
    HostError::new(Kind::Bus, message)
}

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
    pub fn open(path: &str, baud: u32) -> Result<Link, HostError> {
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(5))
            .open()
            .map_err(|e| bus(format!("cannot open the firmware's port {path}: {e}")))?;
        Ok(Link { port, decoder: link::Decoder::new(), queue: VecDeque::new(), label: path.to_string(), bad_frames: 0 })
    }

    /// Sends one message; a port that cannot be written is a bus error.
    pub fn send(&mut self, msg: &ToFirmware) -> Result<(), HostError> {
        let mut buf = [0u8; link::MAX_FRAME];
        let frame = link::encode(msg, &mut buf)
            .map_err(|e| HostError::new(Kind::Other, format!("encoding {:?}: {e}", msg.kind())))?;
        self.port.write_all(frame).map_err(|e| bus(format!("writing to {}: {e}", self.label)))
    }

    /// The next message, waiting up to `timeout`.
    pub fn recv(&mut self, timeout: Duration) -> Result<Option<ToHost>, HostError> {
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
                Err(e) => return Err(bus(format!("reading the firmware's port {}: {e}", self.label))),
            }
            if self.queue.is_empty() && Instant::now() >= until {
                return Ok(None);
            }
        }
    }

    /// Sends `msg` and waits for its `Ack` (telemetry meanwhile is dropped); a fault is an error.
    pub fn request(&mut self, msg: &ToFirmware) -> Result<(), HostError> {
        self.send(msg)?;
        self.wait_ack(msg.kind())
    }

    /// Waits for the `Ack` of a message of `kind` (telemetry meanwhile is dropped); a fault is an error.
    pub fn wait_ack(&mut self, kind: MessageKind) -> Result<(), HostError> {
        let until = Instant::now() + ANSWER;
        while Instant::now() < until {
            match self.recv(until - Instant::now())? {
                Some(ToHost::Ack { of }) if of == kind => return Ok(()),
                Some(ToHost::Fault(f)) => {
                    return Err(HostError::new(
                        Kind::Refused,
                        format!("the firmware refused {kind:?}: {}", describe(&f)),
                    ));
                }
                _ => {}
            }
        }
        Err(bus(format!("no answer from the firmware on {} to {kind:?}", self.label)))
    }

    /// Opens the session: hello until the firmware answers (it may be booting).
    pub fn hello(&mut self) -> Result<link::HelloReply, HostError> {
        self.try_hello()?.ok_or_else(|| {
            bus(format!("no firmware answers on {} (is it flashed? `cdpr-cli firmware flash`)", self.label))
        })
    }

    /// Hello until the firmware answers or [`HELLO_FOR`] passes (`None`); a refusal is an error.
    fn try_hello(&mut self) -> Result<Option<link::HelloReply>, HostError> {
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
                        return Err(HostError::new(
                            Kind::Refused,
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
pub fn detect(port: &str, baud: u32) -> Result<bool, HostError> {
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
        Fault::Lost { bytes } => format!("{bytes} bytes from the host lost or damaged on receipt"),
    }
}

/// The firmware's stop reason as the core's (its message then reads as a host run's).
pub fn stop_reason(r: &link::StopReason) -> StopReason {
    use link::StopReason as R;
    match *r {
        R::Slack { cable, tension, seconds } => {
            StopReason::Slack { cable: cable as usize, tension: tension.into(), seconds: seconds.into() }
        }
        R::OverTension { cable, tension, limit } => {
            StopReason::OverTension { cable: cable as usize, tension: tension.into(), limit: limit.into() }
        }
        R::Alarm { cable, bits } => StopReason::Alarm { cable: cable as usize, bits },
        R::GoalNotHeld { cable, sent, reported } => StopReason::GoalNotHeld { cable: cable as usize, sent, reported },
        R::Tracking { error, limit } => StopReason::Tracking { error: error.into(), limit: limit.into() },
        R::EstimateLost { seconds } => StopReason::EstimateLost { seconds: seconds.into() },
        R::NoTensionEstimate => StopReason::NoTensionEstimate,
        // The firmware names the input by a short string the core's error cannot carry.
        R::Controller(_) => StopReason::Controller(CoreError::NotFinite { what: "the firmware controller's input" }),
    }
}

/// The firmware's outcome as the session's.
pub fn outcome(o: &link::Outcome, ids: &[ServoId]) -> Outcome {
    match o {
        link::Outcome::Completed => Outcome::Completed,
        link::Outcome::Interrupted => Outcome::Interrupted(Interrupt::Request),
        link::Outcome::Released => Outcome::Interrupted(Interrupt::Release),
        link::Outcome::SafetyStop(r) => Outcome::SafetyStop(stop_reason(r)),
        link::Outcome::BusLost { servo } => {
            Outcome::BusLost { cable: ids.iter().position(|id| id.get() == *servo).unwrap_or(0) }
        }
        link::Outcome::LinkLost => Outcome::LinkLost,
        link::Outcome::Underrun { needed } => Outcome::PlanUnderrun { needed: *needed as usize },
    }
}

/// What the firmware run measured (the `--json` summary's `firmware` part).
#[derive(Serialize)]
pub struct FirmwareStats {
    /// The board, as its hello names it.
    pub board: String,
    /// Its CPU clock, Hz.
    pub cpu_hz: u32,
    /// `completed`, `interrupted`, `safety_stop`, `bus_lost`, `link_lost` or `underrun`.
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
    /// Bytes the firmware's receiver lost or got damaged from the host, and on the servo bus (its last
    /// telemetry's counts, saturating at 255).
    pub rx_lost: RxLost,
    /// Largest tracking error the firmware's cycles reported, m.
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

/// Bytes the firmware's receivers lost or got damaged during a run.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct RxLost {
    /// From the host.
    pub host: u8,
    /// On the servo bus.
    pub bus: u8,
}

/// Everything a firmware run needs from the caller before the link opens.
pub struct Setup<'a> {
    /// The robot.
    pub robot: &'a SeedRobot,
    /// Its tension sensor (the file's load calibration, or nominal).
    pub sensor: TensionSensor<4>,
    /// Cycle configuration (kind, rate, platform).
    pub config: CycleConfig,
    /// Session configuration.
    pub session: SessionConfig,
}

/// The caller's planner: the plan's name and samples from where the firmware finds the platform,
/// checked (an error ends the run before anything moves).
pub type PlanFor<'a> = dyn FnMut(&SVector<f64, 3>) -> Result<(&'static str, SampledPlan<3>), anyhow::Error> + 'a;

/// What the caller sees of a firmware run.
pub struct Hooks<'a> {
    /// Builds and checks the plan.
    pub plan_for: &'a mut PlanFor<'a>,
    /// Called once the plan is known, before it streams (to start a log): the plan, the hello's board.
    pub started: &'a mut dyn FnMut(&SampledPlan<3>, &link::HelloReply),
    /// A stop asked for from outside (Ctrl-C, SIGTERM).
    pub request: &'a mut dyn FnMut() -> Option<Interrupt>,
    /// Each telemetry message's record, and the plan progress.
    pub record: &'a mut dyn FnMut(&CycleRecord, f64),
    /// An event: loop time (s), level, text.
    pub event: &'a mut dyn FnMut(f64, &'static str, String),
}

/// How a firmware run ended, what it measured and the plan it followed.
pub struct FirmwareRun {
    /// The outcome.
    pub outcome: Outcome,
    /// The measurements.
    pub stats: FirmwareStats,
    /// The plan.
    pub plan: SampledPlan<3>,
}

/// Why a firmware run did not get going: the link failed, or the caller's plan was refused.
pub enum Failed {
    /// The link or the firmware.
    Host(HostError),
    /// The caller's `plan_for` or `started` refused.
    Caller(anyhow::Error),
}

impl From<HostError> for Failed {
    fn from(e: HostError) -> Self {
        Failed::Host(e)
    }
}

/// Uploads, plans from where the firmware finds the platform, streams, follows the telemetry.
pub fn execute(port: &str, baud: u32, setup: Setup<'_>, hooks: Hooks<'_>) -> Result<FirmwareRun, Failed> {
    let robot = setup.robot;
    let mut link = Link::open(port, baud)?;
    let hello = link.hello()?;
    let ids = ServoId::of_cables::<4>();
    let rate = 1.0 / setup.config.period;
    let telemetry_every = (rate / 50.0).ceil().max(1.0) as u16;
    for msg in link::host::upload(
        robot,
        &setup.sensor,
        &setup.config,
        &setup.session,
        ids.map(|id| id.get()),
        WATCHDOG,
        telemetry_every,
    ) {
        link.request(&msg)?;
    }
    link.send(&ToFirmware::Commit)?;
    let current = wait_armed(&mut link)?;
    let (_, plan) = (hooks.plan_for)(&current).map_err(Failed::Caller)?;
    (hooks.started)(&plan, &hello);
    let capacity = hello.plan_capacity as usize;
    let (outcome, mut stats) = follow(&mut link, robot, &ids, &plan, capacity, hooks)?;
    stats.board = hello.board.to_string();
    stats.cpu_hz = hello.cpu_hz;
    stats.rate_hz = rate;
    stats.bad_frames = link.bad_frames;
    Ok(FirmwareRun { outcome, stats, plan })
}

/// Waits for the firmware's answer to `Commit`: where it finds the platform.
fn wait_armed(link: &mut Link) -> Result<SVector<f64, 3>, HostError> {
    let until = Instant::now() + ANSWER;
    while Instant::now() < until {
        match link.recv(until - Instant::now())? {
            Some(ToHost::Armed { pose, .. }) => return Ok(SVector::from(pose.map(f64::from))),
            Some(ToHost::Fault(f)) => {
                return Err(HostError::new(Kind::Refused, format!("the firmware refused the robot: {}", describe(&f))));
            }
            _ => {}
        }
    }
    Err(bus("no answer from the firmware to Commit"))
}

/// One telemetry message as a cycle record (what the firmware does not report stays zero).
pub fn record(robot: &SeedRobot, plan: &SampledPlan<3>, t: &link::Telemetry, n: u64) -> CycleRecord {
    use cdpr_core::session::Plan as _;
    let phase = match link::host::phase(t.phase) {
        Phase::Follow => plan.segment_of(t.consumed as usize),
        Phase::Stop => "stop",
        Phase::Hold => "hold",
    };
    let set = plan.at(f64::from(t.progress)).pose;
    CycleRecord {
        cycle: n,
        t: f64::from(t.time),
        phase,
        commanded: (0..4).map(|i| robot.winch_length(i, t.goals[i])).collect(),
        commanded_steps: t.goals.to_vec(),
        measured: (0..4).map(|i| robot.winch_length(i, t.positions[i])).collect(),
        measured_steps: t.positions.to_vec(),
        tension_set: t.tensions_set.iter().map(|&x| f64::from(x)).collect(),
        tension_est: Some(t.tensions_est.iter().map(|&x| f64::from(x)).collect()),
        tension_true: None,
        pose_set: set.iter().copied().collect(),
        pose_est: t.pose_est.map(f64::from).to_vec(),
        pose_true: None,
        positions: crate::record::positions::<cdpr_core::PlanarPose, 3>(),
        flags: link::host::flags(&t.flags),
        tracking_error: f64::from(t.tracking_error),
        period: f64::from(t.period_us) * 1e-6,
        jitter: 0.0,
        bus_time: f64::from(t.bus_us) * 1e-6,
        compute_time: f64::from(t.compute_us) * 1e-6,
        servo: std::vec![ServoStatus::default(); 4],
    }
}

/// Streams the plan and follows the run to its end.
fn follow(
    link: &mut Link,
    robot: &SeedRobot,
    ids: &[ServoId; 4],
    plan: &SampledPlan<3>,
    capacity: usize,
    hooks: Hooks<'_>,
) -> Result<(Outcome, FirmwareStats), HostError> {
    let Hooks { request, record: on_record, event, .. } = hooks;
    let n = plan.samples.len();
    link.request(&ToFirmware::PlanHeader { period: plan.period as f32, len: n as u32 })?;
    // Stop-and-wait per chunk: one frame in flight at a time fits the smallest board's receive ring.
    let mut sent = 0usize;
    let mut consumed = 0usize;
    let send_chunk = |link: &mut Link, sent: &mut usize| -> Result<(), HostError> {
        let samples: Vec<link::PlanSample> =
            (*sent..n.min(*sent + link::SampleChunk::CAPACITY)).map(|i| link::host::sample(&plan.samples[i])).collect();
        let chunk =
            link::SampleChunk::new(&samples).ok_or_else(|| HostError::new(Kind::Other, "an empty plan chunk"))?;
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
    let mut records = Stats::new();
    let (mut periods, mut computes, mut buses, mut hosts) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut telemetry, mut overruns, mut duration, mut min_stack, mut resent) = (0u64, 0u32, 0.0f64, None, 0u64);
    let mut rx_lost = RxLost::default();
    let mut faults = Vec::new();
    let mut in_flight = false;
    let mut chunk_start = 0usize;
    let mut last_beat = Instant::now();
    let (mut stop_sent, mut release_sent) = (false, false);
    let mut last_heard = Instant::now();
    let ended = loop {
        match request() {
            Some(Interrupt::Release) if !release_sent => {
                link.send(&ToFirmware::Release)?;
                release_sent = true;
            }
            Some(Interrupt::Request | Interrupt::Terminate) if !stop_sent => {
                link.send(&ToFirmware::Stop)?;
                stop_sent = true;
                event(duration, "warning", "stopping: the firmware decelerates along the plan".into());
            }
            _ => {}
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
            if last_heard.elapsed() > SILENT {
                // Before giving up: a Stop, in case the firmware still listens (its watchdog stops
                // it anyway once the host is silent).
                let _ = link.send(&ToFirmware::Stop);
                faults.push(format!("the firmware on {} went silent", link.label));
                break Outcome::LinkLost;
            }
            continue;
        };
        last_heard = Instant::now();
        match msg {
            ToHost::Ack { of: MessageKind::Samples } => in_flight = false,
            ToHost::Ack { .. } | ToHost::HelloReply(_) | ToHost::Armed { .. } => {}
            ToHost::Telemetry(t) => {
                telemetry += 1;
                consumed = consumed.max(t.consumed as usize);
                if t.period_us > 0 {
                    periods.push(f64::from(t.period_us) * 1e-6);
                }
                computes.push(f64::from(t.compute_us) * 1e-6);
                buses.push(f64::from(t.bus_us) * 1e-6);
                if t.host_us > 0 {
                    hosts.push(f64::from(t.host_us) * 1e-6);
                }
                overruns = t.overruns;
                rx_lost = RxLost { host: t.rx_lost_host, bus: t.rx_lost_bus };
                duration = f64::from(t.time);
                if t.stack_free > 0 {
                    min_stack =
                        Some(min_stack.map_or(u32::from(t.stack_free), |m: u32| m.min(u32::from(t.stack_free))));
                }
                let r = record(robot, plan, &t, telemetry);
                records.add(&r);
                on_record(&r, f64::from(t.progress));
            }
            // The chunk in flight did not arrive whole (a byte lost on the serial line): send it again.
            ToHost::Fault(Fault::Frame(_)) if in_flight => {
                sent = chunk_start;
                in_flight = false;
                resent += 1;
            }
            ToHost::Fault(f) => {
                let text = describe(&f);
                event(duration, "error", format!("firmware: {text}"));
                faults.push(text);
            }
            ToHost::Done(o) => break outcome(&o, ids),
        }
    };
    let achieved = if periods.is_empty() { 0.0 } else { periods.len() as f64 / periods.iter().sum::<f64>() };
    let message = crate::run::outcome_message(&ended, ids, faults.last().map(String::as_str));
    let max_tracking_error_m = records.max_tracking_error();
    let summary = records.summary(ended.name(), message.clone(), &crate::stats::Context::default());
    let stats = FirmwareStats {
        board: String::new(),
        cpu_hz: 0,
        outcome: ended.name().to_string(),
        message,
        telemetry,
        plan_samples: n,
        duration_s: duration,
        rate_hz: 0.0,
        achieved_rate_hz: achieved,
        period_us: percentiles_us(&mut periods),
        compute_us: percentiles_us(&mut computes),
        bus_us: percentiles_us(&mut buses),
        host_us: percentiles_us(&mut hosts),
        overruns,
        min_stack_free: min_stack,
        rx_lost,
        max_tracking_error_m,
        tension_estimated_n: summary.tension_estimated_n,
        faults,
        bad_frames: 0,
        resent_chunks: resent,
    };
    Ok((ended, stats))
}
