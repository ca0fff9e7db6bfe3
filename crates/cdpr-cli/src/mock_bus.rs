//! `mock-bus`: the simulated robot (servos 1-M on the plant of `--mock`, for any supported robot file) served on a pseudo-terminal.
//! The pty path is the first line of stdout; the server runs until SIGINT or SIGTERM, then prints its
//! instruction counts as one JSON line on stdout (e.g. `goal_position_writes`) and exits 0.

use std::path::PathBuf;

use anyhow::Context as _;
use cdpr_core::{MotionPattern, Robot, with_any_robot};
use cdpr_servo::fault::Fault;
use cdpr_servo::{PtyOptions, PtyServer, ServoId, StatusFlags};
use clap::Args;
use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

use crate::live::Live;
use cdpr_sim::virtual_robot::{self as mock, Probe};

use crate::args::{parse, robot as robot_arg, sim::SimArgs};
use crate::mcap_log;

/// `mock-bus` options.
#[derive(Args, Debug)]
pub struct MockBusArgs {
    /// Robot: `seed` (default), `seed-literal`, or a TOML description file of any supported type
    /// (servos 1-M for its M cables). For the seed's type the simulated plant is the built-in robot
    /// (`seed-literal` for the literal wiring, else `seed`) with its seeded errors, so a calibrated
    /// file describes the same machine; any other type simulates the file's own robot.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<String>,
    /// Baud rate of the virtual servos (and of the wire emulation), bit/s.
    #[arg(long, default_value_t = 1_000_000)]
    pub baud: u32,
    /// Also make a symlink to the pty at this path (removed on exit).
    #[arg(long, value_name = "PATH")]
    pub link: Option<PathBuf>,
    /// Where the simulated platform rests at the start, in the robot pattern's coordinates, m and rad
    /// (the seed's X,Y[,PHI]; default: the frame's centre).
    #[arg(long, value_name = "X,Y[,...]", value_parser = parse::coordinates, allow_hyphen_values = true)]
    pub start: Option<parse::Coordinates>,
    /// Mass of the simulated platform's model, kg, for a file without `[platform]` (the plant then
    /// weighs 15 % more, as with `--mock`).
    #[arg(long, default_value_t = cdpr_core::seed::PLATFORM_MASS)]
    pub mass: f64,
    /// Answer at once instead of pacing replies at the baud rate and return delay.
    #[arg(long)]
    pub no_wire: bool,
    /// Fault injection (tests, demos): servo ID and alarm, e.g. `2:overload` (also `overheat`,
    /// `voltage`, `overcurrent`, `angle`), raised `--alarm-after` seconds after start and kept.
    #[arg(long, value_name = "ID:ALARM", value_parser = parse_alarm)]
    pub alarm: Option<(ServoId, StatusFlags)>,
    /// When the `--alarm` is raised, s after start.
    #[arg(long, default_value_t = 0.0, requires = "alarm")]
    pub alarm_after: f64,
    /// Fault injection: this servo ID silently ignores goal-position writes (SYNC_WRITE and WRITE),
    /// as a lost SYNC_WRITE would look, from `--ignore-goals-after` seconds after start.
    #[arg(long, value_name = "ID", value_parser = parse_id)]
    pub ignore_goals: Option<ServoId>,
    /// When `--ignore-goals` begins, s after start.
    #[arg(long, default_value_t = 0.0, requires = "ignore_goals")]
    pub ignore_goals_after: f64,
    /// Largest random disturbance force of the simulated plant, N (drawn every millisecond).
    #[arg(long, default_value_t = 2.0)]
    pub disturbance: f64,
    /// The simulated plant.
    #[command(flatten)]
    pub sim: SimArgs,
    /// Serve the plant's truth live over the Foxglove WebSocket protocol on HOST:PORT (default
    /// 127.0.0.1:8765): `/cdpr/pose/true`, the true tensions on `/cdpr/cables/tension` and the robot
    /// on `/cdpr/scene`, at 50 Hz (the channels of the run log; the controller's side is `run`'s).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::live::DEFAULT_ADDR)]
    pub live: Option<String>,
}

fn parse_id(s: &str) -> Result<ServoId, String> {
    s.trim().parse::<u8>().ok().and_then(ServoId::unicast).ok_or_else(|| format!("bad servo ID `{s}`"))
}

fn parse_alarm(s: &str) -> Result<(ServoId, StatusFlags), String> {
    let (id, kind) = s.split_once(':').ok_or_else(|| format!("expected ID:ALARM, found `{s}`"))?;
    let id = id.trim().parse::<u8>().ok().and_then(ServoId::unicast).ok_or_else(|| format!("bad servo ID `{id}`"))?;
    let flags = match kind.trim() {
        "overload" => StatusFlags::OVERLOAD,
        "overheat" => StatusFlags::OVERHEAT,
        "voltage" => StatusFlags::VOLTAGE,
        "overcurrent" => StatusFlags::OVERCURRENT,
        "angle" => StatusFlags::ANGLE,
        other => return Err(format!("unknown alarm `{other}` (overload, overheat, voltage, overcurrent, angle)")),
    };
    Ok((id, flags))
}

