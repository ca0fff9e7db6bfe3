//! Every golden vector of the reference (§5) encodes to, and decodes from, exactly its bytes.

use cdpr_servo::instruction::{encode_sync_read, encode_sync_write};
use cdpr_servo::packet::encode_status;
use cdpr_servo::{Feedback, Instruction, InstructionDecoder, ServoId, StatusDecoder, StatusFlags};

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace().map(|b| u8::from_str_radix(b, 16).expect("hex byte")).collect()
}

fn id(raw: u8) -> ServoId {
    ServoId::new(raw).expect("valid id")
}

/// Encodes an instruction and checks the bytes, then decodes the bytes and checks the instruction.
fn check_instruction(vector: &str, target: ServoId, ins: Instruction<'_>) {
    let want = hex(vector);
    let mut buf = [0u8; 300];
    let n = ins.encode(target, &mut buf).expect("encodes");
    assert_eq!(&buf[..n], &want[..], "encoding of {ins:?}");
    check_instruction_decodes(&want, target, ins);
}

fn check_instruction_decodes(bytes: &[u8], target: ServoId, ins: Instruction<'_>) {
    let mut d = InstructionDecoder::new();
    assert_eq!(d.push(bytes), bytes.len());
    let p = d.poll().expect("a frame").expect("valid frame");
    assert_eq!(p.id, target);
    assert_eq!(Instruction::parse(&p).expect("parses"), ins);
    assert!(d.poll().is_none(), "exactly one frame");
}

/// Encodes a status frame and checks the bytes, then decodes them back.
fn check_status(vector: &str, from: ServoId, error: StatusFlags, data: &[u8]) {
    let want = hex(vector);
    let mut buf = [0u8; 300];
    let n = encode_status(&mut buf, from, error, data).expect("encodes");
    assert_eq!(&buf[..n], &want[..]);
    let mut d = StatusDecoder::new();
    d.push(&want);
    let p = d.poll().expect("a frame").expect("valid frame");
    assert_eq!((p.id, p.error, p.params), (from, error, data));
    assert!(d.poll().is_none());
}

#[test]
fn v1_ping_and_reply() {
    check_instruction("FF FF 01 02 01 FB", id(1), Instruction::Ping);
    check_status("FF FF 01 02 00 FC", id(1), StatusFlags::NONE, &[]);
}

#[test]
fn v2_ping_broadcast() {
    check_instruction("FF FF FE 02 01 FE", ServoId::BROADCAST, Instruction::Ping);
}

#[test]
fn v3_read_position_and_replies() {
    check_instruction("FF FF 01 04 02 38 02 BE", id(1), Instruction::Read { address: 0x38, length: 2 });
    check_status("FF FF 01 04 00 18 05 DD", id(1), StatusFlags::NONE, &1304u16.to_le_bytes());
    check_status("FF FF 01 04 00 00 08 F2", id(1), StatusFlags::NONE, &2048u16.to_le_bytes());
}

#[test]
fn v4_read_feedback_block_and_reply() {
    check_instruction("FF FF 01 04 02 38 0F B1", id(1), Instruction::Read { address: 0x38, length: 15 });
    let fb = Feedback {
        position: 2048,
        speed: -100,
        load: -50,
        voltage: 121,
        temperature: 35,
        async_write_pending: false,
        status: StatusFlags::NONE,
        moving: false,
        goal_position: 2048,
        current: 20,
    };
    let vector = "FF FF 01 11 00 00 08 64 80 32 04 79 23 00 00 00 00 08 14 00 13";
    check_status(vector, id(1), StatusFlags::NONE, &fb.encode());
    assert_eq!(Feedback::decode(&hex(vector)[5..20]), Some(fb));
}

#[test]
fn v5_v6_write_goal_position_sign_magnitude() {
    let data = [0x00, 0x08];
    check_instruction("FF FF 01 05 03 2A 00 08 C4", id(1), Instruction::Write { address: 0x2A, data: &data });
    check_status("FF FF 01 02 00 FC", id(1), StatusFlags::NONE, &[]);
    let mut neg = [0u8; 2];
    cdpr_servo::register::GOAL_POSITION.encode(-1000, &mut neg).expect("in range");
    check_instruction("FF FF 01 05 03 2A E8 83 61", id(1), Instruction::Write { address: 0x2A, data: &neg });
    // 6x: the two's-complement anti-vector must not be what we produce.
    assert_ne!(neg, [0x18, 0xFC]);
}

#[test]
fn v7_v8_write_pos_time_speed_and_acc() {
    let d7 = [0x00, 0x08, 0x00, 0x00, 0xE8, 0x03];
    check_instruction("FF FF 01 09 03 2A 00 08 00 00 E8 03 D5", id(1), Instruction::Write { address: 0x2A, data: &d7 });
    let d8 = [0x32, 0x00, 0x08, 0x00, 0x00, 0xE8, 0x03];
    check_instruction(
        "FF FF 01 0A 03 29 32 00 08 00 00 E8 03 A3",
        id(1),
        Instruction::Write { address: 0x29, data: &d8 },
    );
}

#[test]
fn v9_v10_v11_single_byte_writes() {
    check_instruction("FF FF 01 04 03 28 01 CE", id(1), Instruction::Write { address: 0x28, data: &[1] });
    check_instruction("FF FF 01 04 03 37 00 C0", id(1), Instruction::Write { address: 0x37, data: &[0] });
    check_instruction("FF FF FE 04 03 05 01 F4", ServoId::BROADCAST, Instruction::Write { address: 5, data: &[1] });
}

