//! The firmware's state machine: the host's messages move it from greeting through upload to armed and
//! running; each tick of a run is one `cdpr_core` cycle and one bus transaction. Board-agnostic.

use core::mem::{ManuallyDrop, MaybeUninit};

use cdpr_core_f32::PlanarRobot;
use cdpr_core_f32::cycle::{Cycle, CycleConfig, Reading};
use cdpr_core_f32::nalgebra::SVector;
use cdpr_core_f32::sensing::{LoadCalibration, TensionSensor};
use cdpr_core_f32::session::{self, Interrupt, LocateError, Plan as _, Session, SessionConfig};
use cdpr_core_f32::{Cable, Robot};
use cdpr_link as link;
use cdpr_link::{Fault, MessageKind, Name, Stage, ToFirmware, ToHost};
use cdpr_servo::ServoId;
use cdpr_servo::instruction::encode_sync_write;
use cdpr_servo::register::{GOAL_POSITION, TORQUE_ENABLE};

use crate::board::Board;
use crate::bus::{BusFault, SERVOS, ServoBus};
use crate::plan::{CAPACITY, Refused, StreamPlan};

/// What was uploaded so far.
#[derive(Clone, Copy)]
struct Upload {
    cables: [Option<Cable>; SERVOS],
    sensors: [Option<LoadCalibration>; SERVOS],
    cycle: Option<CycleConfig>,
    run: Option<link::RunSettings>,
}

/// Which of the two the model's bytes hold.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Holds {
    Nothing,
    Upload,
    Armed,
}

/// The same bytes hold an upload in progress or, once committed, the robot: the Mega's 8 KB cannot
/// hold both, nor the temporaries of moving a kilobyte-sized value through an enum, so the committed
/// robot is written in place, field by field.
union Mem {
    upload: Upload,
    armed: ManuallyDrop<Armed>,
}

/// The robot: being uploaded, or validated.
struct Model {
    holds: Holds,
    mem: MaybeUninit<Mem>,
}

impl Model {
    fn new() -> Model {
        // Only `holds` matters until an upload begins; the bytes are written field by field then.
        Model { holds: Holds::Nothing, mem: MaybeUninit::uninit() }
    }

    fn upload(&mut self) -> Option<&mut Upload> {
        // SAFETY: `holds` says which field was written last.
        (self.holds == Holds::Upload).then(|| unsafe { &mut (*self.mem.as_mut_ptr()).upload })
    }

    fn armed(&mut self) -> Option<&mut Armed> {
        // SAFETY: `holds` says which field was written last.
        (self.holds == Holds::Armed).then(|| unsafe { &mut *(*self.mem.as_mut_ptr()).armed })
    }

    /// Starts an empty upload (written field by field, no kilobyte temporary).
    fn begin_upload(&mut self) {
        self.holds = Holds::Nothing;
        // SAFETY: every field of `Upload` is plain data; writing through the raw pointer does not read
        // or drop what the bytes held.
        unsafe {
            let u = &raw mut (*self.mem.as_mut_ptr()).upload;
            (&raw mut (*u).cables).write([None; SERVOS]);
            (&raw mut (*u).sensors).write([None; SERVOS]);
            (&raw mut (*u).cycle).write(None);
            (&raw mut (*u).run).write(None);
        }
        self.holds = Holds::Upload;
    }

    /// Validates the upload with the core's own checks and writes the armed robot over it.
    #[inline(never)]
    #[optimize(size)]
    fn commit(&mut self) -> Result<(), Fault> {
        let Some(u) = self.upload() else {
            return Err(Fault::Missing { part: MessageKind::Cable, index: Some(0) });
        };
        // Borrowed, not moved out of its `Result`: each move would be another 800 bytes of stack.
        let checked = validate(u);
        let parts = match &checked {
            Ok(p) => p,
            Err(f) => return Err(*f),
        };
        // SAFETY: `parts` holds everything taken from the upload, so its bytes are free from here. The
        // robot is written over them only if the core accepts it (a refused upload stays as it was, to
        // be corrected and committed again), then the other fields, before `holds` says the bytes are
        // an armed robot.
        unsafe {
            let a: *mut Armed = &raw mut (*self.mem.as_mut_ptr()).armed as *mut Armed;
            make_robot(&parts.cables, &raw mut (*a).robot)?;
            (&raw mut (*a).config).write(parts.config);
            (&raw mut (*a).sensor).write(parts.sensor);
            (&raw mut (*a).runner).write(parts.runner);
            (&raw mut (*a).bus).write(ServoBus::new(parts.ids));
            (&raw mut (*a).watchdog_us).write(parts.watchdog_us);
            (&raw mut (*a).telemetry_every).write(parts.telemetry_every);
        }
        self.holds = Holds::Armed;
        Ok(())
    }
}

