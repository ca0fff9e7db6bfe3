//! `mock-bus`: the simulated robot (servos 1-4 on the plant of `--mock`) served on a pseudo-terminal.
//! The pty path is the first line of stdout; the server runs until SIGINT or SIGTERM, then prints its
//! instruction counts as one JSON line on stdout (e.g. `goal_position_writes`) and exits 0.

use std::path::PathBuf;

use anyhow::Context as _;
use cdpr_core::nalgebra::SVector;
use cdpr_servo::fault::Fault;
use cdpr_servo::{PtyOptions, PtyServer, ServoId, StatusFlags};
use clap::Args;
use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

use crate::{mock, robot_arg, traj};

/// `mock-bus` options.
#[derive(Args, Debug)]
pub struct MockBusArgs {
    /// Robot: `seed` (default), `seed-literal`, or a TOML description file. The simulated plant is
    /// the built-in robot (`seed-literal` for the literal wiring, else `seed`) with its seeded errors;
    /// a file only places the start.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<String>,
    /// Baud rate of the virtual servos (and of the wire emulation), bit/s.
    #[arg(long, default_value_t = 1_000_000)]
    pub baud: u32,
    /// Also make a symlink to the pty at this path (removed on exit).
    #[arg(long, value_name = "PATH")]
    pub link: Option<PathBuf>,
    /// Where the simulated platform rests at the start, X,Y[,PHI] in m and rad (default: frame centre).
    #[arg(long, value_name = "X,Y[,PHI]", value_parser = traj::parse_pose, allow_hyphen_values = true)]
    pub start: Option<SVector<f64, 3>>,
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
    pub sim: mock::SimArgs,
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
    let loaded = robot_arg::load(a.robot.as_deref())?;
    let start = a.start.unwrap_or_else(|| loaded.robot.centre_pose());
    if !(a.disturbance >= 0.0 && a.disturbance.is_finite()) {
        return Err(crate::exit::coded(crate::exit::USAGE, "--disturbance must be finite and >= 0"));
    }
    let m = mock::mock_bus(&loaded.plant_base(), &start, a.baud, a.sim.plant(a.disturbance))?;
    let mut signals = Signals::new([SIGINT, SIGTERM]).context("installing signal handlers")?;
    let opts = PtyOptions { link: a.link.clone(), emulate_wire: !a.no_wire, baud: Some(a.baud) };
    let server = PtyServer::start(m.bus, opts).context("starting the pty server")?;
    let shown = server.link().unwrap_or(server.path()).display().to_string();
    outln!("{shown}");
    eprintln!(
        "cdpr-cli mock-bus: servos 1-4 of {} at {} bit/s on {} ({}); Ctrl-C or SIGTERM stops",
        loaded.name,
        a.baud,
        server.path().display(),
        if a.no_wire { "no wire emulation" } else { "wire-time emulation" }
    );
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
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let s = server.stats();
    server.stop().context("stopping the pty server")?;
    // The plant's truth at the end, for tests that judge a run by where the platform really is.
    let true_pose = m.probe.true_pose().map(|p| [p[0], p[1], p[2]]);
    let j = serde_json::json!({
        "signal": sig, "goal_position_writes": s.goal_position_writes, "sync_write": s.sync_write, "sync_read": s.sync_read,
        "true_pose": true_pose, "ping": s.ping, "read": s.read, "write": s.write, "decode_errors": s.decode_errors, "bytes_in": s.bytes_in, "replies": s.replies,
    });
    outln!("{j}");
    Ok(crate::exit::OK)
}
