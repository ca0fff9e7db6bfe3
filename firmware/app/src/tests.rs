//! Host-run tests of the application's state machine: [`App`] on a [`FakeBoard`], driven a loop
//! iteration at a time ([`App::poll`]) with the host link's real frames, as `cdpr-cli run --firmware`
//! drives it.
//!
//! The fake board's host link is two byte queues (what the test's "host" sends in, the frames the
//! firmware writes out); its clock is simulated (moved by the bus's bytes and by the test's ticks);
//! its servo bus is cdpr-servo's [`VirtualBus`] with servos 1-4 in multi-turn mode, holding the
//! encoder steps of a pose on the seed circle. Their plant reaches every goal at once and reports a
//! constant load that the nominal sensor reads as [`TENSION`] newtons on each cable, so that the
//! supervisor has tensions inside its limits and forward kinematics finds the pose of the steps.

extern crate std;

use std::boxed::Box;
use std::collections::VecDeque;
use std::vec::Vec;

use cdpr_core::SeedRobot;
use cdpr_core::control::ControlKind;
use cdpr_core::cycle::CycleConfig;
use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::{SVector, Vector3};
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::SessionConfig;
use cdpr_core_f32::session::{FAILED_TRANSACTIONS, UNDERRUN_SAMPLES};
use cdpr_link::{
    BusFault, Decoder, Fault, FrameErrorKind, HelloReply, MessageKind, Outcome, Phase, PlanSample, SampleChunk, Stage,
    Telemetry, ToFirmware, ToHost,
};
use cdpr_servo::register;
use cdpr_servo::{
    Instruction, InstructionDecoder, InstructionStats, ServoCommand, ServoId, ServoPhysics, ServoState, StatusFlags,
    VirtualBus, VirtualServo,
};

use crate::bus::SERVOS;
use crate::plan::CAPACITY;
use crate::{App, Board, LossCount, Lost};

/// The control and plan period of every test, s: the CLI's 50 Hz.
const PERIOD: f64 = 0.02;
/// The tick's period, µs.
const PERIOD_US: u64 = 20_000;
/// The watchdog uploaded, s (the CLI's).
const WATCHDOG: f64 = 0.5;
/// The tension every cable's load reading gives through the nominal sensor, N: well inside the seed's
/// 1-20 N, above the 0.5 N slack threshold and below 1.2 x 20 N.
const TENSION: f64 = 5.0;
/// Wire time of one byte on the 1 Mbit/s bus (10 bits), µs.
const BYTE_US: u64 = 10;

// ---------------------------------------------------------------------------------------------------
// The fake board

/// Servos that reach every goal at once (while torque is on) and report a fixed load, no speed.
struct Holding {
    ids: [ServoId; SERVOS],
    positions: [i32; SERVOS],
    loads: [i32; SERVOS],
    torque: [bool; SERVOS],
}

impl ServoPhysics for Holding {
    fn advance(&mut self, _now_s: f64, commands: &[ServoCommand]) {
        for c in commands {
            if let Some(i) = self.ids.iter().position(|id| *id == c.id) {
                self.torque[i] = c.torque_enabled;
                if c.torque_enabled {
                    self.positions[i] = c.goal_position;
                }
            }
        }
    }

    fn state(&self, id: ServoId) -> Option<ServoState> {
        let i = self.ids.iter().position(|x| *x == id)?;
        Some(ServoState {
            position: self.positions[i],
            speed: 0,
            // A servo without torque holds nothing: its cable goes slack.
            load: if self.torque[i] { self.loads[i] } else { 0 },
            current: 0,
            voltage: 120,
            temperature: 30,
            faults: StatusFlags::NONE,
        })
    }
}

/// A board in the test's hands.
struct FakeBoard {
    /// Simulated time since boot, µs.
    now_us: u64,
    /// Bytes the host sent, not yet read by the firmware.
    host_in: VecDeque<u8>,
    /// Bytes the firmware wrote to the host, not yet read by the test.
    host_out: Vec<u8>,
    bus: VirtualBus,
    /// Reply bytes waiting on the bus.
    bus_rx: VecDeque<u8>,
    /// Every frame the firmware sent on the bus, in order.
    bus_frames: Vec<Vec<u8>>,
    /// Servos whose replies are dropped (a bus that stops answering).
    muted: Vec<ServoId>,
    /// The tick's period the firmware set, µs.
    period_us: Option<u32>,
    /// A tick the test fired and the firmware has not taken yet.
    tick: bool,
    /// The host receiver's running count of lost bytes (the test drops bytes and counts them here),
    /// and what the board reported of it.
    host_lost: u32,
    host_reported: LossCount,
    /// Drop this many bytes of the next reply on the bus, counted in `bus_lost`.
    bus_drop: usize,
    bus_lost: u32,
    bus_reported: LossCount,
}

impl FakeBoard {
    /// Servos 1-4 at `steps`, set up as `cdpr-sim`'s virtual robot after `setup` and `home`: multi-turn
    /// mode, return delay 0, torque on and holding where they are.
    fn new(steps: [i32; SERVOS], loads: [i32; SERVOS]) -> Self {
        let ids = ServoId::of_cables::<SERVOS>();
        let servos = ids.iter().zip(steps).map(|(&id, at)| VirtualServo::homed(id, at)).collect();
        let plant = Holding { ids, positions: steps, loads, torque: [true; SERVOS] };
        let mut bus = VirtualBus::with_physics(servos, Box::new(plant));
        // The plant's state into the feedback registers before the first instruction.
        bus.advance(0.0);
        FakeBoard {
            now_us: 0,
            host_in: VecDeque::new(),
            host_out: Vec::new(),
            bus,
            bus_rx: VecDeque::new(),
            bus_frames: Vec::new(),
            muted: Vec::new(),
            period_us: None,
            tick: false,
            host_lost: 0,
            host_reported: LossCount::new(),
            bus_drop: 0,
            bus_lost: 0,
            bus_reported: LossCount::new(),
        }
    }