/// A validated robot, ready to run plans.
struct Armed {
    robot: PlanarRobot<SERVOS>,
    config: CycleConfig,
    sensor: TensionSensor<SERVOS>,
    runner: SessionConfig,
    bus: ServoBus,
    watchdog_us: u32,
    telemetry_every: u16,
}

/// A run in progress.
struct Running {
    runner: Session<3, SERVOS>,
    readings: [Reading; SERVOS],
    cycles: u32,
    elapsed_us: u64,
    last_tick_us: u32,
    worst_compute_us: u32,
    overruns: u32,
    period_us: u32,
    /// Time the last telemetry frame took to encode and write, µs (reported with the next).
    host_us: u32,
    watchdog_fired: bool,
    underrun_reported: bool,
    /// The host's and the bus's lost-byte counts at `Start` (telemetry reports what a run added).
    lost_at_start: (u32, u32),
}

/// The firmware application.
pub struct App {
    stage: Stage,
    model: Model,
    plan: Option<StreamPlan>,
    run: Option<Running>,
    decoder: link::FirmwareDecoder,
    last_frame_us: u32,
    /// Bytes the host link's receiver lost or got damaged since boot (wraps).
    host_lost: u32,
    board_name: &'static str,
    /// A `Commit` or `Start` to act on from the main loop.
    pending: Option<MessageKind>,
}

impl App {
    /// A fresh application on a board called `board_name` (reported in the hello).
    pub fn new(board_name: &'static str) -> Self {
        App {
            stage: Stage::Greeting,
            model: Model::new(),
            plan: None,
            run: None,
            decoder: link::FirmwareDecoder::new(),
            last_frame_us: 0,
            host_lost: 0,
            board_name,
            pending: None,
        }
    }

    /// Runs forever: host messages between ticks, one cycle per tick while running.
    pub fn run<B: Board>(&mut self, board: &mut B) -> ! {
        loop {
            self.poll(board);
        }
    }

    /// One iteration of the main loop: the host's messages, a pending commit or start, then one cycle
    /// if a tick came while running (the board idles otherwise). [`Self::run`] repeats it; tests call
    /// it a step at a time. Always inlined, so that the firmware's loop is the one it was.
    #[inline(always)]
    pub fn poll<B: Board>(&mut self, board: &mut B) {
        self.poll_host(board);
        if let Some(kind) = self.pending.take() {
            self.act(board, kind);
        }
        match board.poll_tick() {
            Some(missed) if self.run.is_some() => self.tick(board, missed),
            _ => board.idle(),
        }
    }

    /// Commits or starts, as `handle` asked.
    #[inline(never)]
    fn act<B: Board>(&mut self, board: &mut B, kind: MessageKind) {
        match kind {
            MessageKind::Commit => match self.commit(board) {
                Ok((pose, positions)) => {
                    self.stage = Stage::Armed;
                    Self::send(board, &ToHost::Armed { pose, positions });
                }
                Err(f) => Self::fault(board, f),
            },
            MessageKind::Start => match self.start(board) {
                Ok(()) => {
                    self.stage = Stage::Running;
                    Self::ack(board, kind);
                }
                Err(f) => Self::fault(board, f),
            },
            _ => {}
        }
    }

    #[optimize(size)]
    fn send<B: Board>(board: &mut B, msg: &ToHost) {
        let mut buf = [0u8; link::MAX_FRAME];
        // Every message the firmware builds fits a frame (a test of cdpr-link checks the largest).
        if let Ok(frame) = link::encode(msg, &mut buf) {
            board.host_write(frame);
        }
    }

    fn fault<B: Board>(board: &mut B, fault: Fault) {
        Self::send(board, &ToHost::Fault(fault));
    }

