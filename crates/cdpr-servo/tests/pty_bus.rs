//! The client bus against the virtual bus over a real pseudo-terminal: scan, read, write, sync write,
//! sync read and its fallback, timeouts, alarm bits, corrupted replies and the other end closing.

use std::time::Duration;

use cdpr_servo::FirstOrderServos;
use cdpr_servo::bus::{BusConfig, Goal};
use cdpr_servo::fault::Fault;
use cdpr_servo::port::open_serial;
use cdpr_servo::register;
use cdpr_servo::transaction::Transaction;
use cdpr_servo::{Bus, BusErrorKind, PtyOptions, PtyServer, ServoId, StatusFlags, VirtualBus, VirtualServo};

fn id(n: u8) -> ServoId {
    ServoId::new(n).expect("valid id")
}

/// Four servos 1–4 at plant positions 1000, 2000, 3000, 4000, torque off (so they stay put).
fn server() -> PtyServer {
    let mut plant = FirstOrderServos::default();
    for i in 1..=4u8 {
        plant.set_position(id(i), i32::from(i) * 1000);
    }
    let servos = (1..=4).map(|i| VirtualServo::new(id(i))).collect();
    PtyServer::start(VirtualBus::with_physics(servos, Box::new(plant)), PtyOptions::default())
        .expect("pty server starts")
}

fn config() -> BusConfig {
    // A pty has no adapter latency, but the machine is shared: 20 ms margin keeps the tests robust
    // against scheduling delays; the EEPROM settle pause is for real servos only.
    BusConfig { latency_margin: Duration::from_millis(20), eeprom_settle: Duration::ZERO, ..BusConfig::default() }
}

fn client(server: &PtyServer) -> Bus<serialport::TTYPort> {
    let port = open_serial(server.path().to_str().expect("utf-8 path"), 1_000_000).expect("open pty slave");
    Bus::new(port, config())
}

#[test]
fn scan_finds_exactly_the_servos_on_the_bus() {
    let s = server();
    let mut bus = client(&s);
    let found: Vec<u8> = bus.scan((1..=6).map(id)).expect("scan").iter().map(|r| r.servo.get()).collect();
    assert_eq!(found, [1, 2, 3, 4]);
    assert_eq!(s.stats().ping, 6, "one PING per scanned ID, no retries in a scan");
}

#[test]
fn silent_servo_times_out_with_id_instruction_and_retries() {
    let s = server();
    let mut bus = client(&s);
    let e = bus.read(id(9), 0x38, &mut [0u8; 15]).expect_err("servo 9 is absent");
    assert!(e.is_timeout());
    let msg = e.to_string();
    assert!(msg.starts_with("servo 9: READ 0x38 len 15: no reply within "), "{msg}");
    assert!(msg.ends_with("(2 retries)"), "{msg}");
    assert_eq!(s.stats().read, 3, "first attempt plus two retries");
}

#[test]
fn write_then_read_back_registers() {
    let s = server();
    let mut bus = client(&s);
    let model = bus.read_register(id(2), &register::MODEL).expect("read model");
    assert_eq!(model.value, i32::from(cdpr_servo::virtual_servo::DEFAULT_MODEL));
    bus.write_register(id(2), &register::GOAL_SPEED, -300).expect("write speed");
    assert_eq!(bus.read_register(id(2), &register::GOAL_SPEED).expect("read").value, -300);
    // Sign-magnitude on the wire: bit 15 set, magnitude 300 (ref §3).
    assert_eq!(s.with_bus(|b| b.servo(id(2)).map(|v| v.registers()[47])), Some(0x81));
    assert_eq!(bus.read_register(id(2), &register::END).expect("read").value, 0, "little-endian model");
}

#[test]
fn sync_write_goals_reach_every_servo() {
    let s = server();
    let mut bus = client(&s);
    let goals: Vec<_> = (1..=4)
        .map(|i| (id(i), Goal { position: -(i32::from(i) * 100), speed: Some(500), acceleration: None }))
        .collect();
    bus.sync_write_goals(&goals).expect("sync write");
    // SYNC_WRITE has no reply; a READ afterwards also orders us behind the server's processing.
    for i in 1..=4u8 {
        let g = bus.read_register(id(i), &register::GOAL_POSITION).expect("read goal").value;
        assert_eq!(g, -(i32::from(i) * 100));
        assert_eq!(bus.read_register(id(i), &register::GOAL_SPEED).expect("read speed").value, 500);
    }
    let st = s.stats();
    assert_eq!((st.sync_write, st.goal_position_writes), (1, 4));
}