    /// A register of the virtual servo with bus ID `id`.
    fn register(&self, id: u8, reg: &register::Register) -> i32 {
        let servo = ServoId::new(id).and_then(|id| self.bus.servo(id));
        servo.map(|s| s.get(reg)).unwrap_or_else(|| panic!("servo {id} is on the bus"))
    }

    /// The register of servos 1-4.
    fn registers(&self, reg: &register::Register) -> [i32; SERVOS] {
        core::array::from_fn(|i| self.register(i as u8 + 1, reg))
    }

    fn stats(&self) -> InstructionStats {
        self.bus.stats()
    }
}

impl Board for FakeBoard {
    const NAME: &'static str = "fake-board";

    fn host_read(&mut self) -> Result<Option<u8>, Lost> {
        self.host_reported.check(self.host_lost, 32)?;
        Ok(self.host_in.pop_front())
    }

    fn host_write(&mut self, bytes: &[u8]) {
        self.host_out.extend_from_slice(bytes);
    }

    fn bus_send(&mut self, bytes: &[u8]) {
        // As on the board: earlier bytes are dropped, and the frame takes its time on the wire.
        self.bus_rx.clear();
        self.now_us += BYTE_US * bytes.len() as u64;
        self.bus_frames.push(bytes.to_vec());
        // The servos act when the instruction's last byte has arrived (cdpr-servo's SimLink).
        self.bus.receive(self.now_us as f64 * 1e-6, bytes);
        while let Some(t) = self.bus.poll_transmit() {
            if !self.muted.contains(&t.servo) {
                // A receiver overrun: the reply's first bytes never reach the ring.
                let dropped = self.bus_drop.min(t.bytes.len());
                self.bus_drop -= dropped;
                self.bus_lost += dropped as u32;
                self.bus_rx.extend(&t.bytes[dropped..]);
            }
        }
    }

    fn bus_read(&mut self) -> Result<Option<u8>, Lost> {
        self.bus_reported.check(self.bus_lost, 32)?;
        // Each byte arrives a byte's time later; a read that finds none lets that time pass too, so
        // that the firmware's reply deadline comes on a silent bus.
        self.now_us += BYTE_US;
        Ok(self.bus_rx.pop_front())
    }

    fn micros(&self) -> u32 {
        self.now_us as u32
    }

    fn set_period_us(&mut self, period_us: u32) {
        self.period_us = Some(period_us);
    }

    fn poll_tick(&mut self) -> Option<u32> {
        core::mem::take(&mut self.tick).then_some(0)
    }

    fn cycles(&self) -> u32 {
        (self.now_us * 16) as u32
    }

    fn cpu_hz(&self) -> u32 {
        16_000_000
    }
}

// ---------------------------------------------------------------------------------------------------
// The host's side

/// The firmware on the fake board, the seed robot, and the host's decoder.
struct Rig {
    app: App,
    board: FakeBoard,
    decoder: Decoder<ToHost, 512>,
    robot: SeedRobot,
    /// The steps the servos were placed at.
    placed: [i32; SERVOS],
    /// When the next tick is due, µs.
    next_tick_us: u64,
}

/// The encoder steps of the seed robot at `pose`: the winch steps of its inverse-kinematics lengths.
fn steps_at(robot: &SeedRobot, pose: &SVector<f64, 3>) -> [i32; SERVOS] {
    let k = inverse(robot, pose).expect("the pose is in the frame");
    core::array::from_fn(|i| robot.winch_steps(i, k.lengths[i]).expect("the length is in the winch's range"))
}

impl Rig {
    /// The servos at the seed circle's pose at s = 0, each cable reading [`TENSION`].
    fn new() -> Rig {
        let robot = cdpr_core::seed::robot();
        let placed = steps_at(&robot, &cdpr_core::seed::circle_pose(0.0));
        let sensor = TensionSensor::nominal(&robot);
        let loads = core::array::from_fn(|i| (TENSION / sensor.servos[i].newton_per_count).round() as i32);
        Rig {
            app: App::new(FakeBoard::NAME),
            board: FakeBoard::new(placed, loads),
            decoder: Decoder::new(),
            robot,
            placed,
            next_tick_us: 0,
        }
    }

    fn send(&mut self, msg: &ToFirmware) {
        let mut buf = [0u8; cdpr_link::MAX_FRAME];
        let frame = cdpr_link::encode(msg, &mut buf).expect("every host message fits a frame");
        self.board.host_in.extend(frame.iter().copied());
    }

    /// One iteration of the firmware's main loop; the messages it sent.
    fn poll(&mut self) -> Vec<ToHost> {
        self.app.poll(&mut self.board);
        let out = core::mem::take(&mut self.board.host_out);
        self.decoder.feed(&out).map(|r| r.unwrap_or_else(|e| panic!("the firmware sent a bad frame: {e:?}"))).collect()
    }

    /// Sends `msg` and runs one iteration; the answers.
    fn request(&mut self, msg: &ToFirmware) -> Vec<ToHost> {
        self.send(msg);
        self.poll()
    }

    /// Fires the next tick on schedule and runs one iteration; what the firmware sent.
    fn tick(&mut self) -> Vec<ToHost> {
        self.board.now_us = self.board.now_us.max(self.next_tick_us);
        self.next_tick_us += PERIOD_US;
        self.board.tick = true;
        self.poll()
    }

    /// Hello, the seed robot's upload with `kind` control, and Commit: the located pose and steps.
    fn arm(&mut self, kind: ControlKind, telemetry_every: u16) -> ([f32; 3], [i32; SERVOS]) {
        let hello = self.request(&ToFirmware::Hello { version: cdpr_link::PROTOCOL_VERSION });
        let expected = HelloReply {
            version: cdpr_link::PROTOCOL_VERSION,
            board: cdpr_link::Name::truncated(FakeBoard::NAME),
            cpu_hz: 16_000_000,
            plan_capacity: CAPACITY as u16,
        };
        assert_eq!(hello, [ToHost::HelloReply(expected)]);
        let sensor = TensionSensor::nominal(&self.robot);
        let config = CycleConfig::new(kind, PERIOD);
        let runner = SessionConfig::default();
        let ids = ServoId::of_cables::<SERVOS>().map(|id| id.get());
        for msg in cdpr_link::host::upload(&self.robot, &sensor, &config, &runner, ids, WATCHDOG, telemetry_every) {
            assert_eq!(self.request(&msg), [ToHost::Ack { of: msg.kind() }], "upload of {:?}", msg.kind());
        }
        match self.request(&ToFirmware::Commit)[..] {
            [ToHost::Armed { pose, positions }] => (pose, positions),
            ref other => panic!("commit: {other:?}"),
        }
    }