    /// Decodes whatever the host sent and handles each message. Out of line, so that the loop that
    /// calls the control cycle does not carry a decoded message in its frame.
    #[inline(never)]
    #[optimize(size)]
    fn poll_host<B: Board>(&mut self, board: &mut B) {
        loop {
            let byte = match board.host_read() {
                Ok(Some(b)) => b,
                Ok(None) => break,
                Err(lost) => {
                    self.host_lost = self.host_lost.wrapping_add(lost.bytes);
                    Self::fault(board, Fault::Lost { bytes: lost.bytes });
                    continue;
                }
            };
            match self.decoder.push(byte) {
                None => {}
                Some(Ok(msg)) => {
                    self.last_frame_us = board.micros();
                    self.handle(board, &msg);
                }
                Some(Err(e)) => Self::fault(board, Fault::Frame(e.kind())),
            }
        }
        if let (Some(run), Some(armed)) = (self.run.as_mut(), self.model.armed()) {
            let silent = board.micros().wrapping_sub(self.last_frame_us);
            if !run.watchdog_fired && silent > armed.watchdog_us {
                run.watchdog_fired = true;
                run.runner.link_lost();
                Self::fault(board, Fault::Watchdog { silent: silent as f32 * 1e-6 });
            }
        }
    }

    fn out_of_order<B: Board>(&self, board: &mut B, message: MessageKind) {
        Self::fault(board, Fault::OutOfOrder { message, stage: self.stage });
    }

    fn ack<B: Board>(board: &mut B, of: MessageKind) {
        Self::send(board, &ToHost::Ack { of });
    }

    // Kept out of line: inlined, each one's temporaries would add to one frame (the Mega has 8 KB).
    #[inline(never)]
    #[optimize(size)]
    fn handle<B: Board>(&mut self, board: &mut B, msg: &ToFirmware) {
        let kind = msg.kind();
        let running = self.stage == Stage::Running;
        match *msg {
            ToFirmware::Heartbeat => {}
            ToFirmware::Hello { version } if !running => {
                if version != link::PROTOCOL_VERSION {
                    return Self::fault(board, Fault::Version { expected: link::PROTOCOL_VERSION, received: version });
                }
                if self.stage == Stage::Greeting {
                    self.stage = Stage::Uploading;
                }
                let reply = link::HelloReply {
                    version: link::PROTOCOL_VERSION,
                    board: Name::truncated(self.board_name),
                    cpu_hz: board.cpu_hz(),
                    plan_capacity: CAPACITY as u16,
                };
                Self::send(board, &ToHost::HelloReply(reply));
            }
            ToFirmware::Cable { .. } | ToFirmware::Sensor { .. } | ToFirmware::Cycle(_) | ToFirmware::Run(_)
                if matches!(self.stage, Stage::Uploading | Stage::Armed) =>
            {
                // A changed robot is uploaded whole and committed again before it runs.
                if self.model.upload().is_none() {
                    self.begin_upload();
                }
                if let Err(f) = self.store(msg) {
                    return Self::fault(board, f);
                }
                self.stage = Stage::Uploading;
                Self::ack(board, kind);
            }
            // Done from the main loop, not from here: the robot's construction and forward kinematics
            // are the deepest calls the firmware makes, and the Mega's stack cannot also hold the
            // decoding frames above them.
            ToFirmware::Commit if self.stage == Stage::Uploading => self.pending = Some(MessageKind::Commit),
            ToFirmware::PlanHeader { period, len } if self.stage == Stage::Armed => {
                if !(period > 0.0 && period.is_finite()) {
                    return Self::fault(board, invalid("plan.period", link::Problem::NotPositive, period));
                }
                if len == 0 || len as u64 > usize::MAX as u64 {
                    return Self::fault(board, invalid("plan.len", link::Problem::OutOfRange, len as f32));
                }
                self.plan = Some(StreamPlan::new(period, len));
                Self::ack(board, kind);
            }
            ToFirmware::Samples { first, ref samples } if matches!(self.stage, Stage::Armed | Stage::Running) => {
                self.take_samples(board, first, samples)
            }
            ToFirmware::Start if self.stage == Stage::Armed => {
                let ready = self.plan.as_ref().is_some_and(|p| p.received() >= 2.min(p.len() as u32));
                if !ready {
                    return Self::fault(board, Fault::Missing { part: MessageKind::Samples, index: None });
                }
                self.pending = Some(MessageKind::Start);
            }
            ToFirmware::Stop if running => {
                if let Some(run) = self.run.as_mut() {
                    run.runner.interrupt(Interrupt::Request);
                }
                Self::ack(board, kind);
            }
            ToFirmware::Release if running => {
                Self::ack(board, kind);
                self.release(board);
            }
            // Armed, the servos hold the last run's goals with torque on: a host that gives up
            // between runs (a second Ctrl-C before Start) still turns them off.
            ToFirmware::Release if self.stage == Stage::Armed => {
                if let Some(armed) = self.model.armed() {
                    torque(board, armed.bus.ids(), false);
                }
                Self::ack(board, kind);
            }
            _ => self.out_of_order(board, kind),
        }
    }