#[test]
fn sync_read_returns_every_feedback_block() {
    let s = server();
    let mut bus = client(&s);
    let ids = [1, 2, 3, 4].map(id);
    let fb = bus.sync_read_feedback(&ids).expect("sync read");
    assert!(fb.iter().all(|f| f.status.is_empty()));
    let pos: Vec<i32> = fb.iter().map(|f| f.position).collect();
    // Single-turn: plant 4000 reads 4000, all within 0–4095.
    assert_eq!(pos, [1000, 2000, 3000, 4000]);
    assert!(fb.iter().all(|f| f.voltage == 120 && f.temperature == 30));
    assert_eq!(s.stats().sync_read, 1);
    assert_eq!(s.stats().read, 0);
}

#[test]
fn cycle_writes_goals_and_reads_feedback_in_one_round_trip() {
    let s = server();
    let mut bus = client(&s);
    let ids = [1, 2, 3, 4].map(id);
    let mut t = Transaction::<4, 128>::new(ids, 1_000_000, 0);
    let fb = bus.control_cycle(&mut t, Some((&[2048; 4], &[0; 4]))).expect("cycle");
    assert!(fb.iter().all(|f| f.goal_position == 2048), "{fb:?}");
    // One SYNC_WRITE and one SYNC_READ on the wire, in one write.
    assert_eq!((s.stats().sync_write, s.stats().sync_read), (1, 1));
    assert_eq!(bus.stats().cycle.count, 1);
}

#[test]
fn sync_read_falls_back_to_read_for_a_servo_without_it() {
    let s = server();
    s.with_bus(|b| b.servo_mut(id(3)).map(|v| v.set_sync_read_supported(false)));
    let mut bus = client(&s);
    let ids = [1, 2, 3, 4].map(id);
    let fb = bus.sync_read_feedback(&ids).expect("sync read with fallback");
    assert_eq!(fb[2].position, 3000);
    assert!(bus.uses_read_fallback(id(3)) && !bus.uses_read_fallback(id(1)));
    // Second cycle: servo 3 is no longer listed, so no timeout is spent on it.
    let before = s.stats();
    bus.sync_read_feedback(&ids).expect("second cycle");
    let after = s.stats();
    assert_eq!((after.sync_read - before.sync_read, after.read - before.read), (1, 1));
    assert_eq!(bus.stats().fallback_reads, 2);
}

#[test]
fn sync_read_without_fallback_names_the_silent_servo() {
    let s = server();
    s.with_bus(|b| b.servo_mut(id(3)).map(|v| v.set_sync_read_supported(false)));
    let mut bus = client(&s);
    bus.set_config(BusConfig { sync_read_fallback: false, retries: 1, ..config() });
    let ids = [1, 2, 3, 4].map(id);
    let e = bus.sync_read_feedback(&ids).expect_err("servo 3 silent");
    let msg = e.to_string();
    assert!(msg.starts_with("servo 3: SYNC_READ 0x38 len 15: no reply within"), "{msg}");
    assert!(msg.contains("(1 retries)"), "{msg}");
}

#[test]
fn alarm_bits_come_back_in_the_reply_not_as_a_bus_error() {
    let s = server();
    s.with_bus(|b| b.inject(id(1), Fault::ErrorBits(StatusFlags::OVERLOAD), None));
    let mut bus = client(&s);
    let r = bus.ping(id(1)).expect("the servo answers");
    assert!(r.alarms.contains(StatusFlags::OVERLOAD));
    let e = r.ok_if_no_alarm().expect_err("alarm surfaces on request");
    assert_eq!(e.to_string(), "servo 1: PING: servo reports alarm: overload");
    let fb = bus.sync_read_feedback(&[id(1)]).expect("sync read");
    assert!(fb[0].status.contains(StatusFlags::OVERLOAD));
}

#[test]
fn one_corrupted_reply_is_retried_and_a_persistent_one_is_reported() {
    let s = server();
    s.with_bus(|b| b.inject(id(2), Fault::BadChecksum, Some(1)));
    let mut bus = client(&s);
    bus.ping(id(2)).expect("second attempt succeeds");
    assert_eq!(bus.stats().ping.retries, 1);

    s.with_bus(|b| b.inject(id(2), Fault::BadChecksum, None));
    let e = bus.read(id(2), 56, &mut [0u8; 2]).expect_err("every reply corrupt");
    let msg = e.to_string();
    assert!(msg.starts_with("servo 2: READ 0x38 len 2: no valid reply within"), "{msg}");
    assert!(msg.contains("bad checksum"), "{msg}");
    assert!(matches!(e.kind, BusErrorKind::Timeout { retries: 2, last_decode_error: Some(_), .. }));
}

#[test]
fn dropped_and_late_replies_time_out() {
    let s = server();
    s.with_bus(|b| b.inject(id(4), Fault::DropReply, Some(1)));
    let mut bus = client(&s);
    bus.ping(id(4)).expect("one dropped reply is covered by a retry");
    // Later than the 20 ms margin allows, on every attempt.
    s.with_bus(|b| b.inject(id(4), Fault::LateReply(Duration::from_millis(80)), None));
    bus.set_config(BusConfig { retries: 0, ..config() });
    let e = bus.ping(id(4)).expect_err("late reply");
    assert!(e.to_string().starts_with("servo 4: PING: no reply within"), "{e}");
}