    /// Announces a plan of `len` samples and streams `samples` (which may be fewer), three a frame.
    fn plan(&mut self, len: u32, samples: &[PlanSample]) {
        let header = ToFirmware::PlanHeader { period: PERIOD as f32, len };
        assert_eq!(self.request(&header), [ToHost::Ack { of: MessageKind::PlanHeader }]);
        for (c, chunk) in samples.chunks(SampleChunk::CAPACITY).enumerate() {
            let first = (c * SampleChunk::CAPACITY) as u32;
            let msg = ToFirmware::Samples { first, samples: SampleChunk::new(chunk).expect("1 to 3 samples") };
            assert_eq!(self.request(&msg), [ToHost::Ack { of: MessageKind::Samples }], "samples from {first}");
        }
    }

    /// Starts the plan; the first tick is due a period later.
    fn start(&mut self) {
        assert_eq!(self.request(&ToFirmware::Start), [ToHost::Ack { of: MessageKind::Start }]);
        assert_eq!(self.board.period_us, Some(PERIOD_US as u32), "the tick runs at the uploaded period");
        self.next_tick_us = self.board.now_us + PERIOD_US;
    }

    /// Ticks until the run ends (a heartbeat before every fifth tick, as the host's every 100 ms, if
    /// `heartbeat`); what each tick sent, the last one holding the `Done`.
    fn run_to_end(&mut self, heartbeat: bool, max_ticks: usize) -> Vec<Vec<ToHost>> {
        let mut ticks = Vec::new();
        for j in 0..max_ticks {
            if heartbeat && j % 5 == 0 {
                self.send(&ToFirmware::Heartbeat);
            }
            let out = self.tick();
            let done = done(&out).is_some();
            ticks.push(out);
            if done {
                return ticks;
            }
        }
        panic!("no Done in {max_ticks} ticks")
    }
}

/// A still plan of `len` samples at `pose`.
fn still(pose: [f32; 3], len: usize) -> Vec<PlanSample> {
    std::vec![PlanSample::still(pose.into()); len]
}

/// A straight move of `dx` m along x from `from`, in `len` samples with a cosine velocity profile (at
/// rest at both ends), its velocity and acceleration exact.
fn straight(from: [f32; 3], dx: f64, len: usize) -> Vec<PlanSample> {
    let p0 = Vector3::new(from[0] as f64, from[1] as f64, from[2] as f64);
    let duration = (len - 1) as f64 * PERIOD;
    let w = core::f64::consts::PI / duration;
    (0..len)
        .map(|k| {
            let a = w * k as f64 * PERIOD;
            let pose = p0 + Vector3::x() * (dx * 0.5 * (1.0 - a.cos()));
            let velocity = Vector3::x() * (dx * 0.5 * w * a.sin());
            let acceleration = Vector3::x() * (dx * 0.5 * w * w * a.cos());
            cdpr_link::host::sample(&cdpr_core::session::PlanSample { pose, velocity, acceleration })
        })
        .collect()
}

fn telemetry(msgs: &[ToHost]) -> Option<Telemetry> {
    msgs.iter().find_map(|m| if let ToHost::Telemetry(t) = m { Some(*t) } else { None })
}

fn done(msgs: &[ToHost]) -> Option<Outcome> {
    msgs.iter().find_map(|m| if let ToHost::Done(o) = m { Some(*o) } else { None })
}

fn faults(msgs: &[ToHost]) -> Vec<Fault> {
    msgs.iter().filter_map(|m| if let ToHost::Fault(f) = m { Some(*f) } else { None }).collect()
}

/// The firmware's messages of ticks `ticks` in one list, in order.
fn flat(ticks: &[Vec<ToHost>]) -> Vec<ToHost> {
    ticks.iter().flatten().copied().collect()
}

/// The phases of the telemetry in `msgs`, consecutive repeats merged.
fn phases(msgs: &[ToHost]) -> Vec<Phase> {
    let mut out: Vec<Phase> = Vec::new();
    for m in msgs {
        if let ToHost::Telemetry(t) = m
            && out.last() != Some(&t.phase)
        {
            out.push(t.phase);
        }
    }
    out
}

/// An instruction the firmware sent on the bus.
#[derive(Debug, PartialEq)]
struct Sent {
    /// The instruction byte.
    code: u8,
    /// The first register.
    address: u8,
    /// SYNC_WRITE's blocks: ID and data (none for a SYNC_READ).
    blocks: Vec<(u8, Vec<u8>)>,
}

/// The instructions in the bus frames `frames`.
fn instructions(frames: &[Vec<u8>]) -> Vec<Sent> {
    let mut out = Vec::new();
    let mut d = InstructionDecoder::new();
    for f in frames {
        let mut rest = &f[..];
        while !rest.is_empty() {
            let n = d.push(rest);
            rest = &rest[n..];
            while let Some(p) = d.poll() {
                let p = p.expect("the firmware sends valid frames");
                let ins = Instruction::parse(&p).expect("the firmware sends known instructions");
                let (address, blocks) = match ins {
                    Instruction::SyncWrite { address, .. } => {
                        (address, ins.sync_blocks().map(|(id, b)| (id, b.to_vec())).collect())
                    }
                    Instruction::SyncRead { address, .. } => (address, Vec::new()),
                    ref other => panic!("the firmware sends only SYNC_WRITE and SYNC_READ, not {other:?}"),
                };
                out.push(Sent { code: p.instruction, address, blocks });
            }
        }
    }
    out
}