    /// Appends streamed samples to the plan.
    #[inline(never)]
    #[optimize(size)]
    fn take_samples<B: Board>(&mut self, board: &mut B, first: u32, samples: &link::SampleChunk) {
        let Some(plan) = self.plan.as_mut() else { return self.out_of_order(board, MessageKind::Samples) };
        match plan.push(first, samples.as_slice()) {
            Ok(()) => Self::ack(board, MessageKind::Samples),
            Err(Refused::OutOfOrder { expected }) => {
                Self::fault(board, Fault::SampleOrder { expected, received: first })
            }
            Err(Refused::PastEnd | Refused::Full) => {
                Self::fault(board, Fault::PlanOverflow { first, capacity: CAPACITY as u16 })
            }
            Err(Refused::NotFinite) => Self::fault(board, invalid("plan.sample", link::Problem::NotFinite, f32::NAN)),
        }
    }

    /// Forgets the robot and any plan, for a new upload (out of line: the enum's temporary is large).
    #[inline(never)]
    fn begin_upload(&mut self) {
        self.model.begin_upload();
        self.plan = None;
    }

    // Kept out of line: inlined, each one's temporaries would add to one frame (the Mega has 8 KB).
    #[inline(never)]
    fn store(&mut self, msg: &ToFirmware) -> Result<(), Fault> {
        let bad_index = |i: u8| invalid("index", link::Problem::Index, i as f32);
        let Some(upload) = self.model.upload() else { return Ok(()) };
        match *msg {
            ToFirmware::Cable { index, cable } => {
                let slot = upload.cables.get_mut(index as usize).ok_or(bad_index(index))?;
                *slot = Some(cable);
            }
            ToFirmware::Sensor { index, calibration } => {
                let slot = upload.sensors.get_mut(index as usize).ok_or(bad_index(index))?;
                *slot = Some(calibration);
            }
            ToFirmware::Cycle(c) => upload.cycle = Some(c),
            ToFirmware::Run(r) => upload.run = Some(r),
            _ => {}
        }
        Ok(())
    }

    /// Validates the upload with the core's own checks, then reads the servos and locates the platform
    /// (forward kinematics of the encoders from the frame's centre), which the host plans from.
    // Kept out of line: inlined, each one's temporaries would add to one frame (the Mega has 8 KB).
    #[inline(never)]
    #[optimize(size)]
    fn commit<B: Board>(&mut self, board: &mut B) -> Result<([f32; 3], [i32; SERVOS]), Fault> {
        if self.model.upload().is_some() {
            self.model.commit()?;
        }
        let Some(armed) = self.model.armed() else {
            return Err(Fault::Missing { part: MessageKind::Cable, index: Some(0) });
        };
        let (pose, positions) = locate_now(board, armed)?;
        Ok(([pose[0], pose[1], pose[2]], positions))
    }

    /// Locates the platform from the encoders, holds the servos where they are, torque on, and builds
    /// the runner.
    // Kept out of line: inlined, each one's temporaries would add to one frame (the Mega has 8 KB).
    #[inline(never)]
    #[optimize(size)]
    fn start<B: Board>(&mut self, board: &mut B) -> Result<(), Fault> {
        let Some(armed) = self.model.armed() else {
            return Err(Fault::Missing { part: MessageKind::Commit, index: None });
        };
        let (start, steps) = locate_now(board, armed)?;
        hold_here(board, armed, &steps)?;
        let mut readings = armed.bus.transact_patient(board).map_err(bus_fault)?;
        for (r, s) in readings.iter_mut().zip(steps) {
            // The servos hold `s` now, whatever their goal register said before.
            r.goal = s;
        }
        let runner = new_runner(armed, start)?;
        let period_us = (armed.config.period * 1e6) as u32;
        board.set_period_us(period_us);
        let now = board.micros();
        self.last_frame_us = now;
        self.run = Some(Running {
            runner,
            readings,
            cycles: 0,
            elapsed_us: 0,
            last_tick_us: now,
            worst_compute_us: 0,
            overruns: 0,
            period_us: 0,
            host_us: 0,
            watchdog_fired: false,
            underrun_reported: false,
            lost_at_start: (self.host_lost, armed.bus.lost()),
        });
        Ok(())
    }
}

