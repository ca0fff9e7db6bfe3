//! The virtual bus through its sans-IO interface: bytes and time in, status frames out (ref §2, §11).

use cdpr_servo::fault::Fault;
use cdpr_servo::instruction::{encode_sync_read, encode_sync_write};
use cdpr_servo::{Instruction, ServoId, StatusDecoder, StatusFlags, VirtualBus};

fn id(n: u8) -> ServoId {
    ServoId::new(n).expect("valid id")
}

fn frame(target: ServoId, ins: Instruction<'_>) -> Vec<u8> {
    let mut buf = [0u8; 256];
    let n = ins.encode(target, &mut buf).expect("encodes");
    buf[..n].to_vec()
}

/// Every queued reply as (id, status byte, data), checking each is a valid frame.
fn replies(bus: &mut VirtualBus) -> Vec<(u8, u8, Vec<u8>)> {
    let mut out = Vec::new();
    while let Some(t) = bus.poll_transmit() {
        let mut d = StatusDecoder::new();
        d.push(&t.bytes);
        match d.poll() {
            Some(Ok(p)) => out.push((p.id.get(), p.error.bits(), p.params.to_vec())),
            other => panic!("invalid reply frame {:?}: {other:?}", t.bytes),
        }
    }
    out
}

#[test]
fn sync_read_replies_come_in_list_order() {
    let mut bus = VirtualBus::new(&[id(1), id(2), id(3)]);
    let mut buf = [0u8; 32];
    let n = encode_sync_read(&mut buf, 5, 1, &[id(3), id(1), id(2)]).expect("encodes");
    bus.receive(0.0, &buf[..n]);
    let got: Vec<u8> = replies(&mut bus).iter().map(|r| r.0).collect();
    assert_eq!(got, [3, 1, 2]);
}

#[test]
fn broadcast_ping_is_answered_but_broadcast_write_and_sync_write_are_not() {
    let mut bus = VirtualBus::new(&[id(7)]);
    bus.receive(0.0, &frame(ServoId::BROADCAST, Instruction::Ping));
    assert_eq!(replies(&mut bus), [(7, 0, vec![])]);
    bus.receive(0.0, &frame(ServoId::BROADCAST, Instruction::Write { address: 41, data: &[3] }));
    let mut buf = [0u8; 32];
    let n = encode_sync_write(&mut buf, 41, 1, [(id(7), &[4u8][..])]).expect("encodes");
    bus.receive(0.0, &buf[..n]);
    assert!(replies(&mut bus).is_empty());
    assert_eq!(bus.servo(id(7)).map(|s| s.registers()[41]), Some(4));
}

#[test]
fn garbage_and_corrupt_frames_are_counted_and_never_answered() {
    let mut bus = VirtualBus::new(&[id(1)]);
    let mut bytes = vec![0x00, 0xFF, 0x13, 0xFF, 0xFF, 0x01, 0x02, 0x01, 0x00]; // bad checksum PING
    bytes.extend(frame(id(1), Instruction::Ping));
    // Fed one byte at a time, as a UART would deliver them.
    for b in &bytes {
        bus.receive(0.0, std::slice::from_ref(b));
    }
    assert_eq!(replies(&mut bus), [(1, 0, vec![])]);
    let st = bus.stats();
    assert_eq!((st.ping, st.decode_errors), (1, 1));
}

#[test]
fn injected_error_bits_reach_reply_and_register_65_but_bit_7_never() {
    let mut bus = VirtualBus::new(&[id(1)]);
    bus.inject(id(1), Fault::ErrorBits(StatusFlags::from_bits(0x80 | 0x04)), None);
    bus.receive(0.0, &frame(id(1), Instruction::Read { address: 65, length: 1 }));
    let r = replies(&mut bus);
    assert_eq!(r, [(1, 0x04, vec![0x04])]);
}