fn near(a: f32, b: f64, tol: f64, what: &str) {
    assert!((a as f64 - b).abs() <= tol, "{what}: {a} is not within {tol} of {b}");
}

// ---------------------------------------------------------------------------------------------------
// A whole run

#[test]
fn a_full_run_arms_at_the_placed_pose_streams_telemetry_drives_the_bus_and_completes() {
    let mut rig = Rig::new();
    let telemetry_every = 2;
    let (pose, positions) = rig.arm(ControlKind::Position, telemetry_every);
    // The servos report the steps they were placed at (multi-turn: register = plant steps, no offset).
    assert_eq!(positions, rig.placed);
    // Forward kinematics of those steps: each length is rounded to a step (24.5 um of cable, half of
    // it at most), which moves the pose by about as much; locate iterates to a 10 um step in f32.
    // 0.1 mm and 0.5 mrad hold that with a margin; a wrong cable order or winch sign is off by cm.
    let placed = cdpr_core::seed::circle_pose(0.0);
    near(pose[0], placed[0], 1e-4, "located x");
    near(pose[1], placed[1], 1e-4, "located y");
    near(pose[2], placed[2], 5e-4, "located phi");
    assert_eq!(rig.board.stats().goal_position_writes, 0, "arming writes no goal");

    // A 10 mm straight move along x in 40 samples (0.78 s), planned from the located pose.
    let len = 40;
    let plan = straight(pose, 0.010, len);
    rig.plan(len as u32, &plan);
    rig.start();
    // Start holds the servos where they are (one SYNC_WRITE of four goals), then torque on.
    assert_eq!(rig.board.stats().goal_position_writes, 4);
    assert_eq!(rig.board.registers(&register::GOAL_POSITION), rig.placed);
    assert_eq!(rig.board.registers(&register::TORQUE_ENABLE), [1; SERVOS]);

    let before = rig.board.stats();
    let mut first_goals = None;
    let mut ticks = 0;
    let mut last = None;
    let mut completed = false;
    for (j, sample) in plan.iter().enumerate() {
        if j % 5 == 0 {
            rig.send(&ToFirmware::Heartbeat);
        }
        let out = rig.tick();
        ticks += 1;
        let end = done(&out);
        assert!(faults(&out).is_empty(), "tick {j}: {out:?}");
        // One SYNC_WRITE of four goals and one SYNC_READ per tick.
        let s = rig.board.stats();
        assert_eq!(s.sync_write - before.sync_write, ticks, "tick {j}");
        assert_eq!(s.sync_read - before.sync_read, ticks, "tick {j}");
        assert_eq!(s.goal_position_writes - before.goal_position_writes, 4 * ticks, "tick {j}");
        // Telemetry every `telemetry_every` ticks from the first, and with the last.
        let t = telemetry(&out);
        assert_eq!(t.is_some(), j % telemetry_every as usize == 0 || end.is_some(), "tick {j}: {out:?}");
        if let Some(t) = t {
            assert_eq!(t.phase, Phase::Follow, "tick {j}");
            // The plan advances one sample per tick (the ticks come exactly on the plan's period);
            // the fraction holds only the f32 clock's rounding (under the session's 1e-5 reach).
            near(t.progress, j as f64, 1e-3, "progress");
            assert_eq!(t.consumed, j as u32);
            assert_eq!(t.received, len as u32);
            // Time since Start: j periods, in f32 (0.8 s resolves 60 ns).
            near(t.time, j as f64 * PERIOD, 1e-6, "time");
            // The fake board's ticks come exactly a period apart (none before the first).
            assert_eq!(t.period_us, if j == 0 { 0 } else { PERIOD_US as u32 }, "tick {j}");
            assert_eq!(t.overruns, 0);
            // The goals reported are the ones the servos hold now: this tick's SYNC_WRITE carried them.
            assert_eq!(t.goals, rig.board.registers(&register::GOAL_POSITION), "tick {j}");
            // 48 bytes out and 84 back at 10 us each on the fake wire, plus 10 us for each read that
            // found no byte while the firmware polled for the replies (a few).
            assert!((1320..=1400).contains(&t.bus_us), "tick {j}: bus {} us", t.bus_us);
            // The loads read TENSION through the nominal sensor: one count is 0.18 N, so the rounded
            // load is within 0.09 N of it, and the filter starts at the first reading.
            for (i, f) in t.tensions_est.iter().enumerate() {
                near(*f, TENSION, 0.1, &std::format!("tick {j}: tension {i}"));
            }
            // The estimate is the forward kinematics of the goals sent a tick before, which were computed
            // for the set pose led by the servo lag plus a period (30 ms; the move peaks at 20 mm/s,
            // so 0.6 mm ahead of the set pose a period earlier, 0.2 mm ahead of this one), less a
            // pretension stretch planned at other tensions than the TENSION read and corrected with
            // it (L dF / EA: 1 m x 5 N / 10 kN = 0.5 mm at most). 1 mm holds both (0.4 mm measured);
            // a goal a tick late or a wrong stretch sign would not.
            for (a, (est, set)) in t.pose_est.iter().zip(sample.pose.iter()).take(2).enumerate() {
                near(*est, *set as f64, 1e-3, &std::format!("tick {j}: pose axis {a}"));
            }
            assert!(t.tracking_error < 1e-3, "tick {j}: tracking {}", t.tracking_error);
            first_goals.get_or_insert(t.goals);
            last = Some(t);
        }
        if let Some(o) = end {
            assert_eq!(o, Outcome::Completed, "tick {j}");
            // The plan's last sample, L - 1, is reached after L - 1 periods.
            assert_eq!(j, len - 1, "completed at tick {j}");
            completed = true;
        }
    }
    assert!(completed, "no Done by the plan's last sample");
    let (Some(first), Some(last)) = (first_goals, last) else { panic!("no telemetry") };
    assert_eq!(last.consumed, len as u32 - 1, "the last telemetry is of the plan's last sample");
    // The goals moved by the plan's move: the pretension stretch is fixed at the first cycle, so it
    // cancels between the first goals and the last; each side rounds to a step (and f32 against f64
    // inverse kinematics differs by far less), so within 2 steps of the f64 model's steps.
    let p = |s: &PlanSample| Vector3::new(s.pose[0] as f64, s.pose[1] as f64, s.pose[2] as f64);
    let (a, b) = (steps_at(&rig.robot, &p(&plan[0])), steps_at(&rig.robot, &p(&plan[len - 1])));
    for i in 0..SERVOS {
        let moved = last.goals[i] - first[i];
        let planned = b[i] - a[i];
        assert!((moved - planned).abs() <= 2, "cable {i}: goals moved {moved} steps, the plan {planned}");
        // 10 mm of travel changes some cable by hundreds of steps: the check is not vacuous.
    }
    assert!((0..SERVOS).any(|i| (b[i] - a[i]).abs() > 100), "the move changes the lengths");
    // Armed again: the plan is gone, so Start needs a new one.
    assert_eq!(
        rig.request(&ToFirmware::Start),
        [ToHost::Fault(Fault::Missing { part: MessageKind::Samples, index: None })]
    );
}