/// What a complete upload gives besides the robot, validated.
struct Parts {
    cables: [Cable; SERVOS],
    config: CycleConfig,
    sensor: TensionSensor<SERVOS>,
    runner: SessionConfig,
    ids: [ServoId; SERVOS],
    watchdog_us: u32,
    telemetry_every: u16,
}

/// The robot of the uploaded cables, checked by the core, written to `out` if it passes.
///
/// # Safety
/// `out` must be valid for writes of a robot.
#[inline(never)]
#[optimize(size)]
unsafe fn make_robot(cables: &[Cable; SERVOS], out: *mut PlanarRobot<SERVOS>) -> Result<(), Fault> {
    let robot = Robot::new(*cables).map_err(|e| Fault::from(&e))?;
    // SAFETY: the caller's promise.
    unsafe { out.write(robot) };
    Ok(())
}

/// Checks that the upload is complete and its configuration valid (the robot is the core's to check).
#[inline(never)]
#[optimize(size)]
fn validate(u: &Upload) -> Result<Parts, Fault> {
    {
        let missing = |part, index| Fault::Missing { part, index };
        let first_gap = |present: [bool; SERVOS]| present.iter().position(|p| !p).unwrap_or(0) as u8;
        let [Some(c0), Some(c1), Some(c2), Some(c3)] = u.cables else {
            return Err(missing(MessageKind::Cable, Some(first_gap(u.cables.map(|c| c.is_some())))));
        };
        let [Some(s0), Some(s1), Some(s2), Some(s3)] = u.sensors else {
            return Err(missing(MessageKind::Sensor, Some(first_gap(u.sensors.map(|c| c.is_some())))));
        };
        // Borrowed: a copy here would be one more CycleConfig (with its platform, ~150 bytes) on the
        // commit's stack, the deepest point of the firmware's.
        let config = u.cycle.as_ref().ok_or(missing(MessageKind::Cycle, None))?;
        let run = u.run.ok_or(missing(MessageKind::Run, None))?;
        config.validate().map_err(|e| Fault::from(&e))?;
        run.session.validate().map_err(|e| Fault::from(&e))?;
        let runner = run.session;
        let mut ids = [ServoId::BROADCAST; SERVOS];
        for i in 0..SERVOS {
            let id = ServoId::unicast(run.servo_ids[i]).filter(|id| !ids[..i].contains(id)).ok_or(Fault::Invalid {
                cable: Some(i as u8),
                field: Name::truncated("servo_ids"),
                problem: link::Problem::ServoId,
                value: run.servo_ids[i] as f32,
            })?;
            ids[i] = id;
        }
        if !(run.watchdog > 0.0 && run.watchdog.is_finite()) {
            return Err(invalid("watchdog", link::Problem::NotPositive, run.watchdog));
        }
        if !(config.period >= 1e-4 && config.period <= 1.0) {
            return Err(invalid("period", link::Problem::OutOfRange, config.period));
        }
        let sensor = TensionSensor { servos: [s0, s1, s2, s3] };
        Ok(Parts {
            cables: [c0, c1, c2, c3],
            config: *config,
            sensor,
            runner,
            ids,
            watchdog_us: (run.watchdog * 1e6) as u32,
            telemetry_every: run.telemetry_every.max(1),
        })
    }
}

/// Reads the servos and locates the platform from their encoders.
#[inline(never)]
#[optimize(size)]
fn locate_now<B: Board>(board: &mut B, armed: &mut Armed) -> Result<(SVector<f32, 3>, [i32; SERVOS]), Fault> {
    let positions = armed.bus.transact_patient(board).map_err(bus_fault)?.map(|r| r.position);
    Ok((locate(&armed.robot, &positions)?, positions))
}