#[test]
fn reply_to_unknown_id_is_silence_and_wrong_param_count_is_invalid() {
    let mut bus = VirtualBus::new(&[id(1)]);
    bus.receive(0.0, &frame(id(2), Instruction::Ping));
    // READ with three parameters instead of two.
    let mut buf = [0u8; 16];
    let n = cdpr_servo::packet::encode_frame(&mut buf, id(1), 0x02, [56u8, 2, 0]).expect("encodes");
    bus.receive(0.0, &buf[..n]);
    assert!(replies(&mut bus).is_empty());
    assert_eq!(bus.stats().invalid, 1);
}

#[test]
fn goal_writes_are_counted_per_servo() {
    let mut bus = VirtualBus::new(&[id(1), id(2)]);
    bus.receive(0.0, &frame(id(1), Instruction::Write { address: 41, data: &[0, 0, 8] })); // acc + goal
    bus.receive(0.0, &frame(id(1), Instruction::Write { address: 46, data: &[0, 0] })); // speed only
    let mut buf = [0u8; 32];
    let n = encode_sync_write(&mut buf, 42, 2, [(id(1), &[0u8, 8][..]), (id(2), &[0u8, 8][..])]).expect("encodes");
    bus.receive(0.0, &buf[..n]);
    assert_eq!(bus.stats().goal_position_writes, 3);
}

#[test]
fn plant_time_is_the_argument() {
    // Same bytes, different `now`: the plant moves only as far as the time given says.
    let mut bus = VirtualBus::new(&[id(1)]);
    bus.receive(0.0, &frame(id(1), Instruction::Write { address: 42, data: &[0xB8, 0x0B] })); // 3000
    replies(&mut bus);
    let read = frame(id(1), Instruction::Read { address: 56, length: 2 });
    bus.receive(0.0, &read);
    let at0 = replies(&mut bus)[0].2.clone();
    assert_eq!(u16::from_le_bytes([at0[0], at0[1]]), 2048, "no time has passed");
    bus.receive(5.0, &read);
    let at5 = replies(&mut bus)[0].2.clone();
    assert_eq!(u16::from_le_bytes([at5[0], at5[1]]), 3000, "settled after 5 s (100 time constants)");
}

#[test]
fn a_shared_plant_stays_reachable_by_its_owner() {
    use cdpr_servo::{FirstOrderServos, ServoPhysics, VirtualServo};
    use std::sync::{Arc, Mutex};
    let plant = Arc::new(Mutex::new(FirstOrderServos::default()));
    plant.lock().expect("lock").set_position(id(1), 100);
    let mut bus = VirtualBus::with_physics(vec![VirtualServo::new(id(1))], Box::new(plant.clone()));
    bus.receive(0.0, &frame(id(1), Instruction::Read { address: 56, length: 2 }));
    assert_eq!(replies(&mut bus)[0].2, 100u16.to_le_bytes());
    assert_eq!(plant.state(id(1)).map(|s| s.position), Some(100));
}

mod arbitrary_input {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(500))]

        /// Any sequence of well-framed instructions (known or unknown codes, any parameters) leaves the
        /// virtual bus without a panic, and every reply is a valid status frame with bit 7 clear.
        #[test]
        fn virtual_bus_survives_arbitrary_instructions(
            frames in proptest::collection::vec(
                (prop_oneof![Just(1u8), Just(2), Just(3), Just(4), Just(5), Just(6), Just(8), Just(10), Just(11), Just(0x82), Just(0x83), any::<u8>()],
                 prop_oneof![Just(1u8), Just(2), Just(0xFE), any::<u8>()],
                 proptest::collection::vec(any::<u8>(), 0..40)),
                1..20),
            t in 0.0f64..100.0,
        ) {
            let mut bus = VirtualBus::new(&[id(1), id(2)]);
            for (code, target, params) in frames {
                let Some(target) = ServoId::new(target) else { continue };
                let mut buf = [0u8; 64];
                let n = cdpr_servo::packet::encode_frame(&mut buf, target, code, params.iter().copied()).unwrap();
                bus.receive(t, &buf[..n]);
                for (_, status, _) in replies(&mut bus) {
                    prop_assert!(status & 0x80 == 0);
                }
            }
        }
    }
}
