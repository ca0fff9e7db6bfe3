//! The client bus against the virtual bus through the in-process link (no pty): the plant moves the
//! servos toward the goals, multi-turn positions go negative, and REG_WRITE waits for ACTION.

use std::time::Duration;

use cdpr_servo::bus::{BusConfig, Goal};
use cdpr_servo::link::VirtualLink;
use cdpr_servo::register;
use cdpr_servo::transaction::Transaction;
use cdpr_servo::{Bus, ServoId, VirtualBus};

fn id(n: u8) -> ServoId {
    ServoId::new(n).expect("valid id")
}

fn bus(ids: &[ServoId]) -> Bus<VirtualLink> {
    // Without wire emulation, replies are there at once; 5 ms margin is plenty in-process.
    let config =
        BusConfig { latency_margin: Duration::from_millis(5), eeprom_settle: Duration::ZERO, ..BusConfig::default() };
    Bus::new(VirtualLink::new(VirtualBus::new(ids), false), config)
}

#[test]
fn servos_move_toward_their_goals() {
    let ids = [id(1), id(2)];
    let mut b = bus(&ids);
    let mut t = Transaction::<2, 128>::new(ids, 1_000_000, 0);
    b.control_cycle(&mut t, Some((&[3000, 1000], &[0, 0]))).expect("cycle");
    // Behaviour, not timing: after some time both have moved from 2048 toward their goal and not past it.
    std::thread::sleep(Duration::from_millis(50));
    let fb = b.sync_read_feedback(&ids).expect("read");
    assert!(fb[0].position > 2048 && fb[0].position <= 3000, "{:?}", fb[0]);
    assert!(fb[1].position < 2048 && fb[1].position >= 1000, "{:?}", fb[1]);
    assert!(fb[0].load >= 0 && fb[1].load <= 0, "load has the sign of the following error");
}

#[test]
fn multi_turn_goal_below_zero_is_reported_sign_magnitude() {
    let mut b = bus(&[id(1)]);
    b.setup_multi_turn(id(1)).expect("set-up");
    b.write_register(id(1), &register::GOAL_POSITION, -6000).expect("goal");
    // The default plant moves at most 3400 steps/s and settles within 40 time constants (2 s).
    let mut p = 0;
    for _ in 0..100 {
        std::thread::sleep(Duration::from_millis(50));
        p = b.read_register(id(1), &register::PRESENT_POSITION).expect("read").value;
        if p == -6000 {
            break;
        }
    }
    assert_eq!(p, -6000);
    b.reset_turns(id(1)).expect("RESET");
    // −6000 = −2·4096 + 2192: RESET keeps the angle within one turn (ref §4).
    assert_eq!(b.read_register(id(1), &register::PRESENT_POSITION).expect("read").value, 2192);
    assert_eq!(b.read_register(id(1), &register::TORQUE_ENABLE).expect("read").value, 0, "RESET turns torque off");
}

#[test]
fn reg_write_is_held_until_action() {
    let mut b = bus(&[id(1)]);
    b.reg_write(id(1), register::ACCELERATION.address, &[77]).expect("reg write");
    assert_eq!(b.read_register(id(1), &register::ACCELERATION).expect("read").value, 0);
    assert_eq!(b.read_register(id(1), &register::ASYNC_WRITE_FLAG).expect("read").value, 1);
    b.action().expect("action");
    assert_eq!(b.read_register(id(1), &register::ACCELERATION).expect("read").value, 77);
    assert_eq!(b.read_register(id(1), &register::ASYNC_WRITE_FLAG).expect("read").value, 0);
}

#[test]
fn broadcast_write_gets_no_reply_and_reaches_everyone() {
    let ids = [id(1), id(2), id(3)];
    let mut b = bus(&ids);
    b.write(ServoId::BROADCAST, register::ACCELERATION.address, &[9]).expect("broadcast");
    for i in ids {
        assert_eq!(b.read_register(i, &register::ACCELERATION).expect("read").value, 9);
    }
    let l = b.into_port();
    assert_eq!(l.bus().stats().replies, 3, "only the three READs were answered");
}

#[test]
fn status_level_0_silences_writes_but_not_reads() {
    let mut b = bus(&[id(1)]);
    b.write(id(1), register::STATUS_RETURN_LEVEL.address, &[0]).expect("last acknowledged write");
    b.set_config(BusConfig { retries: 0, ..*b.config() });
    let e = b.write(id(1), register::ACCELERATION.address, &[5]).expect_err("no reply at level 0");
    assert!(e.is_timeout(), "{e}");
    assert_eq!(b.read_register(id(1), &register::ACCELERATION).expect("READ still answers").value, 5);
}

#[test]
fn wire_emulation_at_1_mbaud_gives_the_same_answers() {
    let ids = [id(1), id(2), id(3), id(4)];
    let config =
        BusConfig { latency_margin: Duration::from_millis(5), eeprom_settle: Duration::ZERO, ..BusConfig::default() };
    let mut b = Bus::new(VirtualLink::new(VirtualBus::new(&ids), true), config);
    // The acceleration once (the control cycle writes goals and speeds only), then ten cycles.
    let goals: Vec<_> =
        ids.iter().map(|&i| (i, Goal { position: 2048, speed: Some(100), acceleration: Some(5) })).collect();
    b.sync_write_goals(&goals).expect("goals");
    let mut t = Transaction::<4, 128>::new(ids, 1_000_000, 0);
    let mut fb = b.sync_read_feedback(&ids).expect("read");
    for _ in 0..10 {
        fb = b.control_cycle(&mut t, Some((&[2048; 4], &[100; 4]))).expect("cycle");
    }
    assert!(fb.iter().all(|f| f.goal_position == 2048 && f.position == 2048));
    assert_eq!(b.read_register(id(3), &register::ACCELERATION).expect("read").value, 5);
    assert_eq!(b.stats().cycle.count, 10);
}

#[test]
fn factory_reset_restores_eeprom_but_keeps_the_id() {
    let mut b = bus(&[id(5)]);
    b.write_eeprom(id(5), register::MAX_TEMPERATURE.address, &[55]).expect("eeprom");
    b.factory_reset(id(5)).expect("factory reset");
    assert_eq!(b.read_register(id(5), &register::MAX_TEMPERATURE).expect("read").value, 70);
    assert_eq!(b.read_register(id(5), &register::ID).expect("read").value, 5);
}