// ---------------------------------------------------------------------------------------------------
// Stops the firmware makes by itself

#[test]
fn a_silent_host_trips_the_watchdog_and_the_run_stops_under_control() {
    let mut rig = Rig::new();
    let (pose, _) = rig.arm(ControlKind::Position, 1);
    let len = 100;
    rig.plan(len, &still(pose, len as usize));
    rig.start();
    // No frame from the host after Start (nothing, not even a heartbeat).
    let ticks = rig.run_to_end(false, 60);
    // The watchdog is checked before each tick, n periods after Start: the first tick whose silence
    // exceeds 0.5 s is the 26th (n = 26, 0.52 s); at n = 25 it is exactly 0.5 s, not above.
    let first = (WATCHDOG / PERIOD).floor() as usize + 1;
    let fired: Vec<usize> = (0..ticks.len()).filter(|&j| !faults(&ticks[j]).is_empty()).collect();
    assert_eq!(fired, [first - 1], "one watchdog fault, at the {first}th tick");
    match faults(&ticks[first - 1])[..] {
        // Silent from Start to this tick: 26 periods, exactly on the fake clock (f32 of 0.52).
        [Fault::Watchdog { silent }] => near(silent, first as f64 * PERIOD, 1e-6, "silent"),
        ref other => panic!("{other:?}"),
    }
    // Following until then; the stop begins in the same tick, decelerates and holds.
    assert_eq!(phases(&flat(&ticks[..first - 1])), [Phase::Follow]);
    assert_eq!(phases(&flat(&ticks[first - 1..])), [Phase::Stop, Phase::Hold]);
    let last = ticks.last().expect("ticks");
    assert_eq!(telemetry(last).map(|t| t.phase), Some(Phase::Hold));
    assert_eq!(done(last), Some(Outcome::LinkLost));
    // A still plan stops in its shortest stop (min_stop 0.05 s: the rate falls 0.4 a period), so the
    // hold comes three ticks after the stop began.
    assert_eq!(ticks.len() - first, 3, "{} ticks of stop", ticks.len() - first);
}

#[test]
fn heartbeats_keep_the_watchdog_quiet() {
    let mut rig = Rig::new();
    let (pose, _) = rig.arm(ControlKind::Position, 5);
    // 1.5 s of plan: three watchdog times.
    let len = 76;
    rig.plan(len, &still(pose, len as usize));
    rig.start();
    let ticks = rig.run_to_end(true, 100);
    assert!(faults(&flat(&ticks)).is_empty(), "{:?}", faults(&flat(&ticks)));
    assert_eq!(done(ticks.last().expect("ticks")), Some(Outcome::Completed));
    assert_eq!(ticks.len(), len as usize);
}

#[test]
fn a_plan_announced_longer_than_sent_underruns() {
    let mut rig = Rig::new();
    let (pose, _) = rig.arm(ControlKind::Position, 1);
    // 50 samples announced, 10 sent (0..=9).
    let sent = 10;
    rig.plan(50, &still(pose, sent));
    rig.start();
    let ticks = rig.run_to_end(true, 40);
    // The session stops when fewer than UNDERRUN_SAMPLES samples lie ahead of the present one: at
    // sample k with sent - 1 - k < 2, i.e. k = 8, reached at tick 8.
    let at = (0..sent).find(|&k| ((sent - 1 - k) as f32) < UNDERRUN_SAMPLES).expect("some k");
    assert_eq!(at, 8);
    let with_fault: Vec<usize> = (0..ticks.len()).filter(|&j| !faults(&ticks[j]).is_empty()).collect();
    assert_eq!(with_fault, [at], "one underrun fault");
    // `needed` is the first sample not sent, `received` the samples sent.
    assert_eq!(faults(&ticks[at]), [Fault::PlanUnderrun { needed: sent as u32, received: sent as u32 }]);
    assert_eq!(phases(&flat(&ticks[..at])), [Phase::Follow]);
    assert_eq!(phases(&flat(&ticks[at..])), [Phase::Stop, Phase::Hold]);
    assert_eq!(done(ticks.last().expect("ticks")), Some(Outcome::Underrun { needed: sent as u32 }));
    // Never past the samples that arrived: the set-point waits at the newest, 9.
    for t in flat(&ticks).iter().filter_map(|m| telemetry(core::slice::from_ref(m))) {
        assert!(t.progress <= (sent - 1) as f32, "progress {}", t.progress);
    }
}

