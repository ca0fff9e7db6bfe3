//! `setup`: writes the servos' EEPROM for the robot: an ID (one servo on the bus at a time), the baud
//! rate, multi-turn mode (angle limits 0/0, phase bit 4, ref §4) and the return delay. Shows what it
//! will write and asks first (`--yes` skips the question). After a baud change it opens the port again
//! at the new rate and pings every servo there; servos that do not answer fail the command.

use std::io::{BufRead as _, IsTerminal as _, Write as _};

use cdpr_servo::register;
use cdpr_servo::{BusErrorKind, ServoId};
use clap::Args;

use crate::args::bus::BusArgs;
use crate::args::ids::parse_ids;
use crate::args::robot as robot_arg;
use crate::exit;
use cdpr_host::rig::ServoBus;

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
            cdpr_servo::register::code_from_baud(b)
                .map(i32::from)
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
    let mut rig = a.bus.open(&robot, None)?;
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
            // The reply to this write already comes at the new rate, so a missing reply is expected; the
            // lock is closed at the new rate below, once the port has been opened there.
            rig.bus.write(now, register::LOCK.address, &[0]).map_err(bus_err)?;
            let _ = rig.bus.write(now, register::BAUD.address, &[code as u8]);
            std::thread::sleep(rig.bus.config().eeprom_settle);
        }
        eprintln!("cdpr-cli: servo {now} set up");
    }
    let mut report = serde_json::json!({ "servos": list, "written": plan });
    if let (Some(baud), Some(code)) = (a.new_baud, baud_code) {
        let now: Vec<ServoId> = ids.iter().map(|&id| new_id.unwrap_or(id)).collect();
        report["new_baud_check"] = if a.bus.port.is_some() {
            // Drop the bus first: the port is opened exclusively (ref §9).
            drop(rig);
            let at_new = BusArgs { baud, ..a.bus.clone() };
            let mut rig = at_new.open(&robot, None)?;
            let silent = silent_at(&mut rig.bus, &now, &rig.label)?;
            let answered: Vec<ServoId> = now.iter().copied().filter(|id| !silent.contains(id)).collect();
            for &id in &answered {
                rig.bus.write(id, register::LOCK.address, &[1]).map_err(bus_err)?;
            }
            if !silent.is_empty() {
                return Err(silent_error(&silent, baud, &rig.label));
            }
            eprintln!("cdpr-cli: every servo answers at {baud} bit/s on {}", rig.label);
            let answered: Vec<u8> = answered.iter().map(|id| id.get()).collect();
            serde_json::json!({ "baud": baud, "answered": answered })
        } else {
            // The in-process mock has no wire whose rate could differ, so reopening proves nothing; the
            // registers show whether the servos took the new code.
            eprintln!(
                "cdpr-cli: --mock does not model the baud rate: not reopened at {baud} bit/s, register 6 read back instead"
            );
            baud_registers_hold(&mut rig.bus, &now, code, baud)?;
            for &id in &now {
                rig.bus.write(id, register::LOCK.address, &[1]).map_err(bus_err)?;
            }
            serde_json::json!({ "baud": baud, "checked": "register 6 only (mock)" })
        };
    }
    outln!("{report}");
    Ok(exit::OK)
}

/// Pings every servo of `ids` (on a bus just opened at the new rate) and returns those that do not
/// answer. Only a lost port or an I/O error is an error here ([`exit::BUS`]).
fn silent_at(bus: &mut ServoBus, ids: &[ServoId], label: &str) -> anyhow::Result<Vec<ServoId>> {
    let mut silent = Vec::new();
    for &id in ids {
        match bus.ping(id) {
            Ok(_) => {}
            Err(e) if e.is_closed() => return Err(exit::coded(exit::BUS, format!("lost the port {label}: {e}"))),
            Err(e) if matches!(e.kind, BusErrorKind::Io(_)) => return Err(exit::coded(exit::BUS, e.to_string())),
            Err(_) => silent.push(id),
        }
    }
    Ok(silent)
}

/// The error for servos silent at the new rate: their IDs, the rate and the port ([`exit::BUS`]).
fn silent_error(silent: &[ServoId], baud: u32, label: &str) -> anyhow::Error {
    let list: Vec<String> = silent.iter().map(|id| id.to_string()).collect();
    exit::coded(
        exit::BUS,
        format!(
            "servo(s) {} do not answer at {baud} bit/s on {label} after the baud change (their EEPROM may be \
             left unlocked); find them with `scan --baud` at the old rate",
            list.join(", ")
        ),
    )
}

/// Reads register 6 (baud code) of every servo of `ids`; an error naming those that do not hold `code`.
fn baud_registers_hold(bus: &mut ServoBus, ids: &[ServoId], code: i32, baud: u32) -> anyhow::Result<()> {
    let mut wrong = Vec::new();
    for &id in ids {
        let got = bus.read_register(id, &register::BAUD).map_err(|e| exit::coded(exit::BUS, e.to_string()))?;
        if got.value != code {
            wrong.push(format!("{id} (code {})", got.value));
        }
    }
    if wrong.is_empty() {
        return Ok(());
    }
    Err(exit::coded(exit::BUS, format!("servo(s) {} did not take baud code {code} ({baud} bit/s)", wrong.join(", "))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_host::rig::{Rig, Target};

    fn mock_rig() -> Rig {
        let robot = robot_arg::load(None).expect("the seed robot loads");
        let target = Target::Mock {
            realtime: false,
            start: robot.robot.centre_pose().iter().copied().collect(),
            plant: Box::new(cdpr_sim::PlantConfig::seed()),
        };
        Rig::open(&target, 1_000_000, &robot.robot).expect("the mock opens")
    }

    #[test]
    fn silent_servos_at_the_new_rate_are_named_with_the_rate_and_exit_bus() {
        let mut rig = mock_rig();
        let ids: Vec<ServoId> = [1u8, 2, 9, 12].iter().filter_map(|&i| ServoId::unicast(i)).collect();
        let silent = silent_at(&mut rig.bus, &ids, "mock").expect("the mock port stays open");
        assert_eq!(silent, ids[2..], "9 and 12 are not on the mock");
        let e = silent_error(&silent, 500_000, "mock");
        assert_eq!(exit::code_of(&e), exit::BUS);
        let msg = e.to_string();
        assert!(msg.starts_with("servo(s) 9, 12 do not answer at 500000 bit/s on mock"), "{msg}");
    }

    #[test]
    fn baud_register_check_names_servos_with_another_code() {
        let mut rig = mock_rig();
        let ids: Vec<ServoId> = [1u8, 2].iter().filter_map(|&i| ServoId::unicast(i)).collect();
        baud_registers_hold(&mut rig.bus, &ids, 0, 1_000_000).expect("the mock runs at code 0 (1 Mbit/s)");
        let e = baud_registers_hold(&mut rig.bus, &ids, 1, 500_000).expect_err("code 1 was not written");
        assert_eq!(e.to_string(), "servo(s) 1 (code 0), 2 (code 0) did not take baud code 1 (500000 bit/s)");
    }
}