/// Runs `mock-bus`.
pub fn run(a: &MockBusArgs) -> anyhow::Result<u8> {
    if !(a.disturbance >= 0.0 && a.disturbance.is_finite()) {
        return Err(crate::exit::coded(crate::exit::USAGE, "--disturbance must be finite and >= 0"));
    }
    let loaded = robot_arg::load_any(a.robot.as_deref())?;
    with_any_robot!(&loaded.plant_base(), r => serve(a, &loaded, r))
}

/// Serves the plant of `robot` (`AnyLoaded::plant_base`) until a signal.
fn serve<P: MotionPattern<N>, const N: usize, const M: usize>(
    a: &MockBusArgs,
    loaded: &robot_arg::AnyLoaded,
    robot: &Robot<P, N, M>,
) -> anyhow::Result<u8> {
    let plant = loaded.plant_config::<P, N>(a.sim.plant(a.disturbance), a.mass)?;
    let start = loaded.pose_from::<P, N>("--start", a.start.as_ref().map(|s| s.0.as_slice()), robot.centre_pose())?;
    let m = mock::mock_bus(robot, &start, a.baud, plant)?;
    let mut signals = Signals::new([SIGINT, SIGTERM]).context("installing signal handlers")?;
    let opts = PtyOptions { link: a.link.clone(), emulate_wire: !a.no_wire, baud: Some(a.baud) };
    let server = PtyServer::start(m.bus, opts).context("starting the pty server")?;
    let shown = server.link().unwrap_or(server.path()).display().to_string();
    outln!("{shown}");
    eprintln!(
        "cdpr-cli mock-bus: servos 1-{M} of {} at {} bit/s on {} ({}); Ctrl-C or SIGTERM stops",
        loaded.name,
        a.baud,
        server.path().display(),
        if a.no_wire { "no wire emulation" } else { "wire-time emulation" }
    );
    let mut live = match &a.live {
        Some(addr) => {
            let l = Live::start(addr, &crate::channels::CHANNELS)?;
            eprintln!("cdpr-cli mock-bus: live view on ws://{} (the plant's truth)", l.addr);
            Some(TruthView::new(l, mcap_log::Geometry::of(robot)))
        }
        None => None,
    };
    let started = std::time::Instant::now();
    let mut armed = a.alarm;
    let mut ignore = a.ignore_goals;
    let sig = loop {
        if let Some(sig) = signals.pending().next() {
            break Some(sig);
        }
        if let Some((id, flags)) = armed {
            if started.elapsed().as_secs_f64() >= a.alarm_after {
                server.with_bus(|b| b.inject(id, Fault::ErrorBits(flags), None));
                eprintln!("cdpr-cli mock-bus: servo {id} now reports {flags}");
                armed = None;
            }
        }
        if let Some(id) = ignore {
            if started.elapsed().as_secs_f64() >= a.ignore_goals_after {
                server.with_bus(|b| b.inject(id, Fault::IgnoreGoalWrites, None));
                eprintln!("cdpr-cli mock-bus: servo {id} now ignores goal writes");
                ignore = None;
            }
        }
        if let Some(v) = live.as_mut() {
            v.publish(&*m.probe);
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let s = server.stats();
    server.stop().context("stopping the pty server")?;
    // The plant's truth at the end, for tests that judge a run by where the platform really is.
    let true_pose = m.probe.true_pose();
    let j = serde_json::json!({
        "signal": sig, "goal_position_writes": s.goal_position_writes, "sync_write": s.sync_write, "sync_read": s.sync_read,
        "true_pose": true_pose, "ping": s.ping, "read": s.read, "write": s.write, "decode_errors": s.decode_errors, "bytes_in": s.bytes_in, "replies": s.replies,
    });
    outln!("{j}");
    Ok(crate::exit::OK)
}

/// The plant's truth for the live view: the true pose, the true tensions and the robot in the scene.
struct TruthView {
    live: Live,
    geometry: mcap_log::Geometry,
    samples: u64,
}

impl TruthView {
    fn new(live: Live, geometry: mcap_log::Geometry) -> TruthView {
        TruthView { live, geometry, samples: 0 }
    }

    /// One sample of the plant, every 20 ms of the server's loop (never blocks on a viewer).
    fn publish(&mut self, probe: &dyn Probe) {
        let (Some(p), Some(f)) = (probe.true_pose(), probe.tensions()) else { return };
        let ns = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
        let g = &self.geometry;
        let tension = serde_json::json!({ "timestamp": { "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 },
            "cycle": self.samples, "desired": null, "estimated": null, "true": f, "f_min": g.f_min, "f_max": g.f_max });
        let mut messages = vec![
            (crate::channels::POSE_TRUE, mcap_log::pose_message(ns, g, &p)),
            (crate::channels::TENSIONS, tension),
            (crate::channels::SCENE, mcap_log::robot_scene(ns, g, &p, &f, None)),
        ];
        // The frame once a second, for viewers that join at any time.
        if self.samples % 50 == 0 {
            messages.push((crate::channels::SCENE, mcap_log::frame_scene(ns, &g.anchors, &[])));
        }
        self.samples += 1;
        for (channel, v) in messages {
            if let Ok(data) = serde_json::to_vec(&v) {
                self.live.publish(channel, ns, &data);
            }
        }
    }
}