#[test]
fn v12_v13_reg_write_and_action() {
    let d = [0x00, 0x08, 0x00, 0x00, 0xE8, 0x03];
    check_instruction(
        "FF FF 01 09 04 2A 00 08 00 00 E8 03 D4",
        id(1),
        Instruction::RegWrite { address: 0x2A, data: &d },
    );
    check_instruction("FF FF FE 02 05 FA", ServoId::BROADCAST, Instruction::Action);
}

#[test]
fn v14_v15_v16_reset_and_calibrate() {
    check_instruction("FF FF 01 02 0A F2", id(1), Instruction::Reset);
    check_instruction("FF FF 01 02 0B F1", id(1), Instruction::Calibrate(None));
    check_instruction("FF FF 01 04 0B 00 04 EB", id(1), Instruction::Calibrate(Some(1024)));
}

#[test]
fn factory_reset_code_is_0x06_not_0x0a() {
    // ref §2: 0x06 is parameter recovery; checksum = !(01+02+06) = 0xF6.
    check_instruction("FF FF 01 02 06 F6", id(1), Instruction::FactoryReset);
}

#[test]
fn v17_v18_sync_write_positions() {
    let mut buf = [0u8; 64];
    let (p1, p2, p3, p4) = (1000u16.to_le_bytes(), 2000u16.to_le_bytes(), 3000u16.to_le_bytes(), 4000u16.to_le_bytes());
    let entries = [(id(1), &p1[..]), (id(2), &p2[..]), (id(3), &p3[..]), (id(4), &p4[..])];
    let n = encode_sync_write(&mut buf, 0x2A, 2, entries).expect("encodes");
    let v17 = hex("FF FF FE 10 83 2A 02 01 E8 03 02 D0 07 03 B8 0B 04 A0 0F 04");
    assert_eq!(&buf[..n], &v17[..]);
    check_instruction_decodes(
        &v17,
        ServoId::BROADCAST,
        Instruction::SyncWrite { address: 0x2A, length: 2, blocks: &v17[7..19] },
    );

    let mid = 2048u16.to_le_bytes();
    let n = encode_sync_write(&mut buf, 0x2A, 2, (1..=4).map(|i| (id(i), &mid[..]))).expect("encodes");
    assert_eq!(&buf[..n], &hex("FF FF FE 10 83 2A 02 01 00 08 02 00 08 03 00 08 04 00 08 18")[..]);
}

#[test]
fn v19_sync_write_pos_time_speed() {
    let v19 = hex(
        "FF FF FE 20 83 2A 06 01 00 08 00 00 E8 03 02 00 08 00 00 E8 03 03 00 08 00 00 E8 03 04 00 08 00 00 E8 03 58",
    );
    let block = [0x00, 0x08, 0x00, 0x00, 0xE8, 0x03];
    let mut buf = [0u8; 64];
    let n = encode_sync_write(&mut buf, 0x2A, 6, (1..=4).map(|i| (id(i), &block[..]))).expect("encodes");
    assert_eq!(&buf[..n], &v19[..]);
    let ins = Instruction::SyncWrite { address: 0x2A, length: 6, blocks: &v19[7..35] };
    check_instruction(
        "FF FF FE 20 83 2A 06 01 00 08 00 00 E8 03 02 00 08 00 00 E8 03 03 00 08 00 00 E8 03 04 00 08 00 00 E8 03 58",
        ServoId::BROADCAST,
        ins,
    );
    let ids: Vec<u8> = ins.sync_blocks().map(|(i, _)| i).collect();
    assert_eq!(ids, [1, 2, 3, 4]);
}

#[test]
fn v20_v21_v22_sync_read_and_replies() {
    let mut buf = [0u8; 32];
    let ids = [id(1), id(2), id(3), id(4)];
    let n = encode_sync_read(&mut buf, 0x38, 15, &ids).expect("encodes");
    assert_eq!(&buf[..n], &hex("FF FF FE 08 82 38 0F 01 02 03 04 26")[..]);
    check_instruction(
        "FF FF FE 08 82 38 0F 01 02 03 04 26",
        ServoId::BROADCAST,
        Instruction::SyncRead { address: 0x38, length: 15, ids: &[1, 2, 3, 4] },
    );
    check_instruction(
        "FF FF FE 08 82 38 04 01 02 03 04 31",
        ServoId::BROADCAST,
        Instruction::SyncRead { address: 0x38, length: 4, ids: &[1, 2, 3, 4] },
    );
    check_instruction(
        "FF FF FE 06 82 38 08 01 02 36",
        ServoId::BROADCAST,
        Instruction::SyncRead { address: 0x38, length: 8, ids: &[1, 2] },
    );
    check_status(
        "FF FF 01 0A 00 00 08 00 00 00 00 79 1E 55",
        id(1),
        StatusFlags::NONE,
        &[0x00, 0x08, 0, 0, 0, 0, 0x79, 0x1E],
    );
    check_status(
        "FF FF 02 0A 00 FF 07 00 00 00 00 77 23 53",
        id(2),
        StatusFlags::NONE,
        &[0xFF, 0x07, 0, 0, 0, 0, 0x77, 0x23],
    );
}

#[test]
fn both_sync_read_replies_decode_from_one_stream() {
    // Replies arrive back to back on the wire (ref §2: one status per listed ID, in list order).
    let mut stream = hex("FF FF 01 0A 00 00 08 00 00 00 00 79 1E 55");
    stream.extend(hex("FF FF 02 0A 00 FF 07 00 00 00 00 77 23 53"));
    let mut d = StatusDecoder::new();
    d.push(&stream);
    let mut got = Vec::new();
    while let Some(p) = d.poll() {
        let p = p.expect("valid");
        got.push((p.id.get(), u16::from_le_bytes([p.params[0], p.params[1]])));
    }
    assert_eq!(got, [(1, 2048), (2, 2047)]);
}