/// Runs a still plan, mutes `muted` from tick `from` on: the ticks until the run ended.
fn mute_bus_from(muted: &[u8], from: usize) -> (Rig, Vec<Vec<ToHost>>) {
    let mut rig = Rig::new();
    let (pose, _) = rig.arm(ControlKind::Position, 1);
    let len = 50;
    rig.plan(len, &still(pose, len as usize));
    rig.start();
    let mut ticks = Vec::new();
    for j in 0..from {
        if j % 5 == 0 {
            rig.send(&ToFirmware::Heartbeat);
        }
        ticks.push(rig.tick());
    }
    assert!(done(&flat(&ticks)).is_none() && faults(&flat(&ticks)).is_empty(), "running before the mute");
    rig.board.muted = muted.iter().map(|&id| ServoId::new(id).expect("an id")).collect();
    let rest = rig.run_to_end(true, 20);
    ticks.extend(rest);
    (rig, ticks)
}

#[test]
fn a_bus_that_stops_answering_ends_the_run_after_the_failed_transactions_and_not_before() {
    let from = 5;
    let (rig, ticks) = mute_bus_from(&[1, 2, 3, 4], from);
    let failed = FAILED_TRANSACTIONS as usize;
    // The run ends in the tick of the FAILED_TRANSACTIONS-th failed transaction in a row.
    assert_eq!(ticks.len(), from + failed, "ended {} ticks after the mute", ticks.len() - from);
    // Before it, the failed ticks step on the last readings: telemetry, no fault, no Done.
    for (j, out) in ticks.iter().enumerate().take(from + failed - 1) {
        assert!(faults(out).is_empty() && done(out).is_none(), "tick {j}: {out:?}");
        assert!(telemetry(out).is_some(), "tick {j} runs the cycle");
    }
    // Nothing came back at all: a timeout, on the first servo that did not answer (ID 1).
    let last = ticks.last().expect("ticks");
    assert_eq!(faults(last), [Fault::Bus { servo: 1, error: BusFault::Timeout }]);
    assert_eq!(done(last), Some(Outcome::BusLost { servo: 1 }));
    // Without the bus nothing can be commanded: the servos keep their torque and the last goals (the
    // failed ticks' SYNC_WRITEs still went out; the still plan's goals are the same each tick).
    assert_eq!(rig.board.registers(&register::TORQUE_ENABLE), [1; SERVOS]);
    let before = telemetry(&ticks[ticks.len() - 2]).expect("telemetry of the tick before");
    assert_eq!(rig.board.registers(&register::GOAL_POSITION), before.goals);
}

#[test]
fn one_servo_that_stops_answering_is_named_in_bus_lost() {
    let from = 3;
    let (_, ticks) = mute_bus_from(&[3], from);
    assert_eq!(ticks.len(), from + FAILED_TRANSACTIONS as usize);
    let last = ticks.last().expect("ticks");
    // Cable index 2's servo, ID 3: a timeout, as the others' replies came and its did not (the
    // retry asks it alone and it stays silent).
    assert_eq!(faults(last), [Fault::Bus { servo: 3, error: BusFault::Timeout }]);
    assert_eq!(done(last), Some(Outcome::BusLost { servo: 3 }));
}

#[test]
fn fewer_failed_transactions_in_a_row_keep_the_run_going() {
    let mut rig = Rig::new();
    let (pose, _) = rig.arm(ControlKind::Position, 1);
    // A 10 mm move in 30 samples: mid-way the goals change by about 20 steps a tick, so stale readings
    // show.
    let len = 30;
    rig.plan(len as u32, &straight(pose, 0.010, len));
    rig.start();
    let all: Vec<ServoId> = ServoId::of_cables::<SERVOS>().to_vec();
    let failed = FAILED_TRANSACTIONS as usize;
    // Two bursts of one failure fewer than the limit mid-move, one good transaction between them: the
    // count is of failures in a row, so it starts again. (The goals still reach the servos; only the
    // replies are lost. The supervisor sees stale goals for two cycles a burst, under its three.)
    let from = 10;
    let silent =
        |j: usize| (from..from + failed - 1).contains(&j) || (from + failed..from + 2 * failed - 1).contains(&j);
    let mut ticks: Vec<Vec<ToHost>> = Vec::new();
    for j in 0..len + 5 {
        if j % 5 == 0 {
            rig.send(&ToFirmware::Heartbeat);
        }
        rig.board.muted = if silent(j) { all.clone() } else { Vec::new() };
        let before = rig.board.bus_frames.len();
        let out = rig.tick();
        // A failed transaction is asked once again (the retry): two bursts on the bus that tick.
        assert_eq!(rig.board.bus_frames.len() - before, if silent(j) { 2 } else { 1 }, "tick {j}");
        assert!(faults(&out).is_empty(), "tick {j}: {out:?}");
        let t = telemetry(&out).expect("every tick runs the cycle");
        // The positions a cycle runs on are the readings of the transaction before it.
        if j >= 1 && silent(j - 1) {
            // That one failed: the cycle steps on the last readings, those of the tick before.
            let prev = telemetry(ticks.last().expect("a tick before")).expect("telemetry");
            assert_eq!(t.positions, prev.positions, "tick {j}: stale readings");
        } else if j >= 2 && silent(j - 2) {
            // The first good transaction after a burst: fresh readings of servos that moved meanwhile.
            let prev = telemetry(ticks.last().expect("a tick before")).expect("telemetry");
            assert_ne!(t.positions, prev.positions, "tick {j}: fresh readings");
        }
        let end = done(&out);
        ticks.push(out);
        if let Some(o) = end {
            assert_eq!(o, Outcome::Completed);
            break;
        }
    }
    assert_eq!((0..ticks.len()).filter(|&j| silent(j)).count(), 2 * (failed - 1), "both bursts ran");
    assert_eq!(ticks.len(), len, "completed on schedule, at the plan's last sample");
}

// ---------------------------------------------------------------------------------------------------
// The host's stops