/// Holds the present positions, then torque on: nothing moves until the first cycle's goals.
#[inline(never)]
#[optimize(size)]
fn hold_here<B: Board>(board: &mut B, armed: &Armed, steps: &[i32; SERVOS]) -> Result<(), Fault> {
    {
        let ids = *armed.bus.ids();
        let mut frame = [0u8; 64];
        let mut blocks = [[0u8; 2]; SERVOS];
        for i in 0..SERVOS {
            GOAL_POSITION.encode(steps[i], &mut blocks[i]).map_err(|_| bus_fault(BusFault::Goal(ids[i])))?;
        }
        let n = encode_sync_write(
            &mut frame,
            GOAL_POSITION.address,
            2,
            ids.iter().zip(blocks.iter()).map(|(id, b)| (*id, &b[..])),
        )
        .map_err(|_| bus_fault(BusFault::Goal(ids[0])))?;
        board.bus_send(&frame[..n]);
        torque(board, &ids, true);
        Ok(())
    }
}

/// Torque on or off on every servo, in one SYNC_WRITE.
#[inline(never)]
#[optimize(size)]
fn torque<B: Board>(board: &mut B, ids: &[ServoId; SERVOS], on: bool) {
    let mut frame = [0u8; 32];
    let value = [[u8::from(on)]; SERVOS];
    // Four one-byte entries always fit the 32-byte frame.
    if let Ok(n) = encode_sync_write(
        &mut frame,
        TORQUE_ENABLE.address,
        1,
        ids.iter().zip(value.iter()).map(|(id, b)| (*id, &b[..])),
    ) {
        board.bus_send(&frame[..n]);
    }
}

/// The session of a run starting at the located pose `start`.
#[inline(never)]
#[optimize(size)]
fn new_runner(armed: &Armed, start: SVector<f32, 3>) -> Result<Session<3, SERVOS>, Fault> {
    let cycle = Cycle::new(&armed.robot, armed.config, armed.sensor, start).map_err(|e| Fault::from(&e))?;
    Session::new(cycle, armed.runner).map_err(|e| Fault::from(&e))
}

impl App {
    /// One control cycle: the runner on the last readings, then the bus transaction with its goals.
    // Kept out of line: inlined, each one's temporaries would add to one frame (the Mega has 8 KB).
    #[inline(never)]
    fn tick<B: Board>(&mut self, board: &mut B, missed: u32) {
        let (Some(run), Some(armed), Some(plan)) = (self.run.as_mut(), self.model.armed(), self.plan.as_mut()) else {
            return;
        };
        run.overruns = run.overruns.wrapping_add(missed);
        let now = board.micros();
        let period_us = now.wrapping_sub(run.last_tick_us);
        if run.cycles > 0 {
            run.elapsed_us += period_us as u64;
            run.period_us = period_us;
        }
        run.last_tick_us = now;
        let t = run.elapsed_us as f32 * 1e-6;
        let c0 = board.cycles();
        let positions = run.readings.map(|r| r.position);
        let out = run.runner.step(&armed.robot, t, &*plan, &run.readings);
        let compute_us = (board.cycles().wrapping_sub(c0) as u64 * 1_000_000 / board.cpu_hz().max(1) as u64) as u32;
        run.worst_compute_us = run.worst_compute_us.max(compute_us);
        let k = out.progress as u32;
        plan.advance_floor(k);
        if let Some(session::StopCause::Underrun { needed }) = out.stop_began
            && !run.underrun_reported
        {
            run.underrun_reported = true;
            Self::fault(board, Fault::PlanUnderrun { needed: needed as u32, received: plan.received() });
        }
        let b0 = board.micros();
        let bus = match out.cycle.goals {
            Some(g) => armed.bus.transact(board, Some((&g, &out.cycle.speeds))),
            None => armed.bus.transact(board, None),
        };
        let bus_us = board.micros().wrapping_sub(b0);
        match bus {
            Ok(r) => {
                run.readings = r;
                run.runner.transaction_ok();
            }
            // The session's policy (`session::FAILED_TRANSACTIONS`, the host's too): a late transaction
            // (a servo busy writing EEPROM, a loaded emulator) costs a cycle on the last readings; only
            // a bus that stays silent ends the run.
            Err(e) => {
                let id = match e {
                    BusFault::Silent(id) | BusFault::Garbled(id) | BusFault::Goal(id) => id,
                };
                let cable = armed.bus.ids().iter().position(|i| *i == id).unwrap_or(0);
                // A goal the register cannot hold will not fit the next cycle either.
                let gone = matches!(e, BusFault::Goal(_));
                if run.runner.transaction_failed(cable, gone).is_some() {
                    // Without the bus nothing can be commanded: the servos hold their last goals.
                    Self::fault(board, bus_fault(e));
                    Self::send(board, &ToHost::Done(link::Outcome::BusLost { servo: id.get() }));
                    self.end();
                    return;
                }
            }
        }
        if run.cycles % armed.telemetry_every as u32 == 0 || out.done.is_some() {
            let c = &out.cycle;
            let tel = link::Telemetry {
                time: t,
                consumed: k,
                received: plan.received(),
                phase: out.phase,
                progress: out.progress,
                pose_est: [c.pose_est[0], c.pose_est[1], c.pose_est[2]],
                tensions_est: [c.tensions_est[0], c.tensions_est[1], c.tensions_est[2], c.tensions_est[3]],
                tensions_set: [c.tensions_set[0], c.tensions_set[1], c.tensions_set[2], c.tensions_set[3]],
                goals: c.goals.unwrap_or(positions),
                positions,
                flags: c.flags,
                compute_us,
                worst_compute_us: run.worst_compute_us,
                bus_us,
                host_us: run.host_us,
                period_us: run.period_us,
                overruns: run.overruns,
                stack_free: board.stack_free().unwrap_or(0).min(u16::MAX as u32) as u16,
                tracking_error: c.tracking_error,
                rx_lost_host: since(self.host_lost, run.lost_at_start.0),
                rx_lost_bus: since(armed.bus.lost(), run.lost_at_start.1),
            };
            let h0 = board.micros();
            Self::send(board, &ToHost::Telemetry(tel));
            run.host_us = board.micros().wrapping_sub(h0);
        }
        run.cycles = run.cycles.wrapping_add(1);
        if let Some(o) = out.done {
            let ids = armed.bus.ids().map(|id| id.get());
            Self::send(board, &ToHost::Done(link::Outcome::of(&o, &ids)));
            self.end();
        }
    }

