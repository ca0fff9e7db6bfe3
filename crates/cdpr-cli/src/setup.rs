//! `setup`: writes the servos' EEPROM for the robot: an ID (one servo on the bus at a time), the baud
//! rate, multi-turn mode (angle limits 0/0, phase bit 4, ref §4) and the return delay. Shows what it
//! will write and asks first (`--yes` skips the question).

use std::io::{BufRead as _, IsTerminal as _, Write as _};

use cdpr_servo::ServoId;
use cdpr_servo::register;
use clap::Args;

use crate::bus_args::BusArgs;
use crate::scan::parse_ids;
use crate::{exit, mock, robot_arg};

/// `setup` options.
#[derive(Args, Debug)]
pub struct SetupArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// Servos to set up (their present IDs).
    #[arg(long, default_value = "1-4")]
    pub ids: String,
    /// Give the (single) servo of --ids this new ID; connect one servo at a time for this.
    #[arg(long, value_name = "ID")]
    pub new_id: Option<u8>,
    /// Switch to this baud rate (the servos answer at the new rate afterwards).
    #[arg(long, value_name = "BAUD")]
    pub new_baud: Option<u32>,
    /// Skip the multi-turn set-up.
    #[arg(long)]
    pub no_multi_turn: bool,
    /// Return delay, µs (0 = minimum; even values up to 508).
    #[arg(long, default_value_t = 0)]
    pub return_delay_us: u32,
    /// Do not ask before writing EEPROM.
    #[arg(long)]
    pub yes: bool,
}

/// Runs `setup`.
pub fn run(a: &SetupArgs) -> anyhow::Result<u8> {
    let ids = parse_ids(&a.ids)?;
    if a.new_id.is_some() && ids.len() != 1 {
        return Err(exit::coded(
            exit::USAGE,
            "--new-id needs exactly one servo in --ids (and only that servo on the bus)",
        ));
    }
    let new_id = match a.new_id {
        Some(n) => {
            Some(ServoId::unicast(n).ok_or_else(|| exit::coded(exit::USAGE, format!("--new-id {n}: IDs are 0-253")))?)
        }
        None => None,
    };
    let baud_code = match a.new_baud {
        Some(b) => Some(
            mock::baud_code(b)
                .ok_or_else(|| exit::coded(exit::USAGE, format!("--new-baud {b} is not a Feetech baud rate")))?,
        ),
        None => None,
    };
    if a.return_delay_us > 508 {
        return Err(exit::coded(exit::USAGE, "--return-delay-us is at most 508"));
    }
    let mut plan = Vec::new();
    if !a.no_multi_turn {
        plan.push("multi-turn mode (angle limits 0/0, phase bit 4), turn count reset".to_string());
    }
    plan.push(format!("return delay {} us", a.return_delay_us / 2 * 2));
    if let Some(n) = new_id {
        plan.push(format!("ID {} -> {}", ids[0], n));
    }
    if let Some(b) = a.new_baud {
        plan.push(format!("baud rate -> {b} bit/s"));
    }
    let list: Vec<String> = ids.iter().map(|i| i.to_string()).collect();
    eprintln!("cdpr-cli: will write the EEPROM of servo(s) {}: {}", list.join(", "), plan.join("; "));
    if !a.yes {
        if !std::io::stdin().is_terminal() {
            return Err(exit::coded(exit::USAGE, "refusing to write EEPROM without confirmation: pass --yes"));
        }
        eprint!("cdpr-cli: proceed? [y/N] ");
        std::io::stderr().flush()?;
        let mut line = String::new();
        std::io::stdin().lock().read_line(&mut line)?;
        if !matches!(line.trim(), "y" | "Y" | "yes") {
            eprintln!("cdpr-cli: nothing written");
            return Ok(exit::OK);
        }
    }
    let robot = robot_arg::load(None)?;
    let mut rig = a.bus.open(&robot)?;
    let bus_err = |e: cdpr_servo::BusError| exit::coded(exit::BUS, e.to_string());
    for &id in &ids {
        rig.bus.set_torque(id, false).map_err(bus_err)?;
        if !a.no_multi_turn {
            rig.bus.setup_multi_turn(id).map_err(bus_err)?;
            rig.bus.reset_turns(id).map_err(bus_err)?;
        }
        let rd = (a.return_delay_us / 2) as u8;
        rig.bus.write_eeprom(id, register::RETURN_DELAY.address, &[rd]).map_err(bus_err)?;
        if let Some(n) = new_id {
            // The servo answers that write under its new ID already (or not at all), so the lock is
            // opened under the old ID and closed under the new one; a ping under the new ID confirms.
            rig.bus.write(id, register::LOCK.address, &[0]).map_err(bus_err)?;
            let _ = rig.bus.write(id, register::ID.address, &[n.get()]);
            std::thread::sleep(rig.bus.config().eeprom_settle);
            rig.bus.ping(n).map_err(|e| {
                exit::coded(exit::BUS, format!("servo {id} does not answer as {n} after the ID change: {e}"))
            })?;
            rig.bus.write(n, register::LOCK.address, &[1]).map_err(bus_err)?;
        }
        let now = new_id.unwrap_or(id);
        if let Some(code) = baud_code {
            // The reply to this write already comes at the new rate; a missing reply is expected.
            let _ = rig.bus.write_eeprom(now, register::BAUD.address, &[code as u8]);
        }
        eprintln!("cdpr-cli: servo {now} set up");
    }
    outln!("{}", serde_json::json!({ "servos": list, "written": plan }));
    Ok(exit::OK)
}