#[test]
fn release_turns_torque_off_on_every_servo_and_ends_the_run() {
    let mut rig = Rig::new();
    let (pose, _) = rig.arm(ControlKind::Position, 1);
    rig.plan(50, &still(pose, 50));
    rig.start();
    for _ in 0..5 {
        let out = rig.tick();
        assert!(done(&out).is_none() && faults(&out).is_empty(), "{out:?}");
    }
    assert_eq!(rig.board.registers(&register::TORQUE_ENABLE), [1; SERVOS]);
    let frames = rig.board.bus_frames.len();
    // Between ticks: the answer comes in that loop iteration, before any tick.
    let out = rig.request(&ToFirmware::Release);
    assert_eq!(out, [ToHost::Ack { of: MessageKind::Release }, ToHost::Done(Outcome::Released)]);
    // One frame on the bus: a SYNC_WRITE of torque enable (40) = 0 to servos 1-4.
    let sent = instructions(&rig.board.bus_frames[frames..]);
    let off = (0..SERVOS as u8).map(|i| (i + 1, std::vec![0u8])).collect::<Vec<_>>();
    let code = cdpr_servo::InstructionCode::SyncWrite as u8;
    assert_eq!(sent, [Sent { code, address: register::TORQUE_ENABLE.address, blocks: off }]);
    assert_eq!(rig.board.registers(&register::TORQUE_ENABLE), [0; SERVOS]);
    // The run is over: a tick sends nothing, to the host or the bus.
    let goals = rig.board.stats().goal_position_writes;
    assert_eq!(rig.tick(), []);
    assert_eq!(rig.board.bus_frames.len(), frames + 1);
    assert_eq!(rig.board.stats().goal_position_writes, goals);
}

#[test]
fn stop_decelerates_along_the_plan_holds_and_ends_interrupted() {
    let mut rig = Rig::new();
    let (pose, _) = rig.arm(ControlKind::Position, 1);
    // 20 mm in 1 s: at the middle (sample 25) the plan moves at 31 mm/s, and a stop at 0.5 m/s^2
    // takes 63 ms from there.
    let len = 51;
    let plan = straight(pose, 0.020, len);
    rig.plan(len as u32, &plan);
    rig.start();
    let mut ticks = Vec::new();
    for j in 0..25 {
        if j % 5 == 0 {
            rig.send(&ToFirmware::Heartbeat);
        }
        ticks.push(rig.tick());
    }
    assert_eq!(phases(&flat(&ticks)), [Phase::Follow]);
    assert_eq!(rig.request(&ToFirmware::Stop), [ToHost::Ack { of: MessageKind::Stop }]);
    let after = rig.run_to_end(true, 20);
    assert!(faults(&flat(&after)).is_empty());
    assert_eq!(phases(&flat(&after)), [Phase::Stop, Phase::Hold]);
    assert_eq!(done(after.last().expect("ticks")), Some(Outcome::Interrupted));
    // Decelerating: the plan advances less than a sample a tick, and less each tick, until it stands.
    let progress: Vec<f32> = after.iter().filter_map(|t| telemetry(t)).map(|t| t.progress).collect();
    let steps: Vec<f32> = progress.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(steps.len() >= 2, "{progress:?}");
    assert!(steps.iter().all(|s| *s < 0.99), "slower than the plan: {steps:?}");
    assert!(steps.windows(2).all(|w| w[1] <= w[0]), "slowing down: {steps:?}");
    assert_eq!(*steps.last().expect("steps"), 0.0, "standing at the end: {steps:?}");
    // The stop begins at the tick after Stop, which still advances a whole sample; then the rate falls
    // 20 ms / 63 ms = 0.32 of the plan's a tick: 0.68, 0.36, 0.05, and 0 at the fifth tick, the hold.
    assert_eq!(after.len(), 5, "{progress:?}");
    // Short of the plan's end: stopped, not completed.
    assert!(*progress.last().expect("progress") < (len - 1) as f32);
}

// ---------------------------------------------------------------------------------------------------
// Bad messages: a fault each, and nothing moves

fn assert_nothing_written(rig: &Rig) {
    let s = rig.board.stats();
    assert_eq!(s.goal_position_writes, 0, "no goal reached the bus");
    assert_eq!(s.sync_write, 0, "no write reached the bus");
    assert_eq!(rig.board.registers(&register::GOAL_POSITION), rig.placed, "the servos hold where they were");
}

#[test]
fn a_wrong_protocol_version_is_refused() {
    let mut rig = Rig::new();
    let wrong = cdpr_link::PROTOCOL_VERSION + 1;
    assert_eq!(
        rig.request(&ToFirmware::Hello { version: wrong }),
        [ToHost::Fault(Fault::Version { expected: cdpr_link::PROTOCOL_VERSION, received: wrong })]
    );
    // Still greeting: an upload is out of order until a good hello.
    let robot = cdpr_core::seed::robot();
    let sensor = TensionSensor::nominal(&robot);
    let config = CycleConfig::new(ControlKind::Position, PERIOD);
    let msgs = cdpr_link::host::upload(&robot, &sensor, &config, &SessionConfig::default(), [1, 2, 3, 4], 0.5, 1);
    assert_eq!(
        rig.request(&msgs[0]),
        [ToHost::Fault(Fault::OutOfOrder { message: MessageKind::Cable, stage: Stage::Greeting })]
    );
    assert!(matches!(
        rig.request(&ToFirmware::Hello { version: cdpr_link::PROTOCOL_VERSION })[..],
        [ToHost::HelloReply(_)]
    ));
    assert_nothing_written(&rig);
}