    /// Torque off on every servo at once (the host's second Ctrl-C) and the run ends.
    #[inline(never)]
    #[optimize(size)]
    fn release<B: Board>(&mut self, board: &mut B) {
        if let Some(armed) = self.model.armed() {
            torque(board, armed.bus.ids(), false);
        }
        Self::send(board, &ToHost::Done(link::Outcome::Released));
        self.end();
    }

    fn end(&mut self) {
        self.run = None;
        self.plan = None;
        self.stage = Stage::Armed;
    }
}

/// Where the session's locate (forward kinematics of the encoders) puts the platform.
#[optimize(size)]
fn locate(robot: &PlanarRobot<SERVOS>, steps: &[i32; SERVOS]) -> Result<SVector<f32, 3>, Fault> {
    session::locate(robot, steps).map_err(|e| Fault::Invalid {
        cable: None,
        field: Name::truncated("encoders"),
        problem: link::Problem::OutOfRange,
        value: match e {
            LocateError::Core(cdpr_core_f32::error::CoreError::StepsOutOfRange { steps, .. }) => steps,
            // The encoder lengths fit no pose: the winches were never homed, or a cable is off its drum.
            LocateError::NoFit { residual } => residual,
            LocateError::Core(_) => f32::NAN,
        },
    })
}

/// What a wrapping count gained since `start`, saturated to a byte (the telemetry's field).
fn since(count: u32, start: u32) -> u8 {
    count.wrapping_sub(start).min(u8::MAX as u32) as u8
}

fn invalid(field: &str, problem: link::Problem, value: f32) -> Fault {
    Fault::Invalid { cable: None, field: Name::truncated(field), problem, value }
}

fn bus_fault(e: BusFault) -> Fault {
    match e {
        BusFault::Silent(id) => Fault::Bus { servo: id.get(), error: link::BusFault::Timeout },
        BusFault::Garbled(id) => Fault::Bus { servo: id.get(), error: link::BusFault::Corrupt },
        // A goal outside the register's range never reaches the wire.
        BusFault::Goal(id) => Fault::Invalid {
            cable: None,
            field: Name::truncated("goal"),
            problem: link::Problem::StepRange,
            value: id.get() as f32,
        },
    }
}