#[test]
fn stale_reply_is_discarded_before_the_next_request() {
    let s = server();
    s.with_bus(|b| b.inject(id(1), Fault::LateReply(Duration::from_millis(60)), Some(1)));
    let mut bus = client(&s);
    bus.set_config(BusConfig { retries: 0, ..config() });
    assert!(bus.read(id(1), 5, &mut [0u8; 1]).is_err(), "reply comes after the deadline");
    std::thread::sleep(Duration::from_millis(80)); // the late reply (1 byte of data) is now in our input
    let mut b = [0u8; 2];
    bus.read(id(1), 56, &mut b).expect("the stale 1-byte reply must not be taken for this one");
    assert_eq!(u16::from_le_bytes(b), 1000);
}

#[test]
fn other_end_closing_is_a_clear_error() {
    let s = server();
    let mut bus = client(&s);
    bus.ping(id(1)).expect("alive");
    s.stop().expect("server stops");
    let e = bus.ping(id(1)).expect_err("pty closed");
    assert!(e.is_closed(), "{e:?}");
    assert!(e.to_string().starts_with("servo 1: PING: port closed by the other end"), "{e}");
}

#[test]
fn eeprom_write_unlocks_writes_and_relocks() {
    let s = server();
    let mut bus = client(&s);
    bus.write_eeprom(id(1), register::MAX_TEMPERATURE.address, &[65]).expect("eeprom write");
    s.with_bus(|b| {
        let v = b.servo_mut(id(1)).expect("servo 1");
        assert_eq!(v.get(&register::LOCK), 1, "locked again");
        v.power_cycle();
        assert_eq!(v.get(&register::MAX_TEMPERATURE), 65, "persisted across power-off");
    });
}

#[test]
fn multi_turn_setup_and_turn_reset() {
    let s = server();
    let mut bus = client(&s);
    bus.setup_multi_turn(id(1)).expect("multi-turn set-up");
    s.with_bus(|b| {
        let v = b.servo(id(1)).expect("servo 1");
        assert!(v.multi_turn());
        assert_eq!((v.get(&register::MIN_ANGLE_LIMIT), v.get(&register::MAX_ANGLE_LIMIT)), (0, 0));
        assert_eq!(v.get(&register::PHASE) & 16, 16);
    });
    // Servo 4 sits at plant 4000; offset the turn base so it reads below zero in multi-turn mode.
    bus.setup_multi_turn(id(4)).expect("set-up");
    bus.write(id(4), register::TORQUE_ENABLE.address, &[128]).expect("current position := 2048");
    bus.set_torque(id(4), false).expect("torque off");
    let p = bus.read_register(id(4), &register::PRESENT_POSITION).expect("read").value;
    assert_eq!(p, 2048);
    bus.reset_turns(id(4)).expect("RESET");
    assert_eq!(
        bus.read_register(id(4), &register::PRESENT_POSITION).expect("read").value,
        2048,
        "within one turn RESET keeps the angle"
    );
    assert_eq!(s.stats().reset, 1);
}

#[test]
fn symlink_option_points_at_the_pty() {
    let dir = std::env::temp_dir().join(format!("cdpr-servo-link-{}", std::process::id()));
    let s =
        PtyServer::start(VirtualBus::new(&[id(1)]), PtyOptions { link: Some(dir.clone()), ..PtyOptions::default() })
            .expect("start");
    assert_eq!(std::fs::read_link(&dir).expect("symlink"), s.path());
    let port = open_serial(dir.to_str().expect("utf-8"), 115_200).expect("open through the link");
    let mut bus = Bus::new(port, config());
    bus.ping(id(1)).expect("ping through the link");
    drop(bus);
    s.stop().expect("stop");
    assert!(std::fs::symlink_metadata(&dir).is_err(), "symlink removed on stop");
}

#[test]
fn wire_emulation_still_answers_correctly_at_115200() {
    let s = PtyServer::start(
        VirtualBus::new(&[id(1), id(2)]),
        PtyOptions { emulate_wire: true, baud: Some(115_200), ..PtyOptions::default() },
    )
    .expect("start");
    let mut bus = client(&s);
    bus.set_config(BusConfig { baud: 115_200, ..config() });
    let fb = bus.sync_read_feedback(&[id(1), id(2)]).expect("sync read at 115200");
    assert!(fb.iter().all(|f| f.position == 2048));
}

#[test]
fn a_second_client_can_open_after_the_first_closed() {
    // serialport opens exclusively (TIOCEXCL + flock, ref §9); the lock must go with the client.
    let s = server();
    let mut bus = client(&s);
    bus.ping(id(1)).expect("first client");
    drop(bus);
    let mut bus = client(&s);
    bus.ping(id(1)).expect("second client");
}