#[test]
fn start_before_commit_is_refused_and_nothing_moves() {
    let mut rig = Rig::new();
    // Before anything: out of order at the greeting.
    assert_eq!(
        rig.request(&ToFirmware::Start),
        [ToHost::Fault(Fault::OutOfOrder { message: MessageKind::Start, stage: Stage::Greeting })]
    );
    assert!(matches!(
        rig.request(&ToFirmware::Hello { version: cdpr_link::PROTOCOL_VERSION })[..],
        [ToHost::HelloReply(_)]
    ));
    // Uploaded but not committed: out of order while uploading; a plan header too.
    let robot = cdpr_core::seed::robot();
    let sensor = TensionSensor::nominal(&robot);
    let config = CycleConfig::new(ControlKind::Position, PERIOD);
    for msg in cdpr_link::host::upload(&robot, &sensor, &config, &SessionConfig::default(), [1, 2, 3, 4], 0.5, 1) {
        assert_eq!(rig.request(&msg), [ToHost::Ack { of: msg.kind() }]);
    }
    assert_eq!(
        rig.request(&ToFirmware::Start),
        [ToHost::Fault(Fault::OutOfOrder { message: MessageKind::Start, stage: Stage::Uploading })]
    );
    assert_eq!(
        rig.request(&ToFirmware::PlanHeader { period: 0.02, len: 10 }),
        [ToHost::Fault(Fault::OutOfOrder { message: MessageKind::PlanHeader, stage: Stage::Uploading })]
    );
    // Committed, but no plan: the samples are missing.
    assert!(matches!(rig.request(&ToFirmware::Commit)[..], [ToHost::Armed { .. }]));
    assert_eq!(
        rig.request(&ToFirmware::Start),
        [ToHost::Fault(Fault::Missing { part: MessageKind::Samples, index: None })]
    );
    // A plan header and one sample: Start wants two.
    assert_eq!(
        rig.request(&ToFirmware::PlanHeader { period: 0.02, len: 10 }),
        [ToHost::Ack { of: MessageKind::PlanHeader }]
    );
    let one = SampleChunk::new(&still([0.0; 3], 1)).expect("a chunk");
    assert_eq!(
        rig.request(&ToFirmware::Samples { first: 0, samples: one }),
        [ToHost::Ack { of: MessageKind::Samples }]
    );
    assert_eq!(
        rig.request(&ToFirmware::Start),
        [ToHost::Fault(Fault::Missing { part: MessageKind::Samples, index: None })]
    );
    // Stop is for a run.
    assert_eq!(
        rig.request(&ToFirmware::Stop),
        [ToHost::Fault(Fault::OutOfOrder { message: MessageKind::Stop, stage: Stage::Armed })]
    );
    // No tick runs a cycle without a run.
    assert_eq!(rig.tick(), []);
    assert_nothing_written(&rig);
    // Release is taken armed too (a host giving up between runs): torque off, no run to end.
    assert_eq!(rig.request(&ToFirmware::Release), [ToHost::Ack { of: MessageKind::Release }]);
    assert_eq!(rig.board.registers(&register::TORQUE_ENABLE), [0; SERVOS]);
    assert_eq!(rig.board.stats().goal_position_writes, 0, "no goal reached the bus");
}

#[test]
fn a_corrupted_frame_is_refused_and_the_next_one_taken() {
    let mut rig = Rig::new();
    let mut buf = [0u8; cdpr_link::MAX_FRAME];
    // A plan header: no zero byte in its message (variant 6, 0.02 as f32, 100), so byte 2 is data in
    // COBS's first block; a bit flipped there fails the CRC.
    let mut frame =
        cdpr_link::encode(&ToFirmware::PlanHeader { period: 0.02, len: 100 }, &mut buf).expect("fits").to_vec();
    assert!(frame[0] > 3, "COBS's first block holds bytes 1 and 2");
    frame[2] ^= 0x04;
    rig.board.host_in.extend(frame);
    match rig.poll()[..] {
        [ToHost::Fault(Fault::Frame(FrameErrorKind::Crc))] => {}
        ref other => panic!("flipped bit: {other:?}"),
    }
    assert!(matches!(
        rig.request(&ToFirmware::Hello { version: cdpr_link::PROTOCOL_VERSION })[..],
        [ToHost::HelloReply(_)]
    ));
    assert_nothing_written(&rig);
}

// ---------------------------------------------------------------------------------------------------
// What the receivers lose

#[test]
fn bytes_lost_from_the_host_are_reported_and_the_next_frame_is_taken() {
    let mut rig = Rig::new();
    assert!(matches!(
        rig.request(&ToFirmware::Hello { version: cdpr_link::PROTOCOL_VERSION })[..],
        [ToHost::HelloReply(_)]
    ));
    // A plan header whose byte 2 the receiver lost (an overrun): the loss is reported as what it is,
    // then the frame it damaged fails its CRC; the next frame is taken.
    let mut buf = [0u8; cdpr_link::MAX_FRAME];
    let mut frame =
        cdpr_link::encode(&ToFirmware::PlanHeader { period: 0.02, len: 100 }, &mut buf).expect("fits").to_vec();
    frame.remove(2);
    rig.board.host_lost += 1;
    rig.board.host_in.extend(frame);
    match rig.poll()[..] {
        [ToHost::Fault(Fault::Lost { bytes: 1 }), ToHost::Fault(Fault::Frame(_))] => {}
        ref other => panic!("a lost byte: {other:?}"),
    }
    assert!(matches!(
        rig.request(&ToFirmware::Hello { version: cdpr_link::PROTOCOL_VERSION })[..],
        [ToHost::HelloReply(_)]
    ));
    assert_nothing_written(&rig);
}

#[test]
fn bytes_lost_on_the_bus_cost_a_retry_and_show_in_telemetry() {
    let mut rig = Rig::new();
    let (pose, _) = rig.arm(ControlKind::Position, 1);
    rig.plan(20, &still(pose, 20));
    rig.start();
    for j in 0..20 {
        if j % 5 == 0 {
            rig.send(&ToFirmware::Heartbeat);
        }
        if j == 5 {
            // Three bytes of the next reply never reach the ring: its frame is damaged, the
            // transaction asks again, and the cycle goes on.
            rig.board.bus_drop = 3;
        }
        let before = rig.board.bus_frames.len();
        let out = rig.tick();
        assert!(faults(&out).is_empty(), "tick {j}: {out:?}");
        let t = telemetry(&out).expect("every tick runs the cycle");
        assert_eq!(rig.board.bus_frames.len() - before, if j == 5 { 2 } else { 1 }, "tick {j}: the retry");
        assert_eq!(t.rx_lost_bus, if j >= 5 { 3 } else { 0 }, "tick {j}");
        assert_eq!(t.rx_lost_host, 0, "tick {j}");
        if let Some(o) = done(&out) {
            assert_eq!(o, Outcome::Completed);
            return;
        }
    }
    panic!("the run did not complete");
}
