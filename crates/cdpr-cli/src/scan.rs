//! `scan`: pings servo IDs (0-253 by default) and reports model, firmware, voltage, temperature,
//! operating mode, multi-turn set-up, return delay and baud code of each servo that answers.

use std::time::Duration;

use cdpr_servo::register::{self, PHASE_MULTI_TURN, Register};
use cdpr_servo::{BusConfig, ServoId};
use clap::Args;
use serde::Serialize;

use crate::args::bus::BusArgs;
use crate::args::ids::parse_ids;
use crate::args::robot as robot_arg;
use crate::exit;
use cdpr_host::rig::ServoBus;

/// `scan` options.
#[derive(Args, Debug)]
pub struct ScanArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// IDs to ping: a range `A-B` or a list `1,2,3`.
    #[arg(long, default_value = "0-253")]
    pub ids: String,
    /// Extra wait for each reply beyond the wire time, ms (an ID that stays silent is pinged once more).
    #[arg(long, default_value_t = 3)]
    pub timeout_ms: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// One servo that answered.
#[derive(Serialize, Debug)]
pub struct Found {
    id: u8,
    model: i32,
    firmware: String,
    voltage_v: f64,
    temperature_c: i32,
    mode: i32,
    multi_turn: bool,
    return_delay_us: i32,
    /// The baud rate register's code (0 is 1 Mbit/s).
    baud_code: i32,
    /// The baud rate it stands for, bit/s (`None` for a code outside the eight).
    baud: Option<u32>,
    position: i32,
    torque_enabled: bool,
    alarms: String,
}

fn reg(bus: &mut ServoBus, id: ServoId, r: &Register) -> anyhow::Result<i32> {
    Ok(bus.read_register(id, r)?.value)
}

/// Reads what `scan` reports about one servo.
pub fn describe(bus: &mut ServoBus, id: ServoId) -> anyhow::Result<Found> {
    let ping = bus.ping(id)?;
    let min = reg(bus, id, &register::MIN_ANGLE_LIMIT)?;
    let max = reg(bus, id, &register::MAX_ANGLE_LIMIT)?;
    let phase = reg(bus, id, &register::PHASE)?;
    Ok(Found {
        id: id.get(),
        model: reg(bus, id, &register::MODEL)?,
        firmware: format!("{}.{}", reg(bus, id, &register::FIRMWARE_MAJOR)?, reg(bus, id, &register::FIRMWARE_MINOR)?),
        voltage_v: f64::from(reg(bus, id, &register::PRESENT_VOLTAGE)?) / 10.0,
        temperature_c: reg(bus, id, &register::PRESENT_TEMPERATURE)?,
        mode: reg(bus, id, &register::OPERATING_MODE)?,
        multi_turn: min == 0 && max == 0 && (phase as u8) & PHASE_MULTI_TURN != 0,
        return_delay_us: 2 * reg(bus, id, &register::RETURN_DELAY)?,
        baud_code: reg(bus, id, &register::BAUD)?,
        baud: u8::try_from(reg(bus, id, &register::BAUD)?).ok().and_then(register::baud_from_code),
        position: reg(bus, id, &register::PRESENT_POSITION)?,
        torque_enabled: reg(bus, id, &register::TORQUE_ENABLE)? != 0,
        alarms: ping.alarms.to_string(),
    })
}

/// Runs `scan`.
pub fn run(a: &ScanArgs) -> anyhow::Result<u8> {
    let ids = parse_ids(&a.ids)?;
    let robot = robot_arg::load(None)?;
    let mut rig = a.bus.open(&robot, None)?;
    let normal = *rig.bus.config();
    rig.bus.set_config(BusConfig { latency_margin: Duration::from_millis(a.timeout_ms), retries: 0, ..normal });
    let mut found = Vec::new();
    for id in ids {
        // A reply that missed the short margin once (a busy host, a USB adapter's latency) is asked
        // for again before the ID counts as absent: a scan must not lose a servo that is there.
        let ping = match rig.bus.ping(id) {
            Err(e) if e.is_timeout() => rig.bus.ping(id),
            other => other,
        };
        match ping {
            Ok(_) => {
                rig.bus.set_config(normal);
                match describe(&mut rig.bus, id) {
                    Ok(f) => found.push(f),
                    Err(e) => eprintln!("cdpr-cli: servo {id} answers a ping but not a read: {e:#}"),
                }
                rig.bus.set_config(BusConfig {
                    latency_margin: Duration::from_millis(a.timeout_ms),
                    retries: 0,
                    ..normal
                });
            }
            Err(e) if e.is_timeout() => {}
            Err(e) if e.is_closed() => return Err(exit::coded(exit::BUS, format!("lost the port {}: {e}", rig.label))),
            Err(e) => eprintln!("cdpr-cli: ID {id}: {e}"),
        }
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&found)?);
    } else {
        if found.is_empty() {
            eprintln!("cdpr-cli: no servo answered on {} at {} bit/s (wiring, power, baud?)", rig.label, a.bus.baud);
        }
        outln!("id  model  fw     volt  temp  mode  multi-turn  ret.delay  baud bit/s  position  torque  alarms");
        for f in &found {
            outln!(
                "{:<3} {:<6} {:<6} {:<5.1} {:<5} {:<5} {:<11} {:<10} {:<10} {:<9} {:<7} {}",
                f.id,
                f.model,
                f.firmware,
                f.voltage_v,
                f.temperature_c,
                f.mode,
                if f.multi_turn { "yes" } else { "no" },
                format!("{} us", f.return_delay_us),
                f.baud.map_or(format!("code {}", f.baud_code), |b| b.to_string()),
                f.position,
                if f.torque_enabled { "on" } else { "off" },
                f.alarms
            );
        }
    }
    Ok(exit::OK)
}
