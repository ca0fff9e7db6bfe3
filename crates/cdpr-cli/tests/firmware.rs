//! The firmware end to end, without hardware: the Cortex-M build in QEMU and the Arduino Mega build in
//! simavr, each with its servo bus on `mock-bus` (the simulated robot) and its host link driven by
//! `cdpr-cli run --firmware`, or by hand with bad messages.

use std::io::{Read as _, Write as _};
use std::time::{Duration, Instant};

use cdpr_e2e::emulator::{self, Board, Emulator};
use cdpr_e2e::{MockBus, json_stdout, run};
use cdpr_link::{Fault, MessageKind, ToFirmware, ToHost};

const BIN: &str = env!("CARGO_BIN_EXE_cdpr-cli");
/// The seed circle's start (s = 0): the mock's platform rests there, so the ramp is short.
const START: &str = "--start=0.225,-0.11";

/// One emulator at a time: each runs in real time against the wall-clock plant, and two of them
/// (plus the builds) would share the CI machine's two cores with the plant.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Runs 5 % of the seed circle through the firmware on `board` at `rate` Hz (`run_args` has
/// `--firmware`, or the run finds the firmware by its hello) and returns the run's JSON summary, the mock's exit report (true pose, instruction counts) and the exit code.
fn circle(
    board: Board,
    rate: &str,
    control: &str,
    mock_args: &[&str],
    run_args: &[&str],
) -> (serde_json::Value, serde_json::Value, i32) {
    let elf = emulator::build(board);
    // As a user would: fit the load sensing first (the simulated robot of `--mock` is the one
    // `mock-bus` serves). On the SM30's nominal figures the estimate is a few newtons off and reads
    // slack now and then (docs/calibration.md), which stops a run under supervision.
    let robot = cdpr_e2e::scratch(&format!("fw-{board:?}")).join("robot.toml");
    let cal = run(
        BIN,
        &["calibrate", "load", "--mock", "--weight", "0.1", "--out", robot.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert_eq!(cal.status.code(), Some(0), "calibrate load: {}", stderr(&cal));
    let mut args = vec![START];
    args.extend_from_slice(mock_args);
    let mock = MockBus::spawn(BIN, &args);
    let emu = Emulator::start(board, &elf, &mock.path);
    // Let the simulated platform settle on its cables first (mock-bus starts it at rest but not in
    // equilibrium); a run begun at once reads the settling as slack now and then (docs/firmware.md).
    std::thread::sleep(Duration::from_millis(1500));
    let mut args = vec![
        "run",
        "circle",
        "--robot",
        robot.to_str().unwrap(),
        "--port",
        &emu.host,
        "--laps",
        "0.05",
        "--rate",
        rate,
        "--control",
        control,
        "--json",
        "-q",
    ];
    args.extend_from_slice(run_args);
    let out = run(BIN, &args, Duration::from_secs(120));
    let emulated = emu.stop();
    let stats = mock.stop();
    let code = out.status.code().unwrap_or(-1);
    // Completed (0) or stopped under supervision (5): both are the loop working. A refusal (3), a
    // lost bus (4) or a crash is not.
    assert!(code == 0 || code == 5, "exit {code}, stderr:\n{}\nemulator: {emulated}", stderr(&out));
    (json_stdout(&out), stats, code)
}

/// What every run through the firmware shows, whether it completed or stopped under supervision.
fn assert_the_loop_ran(f: &serde_json::Value, code: i32, mock: &serde_json::Value, rate: f64) {
    eprintln!("{}", serde_json::to_string_pretty(f).unwrap());
    // The host follows the firmware's telemetry (every cycle, at most 50 Hz) for at least 0.4 s of
    // running (a supervised stop may come that early, see below).
    let expected = (0.4 * rate.min(50.0)) as u64;
    assert!(f["telemetry"].as_u64().unwrap() >= expected, "{f}");
    // The emulator runs on the host's clock: the loop keeps its period on average within 25 % (an
    // idle machine gives 0.5 %; a loaded one delays ticks, which the firmware counts as overruns
    // rather than drifting: measured 84 Hz of 100 with a compile running beside it).
    let achieved = f["achieved_rate_hz"].as_f64().unwrap();
    assert!((achieved - rate).abs() < 0.25 * rate, "achieved {achieved} Hz of {rate}");
    // The cycle's compute fits its period at the 99th percentile.
    let p99 = f["compute_us"]["p99"].as_f64().unwrap();
    assert!(p99 < 1e6 / rate, "compute p99 {p99} us");
    // Goals for all four servos every cycle of those 0.4 s (or more) reached the bus.
    let cycles = (0.4 * rate) as u64;
    assert!(mock["goal_position_writes"].as_u64().unwrap() >= 4 * cycles, "{mock}");
    if code == 0 {
        assert_eq!(f["outcome"], "completed");
        // The firmware's own estimate (FK of the encoders) tracks the set pose as the host's loop does
        // on this plant (1.6 mm at 200 Hz, docs/paper-reproduction.md); 5 mm leaves room for the
        // anchors' 2 mm error that the estimate cannot see and for emulator timing, plus one period
        // of the plan's motion (about 0.04 m/s on this 5 % of the circle: 2 mm at 20 Hz; measured
        // 2.7-5.5 mm at 20 Hz).
        let tracking = f["max_tracking_error_m"].as_f64().unwrap();
        let bound = 5e-3 + 0.04 / rate;
        assert!(tracking < bound, "tracking {:.2} mm (bound {:.2} mm)", tracking * 1e3, bound * 1e3);
        // The simulated platform (its true pose, which only the mock knows) ends at the circle's 5 %.
        let end = circle_end();
        let p = &mock["true_pose"];
        let d = ((p[0].as_f64().unwrap() - end[0]).powi(2) + (p[1].as_f64().unwrap() - end[1]).powi(2)).sqrt();
        assert!(d < 5e-3, "the platform ends {:.2} mm from the plan's end", d * 1e3);
    } else {
        // Stopped by the firmware's supervisor: a reason, and a controlled stop (the run reports Done).
        // In emulation this happens (docs/firmware.md: a late cycle upsets the tension estimate,
        // which reads slack or over-tension); supervision doing its job is what is asserted then.
        assert_eq!(f["outcome"], "safety_stop");
        assert!(f["message"].as_str().is_some_and(|m| !m.is_empty()), "{f}");
    }
}

/// Where the seed circle's 5 % ends: s = 0.05 * 2 pi about (-0.125, -0.110), R = 0.35 m.
fn circle_end() -> [f64; 2] {
    let s = 0.05 * std::f64::consts::TAU;
    [-0.125 + 0.35 * s.cos(), -0.110 + 0.35 * s.sin()]
}

#[test]
fn cortex_m_in_qemu_runs_the_circle_at_100_hz() {
    let _turn = serial();
    // 100 Hz, not the 1 kHz a real Cortex-M4F allows: QEMU's UART hands the 84 reply bytes over at its
    // main loop's pace, 2-7 ms a transaction (docs/firmware.md); the cycle itself takes ~0.1 ms. No
    // wire pacing on the mock, which would add the 1.32 ms the bytes need at 1 Mbit/s.
    // Without --firmware: no servo answers on the host link, so the run asks for firmware with a
    // hello and runs through it (the JSON's `firmware` section says it did).
    let (j, mock, code) = circle(Board::Mps2, "100", "hybrid", &["--no-wire"], &[]);
    let f = &j["firmware"];
    assert!(f["board"].as_str().unwrap().contains("mps2"), "{f}");
    assert_the_loop_ran(f, code, &mock, 100.0);
}

#[test]
fn arduino_mega_in_simavr_runs_the_hybrid_loop_at_20_hz() {
    let _turn = serial();
    // The paper's controller on the paper's board: the hybrid force-position loop at 20 Hz. One hybrid
    // cycle takes 17.6 ms p50 (20.9 ms max) on the ATmega2560, and the force loop's gain per cycle is
    // held at 0.4 (`control::FORCE_STEP_GAIN`; with the full 20 /s, 1.0 per cycle at 20 Hz, the
    // tension estimates swung until supervision stopped about half the runs). Measured since: 7 of 8
    // runs completed, the estimate within 3 mm of the plan; one stopped at 0.8 s on a slack estimate
    // of cable 3 (0.18 N for 100 ms). 40 Hz runs too (firmware/scripts/simavr-run.sh 40 5: 8 of 10
    // completed, no tick missed), with a thinner margin than a CI machine should be held to; 50 Hz is
    // out of reach: a cycle (17.9 ms p50) plus the bus transaction (3.3 ms) and the telemetry's
    // encoding (1.28 ms) exceed 20 ms (docs/firmware.md). A cable whose fitted load estimate dips to
    // the slack threshold near the circle's end can still stop a run under supervision, which is the
    // loop working too. The mock paces its bytes at 1 Mbit/s and the harness paces them into the UART
    // again, so this bus is slower than a real one (the margin is kept on purpose; docs/firmware.md).
    let (j, mock, code) = circle(Board::Mega, "20", "hybrid", &[], &["--firmware"]);
    let f = &j["firmware"];
    assert!(f["board"].as_str().unwrap().contains("mega"), "{f}");
    assert_the_loop_ran(f, code, &mock, 20.0);
    // simavr runs the 16 MHz ATmega2560 cycle-exactly against the wall clock: the period is exact.
    let achieved = f["achieved_rate_hz"].as_f64().unwrap();
    assert!((achieved - 20.0).abs() < 0.2, "achieved {achieved} Hz");
    assert_eq!(f["overruns"], 0, "{f}");
    // The tick's parts, each timed by the firmware. The transaction cannot beat its bytes on the
    // wire: SYNC_WRITE (36 B) and SYNC_READ (12 B) out, four 21-byte replies in, 10 µs a byte at
    // 1 Mbit/s = 1.32 ms (measured 3.3-3.7 ms p50: the mock's and the harness's pacing, and the ptys).
    // Compute, bus and telemetry fit a 40 Hz period at the median (17.6 + 3.7 + 1.28 = 22.6 ms at the
    // most measured, of 25; the rest of a tick, the plan chunks and the stack scan, is under 1 ms).
    let part = |k: &str| f[k]["p50"].as_f64().unwrap();
    assert!(part("bus_us") >= 1_320.0, "a transaction in {} us", part("bus_us"));
    assert!(part("host_us") > 0.0, "{f}");
    // In a run that follows the circle; one whose estimates swing before a supervised stop takes two
    // forward-kinematics evaluations a cycle (20.6-20.9 ms p50, below), so its tick is 25-26 ms (measured
    // 26.2 ms in a run stopped at 0.65 s): the 40 Hz claim is for runs that complete.
    let tick = part("compute_us") + part("bus_us") + part("host_us");
    if code == 0 {
        assert!(tick < 25_000.0, "the tick's parts take {tick} us, more than a 40 Hz period");
    }
    // The budget for one hybrid cycle is 20 ms: measured 17.6 ms p50 in a run that follows the
    // circle (one forward-kinematics evaluation a cycle), 20.9 ms at the slowest (two). A run whose
    // tension estimates swing before a supervised stop takes two in most cycles (20.6 ms p50), so the
    // median is held to the budget in completed runs and the slowest cycle to the period everywhere.
    let p50 = f["compute_us"]["p50"].as_f64().unwrap();
    if code == 0 {
        assert!(p50 <= 20_000.0, "the cycle takes {p50} us at the median");
    }
    let compute = f["compute_us"]["max"].as_f64().unwrap();
    assert!(compute < 30_000.0, "the cycle takes {compute} us at its slowest");
    // RAM never touched at the worst point (stack painting): 1 263 of 8 192 bytes at 64dbbbd, 1 035
    // since the cycle's configuration carries the platform model (mass, inertia matrix, centre of
    // mass, gravity: 56 bytes more in each of its copies); the target is 1 KB.
    let free = f["min_stack_free"].as_u64().unwrap();
    assert!(free >= 1024, "only {free} bytes of stack never touched");
}

/// A hand-driven host link over the emulator's pty.
struct Host {
    port: Box<dyn serialport::SerialPort>,
    decoder: cdpr_link::Decoder<ToHost, 512>,
}

impl Host {
    fn open(path: &str) -> Host {
        let port = serialport::new(path, 500_000).timeout(Duration::from_millis(10)).open().expect("opening the pty");
        Host { port, decoder: cdpr_link::Decoder::new() }
    }
    fn raw(&mut self, bytes: &[u8]) {
        self.port.write_all(bytes).unwrap();
    }
    fn send(&mut self, msg: &ToFirmware) {
        let mut buf = [0u8; cdpr_link::MAX_FRAME];
        let frame = cdpr_link::encode(msg, &mut buf).unwrap().to_vec();
        self.raw(&frame);
    }
    /// The next message within `wait`.
    fn recv(&mut self, wait: Duration) -> Option<ToHost> {
        let until = Instant::now() + wait;
        while Instant::now() < until {
            let mut b = [0u8; 1];
            if let Ok(1) = self.port.read(&mut b)
                && let Some(Ok(m)) = self.decoder.push(b[0])
            {
                return Some(m);
            }
        }
        None
    }
    /// Hello until the firmware answers (QEMU drops output until it sees the pty's reader).
    fn hello(&mut self) -> cdpr_link::HelloReply {
        let until = Instant::now() + Duration::from_secs(8);
        while Instant::now() < until {
            self.send(&ToFirmware::Hello { version: cdpr_link::PROTOCOL_VERSION });
            if let Some(ToHost::HelloReply(r)) = self.recv(Duration::from_millis(300)) {
                return r;
            }
        }
        panic!("no hello reply");
    }
    fn expect_fault(&mut self, what: &str) -> Fault {
        match self.recv(Duration::from_secs(3)) {
            Some(ToHost::Fault(f)) => f,
            other => panic!("{what}: expected a fault, got {other:?}"),
        }
    }
}

fn bad_messages_get_faults_and_nothing_moves(board: Board) {
    let elf = emulator::build(board);
    let mock = MockBus::spawn(BIN, &[START]);
    let emu = Emulator::start(board, &elf, &mock.path);
    let mut h = Host::open(&emu.host);
    // A wrong version is refused, and the session stays at the greeting.
    std::thread::sleep(Duration::from_millis(1200));
    h.send(&ToFirmware::Hello { version: cdpr_link::PROTOCOL_VERSION + 1 });
    let mut f = None;
    for _ in 0..20 {
        match h.recv(Duration::from_millis(400)) {
            Some(ToHost::Fault(x)) => {
                f = Some(x);
                break;
            }
            _ => h.send(&ToFirmware::Hello { version: cdpr_link::PROTOCOL_VERSION + 1 }),
        }
    }
    assert!(matches!(f, Some(Fault::Version { .. })), "{f:?}");
    let hello = h.hello();
    assert_eq!(hello.version, cdpr_link::PROTOCOL_VERSION);
    // A frame with a flipped bit fails its CRC.
    let mut buf = [0u8; cdpr_link::MAX_FRAME];
    let mut frame = cdpr_link::encode(&ToFirmware::Commit, &mut buf).unwrap().to_vec();
    frame[1] ^= 0x04;
    h.raw(&frame);
    assert!(matches!(h.expect_fault("flipped bit"), Fault::Frame(_)));
    // A truncated frame (its delimiter arriving early) is refused too.
    let frame = cdpr_link::encode(&ToFirmware::PlanHeader { period: 0.02, len: 100 }, &mut buf).unwrap().to_vec();
    h.raw(&frame[..frame.len() / 2]);
    h.raw(&[0]);
    assert!(matches!(h.expect_fault("truncated"), Fault::Frame(_)));
    // Start before anything is uploaded is out of order.
    h.send(&ToFirmware::Start);
    assert!(matches!(h.expect_fault("start first"), Fault::OutOfOrder { message: MessageKind::Start, .. }));
    // A robot that does not validate: cable 2's f_min above its f_max.
    let robot = cdpr_core::seed::robot();
    let sensor = cdpr_core::sensing::TensionSensor::nominal(&robot);
    let config = cdpr_core::cycle::CycleConfig::new(cdpr_core::control::ControlKind::Hybrid, 0.02);
    let runner = cdpr_core::session::SessionConfig::default();
    let mut msgs = cdpr_link::host::upload(&robot, &sensor, &config, &runner, [1, 2, 3, 4], 0.5, 1);
    if let ToFirmware::Cable { cable, .. } = &mut msgs[1] {
        cable.f_min = cable.f_max + 1.0;
    }
    for m in &msgs {
        h.send(m);
        match h.recv(Duration::from_secs(3)) {
            Some(ToHost::Ack { .. }) => {}
            other => panic!("upload of {:?}: {other:?}", m.kind()),
        }
    }
    h.send(&ToFirmware::Commit);
    match h.expect_fault("bad robot") {
        Fault::Invalid { cable: Some(1), .. } => {}
        other => panic!("bad robot: {other:?}"),
    }
    drop(h);
    emu.stop();
    let stats = mock.stop();
    // Nothing was commanded: no goal and no torque reached the servos.
    assert_eq!(stats["goal_position_writes"], 0, "{stats}");
}

#[test]
fn cortex_m_refuses_bad_host_messages() {
    let _turn = serial();
    bad_messages_get_faults_and_nothing_moves(Board::Mps2);
}

#[test]
fn arduino_mega_refuses_bad_host_messages() {
    let _turn = serial();
    bad_messages_get_faults_and_nothing_moves(Board::Mega);
}
