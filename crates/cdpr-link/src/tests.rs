//! Frame-level tests: round trips of every message, golden frames against an independent CRC, the
//! decoder's error paths and resynchronisation, the frame-size budget, and random input.

use cdpr_core_f32::control::{ControlConfig, ControlKind};
use cdpr_core_f32::cycle::SupervisorConfig;
use cdpr_core_f32::fk::FkSettings;
use cdpr_core_f32::nalgebra::{Matrix3, Vector3};
use cdpr_core_f32::pulley::Pulley;
use proptest::prelude::*;

use crate::*;

/// CRC-16/IBM-3740 by its bitwise definition (poly 0x1021, init 0xFFFF, MSB first, no final XOR),
/// independent of the `crc` crate.
fn crc_by_definition(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 { (crc << 1) ^ 0x1021 } else { crc << 1 };
        }
    }
    crc
}

fn frame_of<M: Message>(msg: &M) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    encode(msg, &mut buf).expect("every message fits MAX_FRAME").to_vec()
}

/// Decodes exactly one frame; fails the test if the bytes give none or more than one result.
fn decode_one<M: Message + core::fmt::Debug>(bytes: &[u8]) -> Result<M, FrameError> {
    let mut d = Decoder::<M>::new();
    let mut results: Vec<_> = d.feed(bytes).collect();
    assert_eq!(results.len(), 1, "expected one result from {bytes:02x?}, got {results:?}");
    results.pop().unwrap()
}

fn sample(k: f32) -> PlanSample {
    PlanSample {
        pose: Vector3::new(0.1 * k, -0.2 * k, 0.01 * k),
        velocity: Vector3::new(1.5, -2.5, 0.25),
        acceleration: Vector3::new(-3.0, 4.0, k),
    }
}

fn winch() -> Winch {
    Winch {
        drum_diameter: 0.032,
        cable_diameter: 0.0005,
        pitch: 0.001,
        steps_per_rev: 4096,
        gear_ratio: 1.0,
        direction: -1,
        zero_offset: 1234,
        reference_length: 0.75,
    }
}

fn cable(pulley: bool) -> Cable {
    Cable {
        anchor: Vector3::new(0.0, 1.0, 0.0),
        attachment: Vector3::new(-0.05, 0.05, 0.0),
        pulley: pulley.then_some(Pulley { radius: 0.01, frame: Matrix3::identity() }),
        f_min: 1.0,
        f_max: 20.0,
        length_min: 0.05,
        length_max: 1.5,
        ea: 12_000.0,
        winch: winch(),
    }
}

fn control() -> ControlConfig {
    ControlConfig {
        kind: ControlKind::Hybrid,
        tension_margin: 0.5,
        force_gain: 20.0,
        pose_gain: 0.3,
        project_null_space: true,
        max_length_correction: 0.005,
        max_length_rate: 0.01,
        max_pose_correction: 0.01,
        pose_time_constant: 0.05,
        max_pose_rate: 0.02,
    }
}

fn cycle() -> CycleConfig {
    CycleConfig {
        control: control(),
        supervision: SupervisorConfig {
            slack_tension: 0.5,
            grace: 0.1,
            over_tension_factor: 1.2,
            tracking_limit: 0.015,
            goal_mismatch_cycles: 3,
            goal_tolerance: 0,
        },
        platform: cdpr_core_f32::platform::Platform::on_table(0.1, 1.7e-4),
        servo_lag: 0.01,
        tension_filter: 0.05,
        period: 0.01,
        fk: FkSettings {
            step_tolerance: 1e-9,
            residual_tolerance: 1e-13,
            max_iterations: 20,
            mu: 1e-6,
            max_residual: 1e-2,
        },
    }
}

fn run() -> RunSettings {
    RunSettings {
        session: SessionConfig { stop_decel: 0.5, min_stop: 0.05, hold_after_interrupt: false },
        servo_ids: [1, 2, 3, 4],
        watchdog: 0.5,
        telemetry_every: 5,
    }
}

fn telemetry() -> Telemetry {
    Telemetry {
        time: 12.5,
        consumed: 1250,
        received: 1270,
        phase: Phase::Follow,
        progress: 1250.25,
        pose_est: [0.501, 0.399, 0.001],
        tensions_est: [5.0, 6.0, 7.0, 8.0],
        tensions_set: [5.5, 6.5, 7.5, 8.5],
        goals: [100, -200, 30_000, -30_000],
        positions: [99, -201, 29_990, -30_010],
        flags: Flags { slack: 0b0001, saturated: 0b1000, tracking: true, ..Flags::default() },
        compute_us: 4_100,
        worst_compute_us: 6_000,
        bus_us: 1_450,
        host_us: 2_900,
        period_us: 10_003,
        overruns: 2,
        stack_free: 417,
        tracking_error: 0.0012,
        rx_lost_host: 0,
        rx_lost_bus: 2,
    }
}

fn name(s: &str) -> Name {
    Name::new(s).unwrap()
}

/// One message of every variant from the host.
fn all_to_firmware() -> Vec<ToFirmware> {
    vec![
        ToFirmware::Hello { version: PROTOCOL_VERSION },
        ToFirmware::Cable { index: 0, cable: cable(false) },
        ToFirmware::Cable { index: 3, cable: cable(true) },
        ToFirmware::Sensor {
            index: 2,
            calibration: LoadCalibration {
                newton_per_count: -0.181,
                offset: 0.2,
                friction: 0.6,
                back_emf: 0.33,
                still_speed: 5.0,
                winding: 1.0,
            },
        },
        ToFirmware::Cycle(cycle()),
        ToFirmware::Cycle(CycleConfig {
            control: ControlConfig { kind: ControlKind::Position, project_null_space: false, ..control() },
            ..cycle()
        }),
        ToFirmware::Cycle(CycleConfig {
            control: ControlConfig { kind: ControlKind::Tension, ..control() },
            ..cycle()
        }),
        ToFirmware::Run(run()),
        ToFirmware::Commit,
        ToFirmware::PlanHeader { period: 0.01, len: 100_000 },
        ToFirmware::Samples { first: 0, samples: SampleChunk::new(&[sample(1.0)]).unwrap() },
        ToFirmware::Samples {
            first: 99_997,
            samples: SampleChunk::new(&[sample(1.0), sample(2.0), sample(3.0)]).unwrap(),
        },
        ToFirmware::Start,
        ToFirmware::Stop,
        ToFirmware::Heartbeat,
        ToFirmware::Release,
    ]
}

fn all_core_errors() -> Vec<CoreError> {
    vec![
        CoreError::NotFinite { what: name("planned wrench") },
        CoreError::OutsideFrame { axis: 1, value: 1.2, min: 0.0, max: 1.0 },
        CoreError::ZeroLength { cable: 2 },
        CoreError::InsidePulley { cable: 1 },
        CoreError::Singular { what: name("stiffness") },
        CoreError::Redundancy { needed: 1, actual: 2 },
        CoreError::StepsOutOfRange { cable: 3, steps: 40_000.0 },
        CoreError::TensionMargin { cable: 0, f_min: 1.0, f_max: 1.5, margin: 0.5 },
        CoreError::NegativeMargin { margin: -1.0 },
    ]
}

fn all_stop_reasons() -> Vec<StopReason> {
    let mut v = vec![
        StopReason::Slack { cable: 0, tension: 0.2, seconds: 0.1 },
        StopReason::OverTension { cable: 1, tension: 25.0, limit: 24.0 },
        StopReason::Alarm { cable: 2, bits: 0x20 },
        StopReason::GoalNotHeld { cable: 3, sent: 32_767, reported: -32_767 },
        StopReason::Tracking { error: 0.02, limit: 0.015 },
        StopReason::EstimateLost { seconds: 0.1 },
        StopReason::NoTensionEstimate,
    ];
    v.extend(all_core_errors().into_iter().map(StopReason::Controller));
    v
}

fn all_faults() -> Vec<Fault> {
    vec![
        Fault::Frame(FrameErrorKind::Crc),
        Fault::Frame(FrameErrorKind::Cobs),
        Fault::Frame(FrameErrorKind::Overlong),
        Fault::Frame(FrameErrorKind::TooShort),
        Fault::Frame(FrameErrorKind::Message(MessageError::Truncated)),
        Fault::Frame(FrameErrorKind::Message(MessageError::TrailingBytes { count: 3 })),
        Fault::Frame(FrameErrorKind::Message(MessageError::Invalid)),
        Fault::Version { expected: PROTOCOL_VERSION, received: 7 },
        Fault::OutOfOrder { message: MessageKind::Start, stage: Stage::Uploading },
        Fault::OutOfOrder { message: MessageKind::Cable, stage: Stage::Running },
        Fault::OutOfOrder { message: MessageKind::Commit, stage: Stage::Greeting },
        Fault::OutOfOrder { message: MessageKind::Hello, stage: Stage::Armed },
        Fault::Missing { part: MessageKind::Sensor, index: Some(2) },
        Fault::Missing { part: MessageKind::Run, index: None },
        Fault::Invalid { cable: Some(1), field: name("f_min"), problem: Problem::BoundsOrder, value: 30.0 },
        Fault::Invalid { cable: None, field: name("force_gain"), problem: Problem::OutOfRange, value: -1.0 },
        Fault::Invalid { cable: Some(0), field: name("winch.direction"), problem: Problem::Direction, value: 2.0 },
        Fault::Invalid { cable: None, field: name("anchor"), problem: Problem::CollinearAnchors, value: f32::INFINITY },
        Fault::Invalid { cable: Some(3), field: name("length_max"), problem: Problem::StepRange, value: 40_000.0 },
        Fault::Invalid { cable: Some(2), field: name("pulley"), problem: Problem::PulleyAxis, value: 0.0 },
        Fault::Invalid { cable: Some(2), field: name("pulley.radius"), problem: Problem::NotPositive, value: 0.0 },
        Fault::Invalid { cable: Some(1), field: name("ea"), problem: Problem::NotFinite, value: f32::NEG_INFINITY },
        Fault::Invalid { cable: None, field: name("tension_margin"), problem: Problem::TensionMargin, value: 10.0 },
        Fault::Invalid { cable: Some(4), field: name("index"), problem: Problem::Index, value: 4.0 },
        Fault::Invalid { cable: Some(1), field: name("servo_ids"), problem: Problem::ServoId, value: 254.0 },
        Fault::SampleOrder { expected: 30, received: 33 },
        Fault::PlanOverflow { first: 90, capacity: 64 },
        Fault::PlanUnderrun { needed: 120, received: 119 },
        Fault::Watchdog { silent: 0.6 },
        Fault::Bus { servo: 3, error: BusFault::Timeout },
        Fault::Bus { servo: 1, error: BusFault::WrongId { answered: 2 } },
        Fault::Bus { servo: 2, error: BusFault::WrongLength { expected: 15, received: 2 } },
        Fault::Bus { servo: 4, error: BusFault::Corrupt },
        Fault::Lost { bytes: 3 },
        Fault::Lost { bytes: u32::MAX },
    ]
}

/// One message of every variant (and of every nested variant) from the firmware.
fn all_to_host() -> Vec<ToHost> {
    let mut v = vec![
        ToHost::HelloReply(HelloReply {
            version: PROTOCOL_VERSION,
            board: name("arduino-mega"),
            cpu_hz: 16_000_000,
            plan_capacity: 64,
        }),
        ToHost::Telemetry(telemetry()),
        ToHost::Telemetry(Telemetry { phase: Phase::Stop, ..telemetry() }),
        ToHost::Telemetry(Telemetry { phase: Phase::Hold, ..telemetry() }),
        ToHost::Done(Outcome::Completed),
        ToHost::Done(Outcome::Interrupted),
        ToHost::Done(Outcome::BusLost { servo: 3 }),
        ToHost::Done(Outcome::LinkLost),
        ToHost::Done(Outcome::Underrun { needed: 4_000_000 }),
        ToHost::Done(Outcome::Released),
        ToHost::Armed { pose: [0.1, -0.2, 0.05], positions: [100, -200, 300, -400] },
    ];
    let kinds = [
        MessageKind::Hello,
        MessageKind::Cable,
        MessageKind::Sensor,
        MessageKind::Cycle,
        MessageKind::Run,
        MessageKind::Commit,
        MessageKind::PlanHeader,
        MessageKind::Samples,
        MessageKind::Start,
        MessageKind::Stop,
        MessageKind::Heartbeat,
        MessageKind::Release,
    ];
    v.extend(kinds.into_iter().map(|of| ToHost::Ack { of }));
    v.extend(all_stop_reasons().into_iter().map(|r| ToHost::Done(Outcome::SafetyStop(r))));
    v.extend(all_faults().into_iter().map(ToHost::Fault));
    v
}

#[test]
fn every_message_to_the_firmware_round_trips() {
    for msg in all_to_firmware() {
        let frame = frame_of(&msg);
        assert_eq!(decode_one::<ToFirmware>(&frame), Ok(msg), "frame {frame:02x?}");
    }
}

#[test]
fn every_message_to_the_host_round_trips() {
    for msg in all_to_host() {
        let frame = frame_of(&msg);
        assert_eq!(decode_one::<ToHost>(&frame), Ok(msg), "frame {frame:02x?}");
    }
}

#[test]
fn message_kinds_name_their_variant() {
    // The hand-written `kind()` match must give every ToFirmware variant its own kind, and the kind's
    // postcard tag must equal the message's tag (both enums list the variants in the same order).
    let msgs = all_to_firmware();
    let mut seen = Vec::new();
    for m in &msgs {
        let kind = m.kind();
        let mut a = [0u8; MAX_FRAME];
        let mut b = [0u8; 8];
        let tag_msg = postcard::to_slice(m, &mut a).unwrap()[0];
        let tag_kind = postcard::to_slice(&kind, &mut b).unwrap()[0];
        assert_eq!(tag_msg, tag_kind, "{m:?} has kind {kind:?}");
        if !seen.contains(&kind) {
            seen.push(kind);
        }
    }
    assert_eq!(seen.len(), 12, "every kind appears once among the variants: {seen:?}");
}

#[test]
fn golden_frames_are_byte_exact() {
    // Hello { version: 1 }: postcard tag 0, varint 1; CRC 0x0D2E; COBS codes 01 (the zero tag) and 04.
    let hello = [0x01, 0x04, 0x01, 0x2E, 0x0D, 0x00];
    assert_eq!(crc_by_definition(&[0x00, 0x01]), 0x0D2E);
    assert_eq!(frame_of(&ToFirmware::Hello { version: 1 }), hello);
    assert_eq!(decode_one::<ToFirmware>(&hello), Ok(ToFirmware::Hello { version: 1 }));

    // PlanHeader { period: 0.01, len: 1000 }: tag 6, f32 0x3C23D70A little-endian, varint 1000 = E8 07.
    let body = [0x06, 0x0A, 0xD7, 0x23, 0x3C, 0xE8, 0x07];
    assert_eq!(crc_by_definition(&body), 0x7375);
    let header = [0x0A, 0x06, 0x0A, 0xD7, 0x23, 0x3C, 0xE8, 0x07, 0x75, 0x73, 0x00];
    let msg = ToFirmware::PlanHeader { period: 0.01, len: 1000 };
    assert_eq!(frame_of(&msg), header);
    assert_eq!(decode_one::<ToFirmware>(&header), Ok(msg));

    // Ack { of: Start }: ToHost tag 1, MessageKind tag 8; CRC 0xAF36.
    assert_eq!(crc_by_definition(&[0x01, 0x08]), 0xAF36);
    assert_eq!(frame_of(&ToHost::Ack { of: MessageKind::Start }), [0x05, 0x01, 0x08, 0x36, 0xAF, 0x00]);
}

#[test]
fn a_frame_checks_against_the_crc_by_definition() {
    // For a message with zeros inside (so COBS does work): un-COBS by hand and recompute the CRC.
    let frame = frame_of(&ToHost::Telemetry(telemetry()));
    let mut raw = frame[..frame.len() - 1].to_vec();
    let n = cobs::decode_in_place(&mut raw).unwrap();
    let (body, crc) = raw[..n].split_at(n - 2);
    assert_eq!(u16::from_le_bytes([crc[0], crc[1]]), crc_by_definition(body));
    assert!(!frame[..frame.len() - 1].contains(&0), "COBS leaves no zero inside a frame");
}

#[test]
fn a_truncated_frame_is_rejected() {
    // Cut the golden PlanHeader frame short and end it: the COBS code 0x0A then points past the end.
    let header = frame_of(&ToFirmware::PlanHeader { period: 0.01, len: 1000 });
    for cut in 1..header.len() - 1 {
        let mut short = header[..cut].to_vec();
        short.push(0);
        let r = decode_one::<ToFirmware>(&short);
        assert!(matches!(r, Err(FrameError::Cobs)), "cut at {cut}: {r:?}");
    }
    // A frame whose COBS is fine but carries fewer bytes than a tag and a CRC.
    assert_eq!(decode_one::<ToFirmware>(&[0x03, 0x07, 0x07, 0x00]), Err(FrameError::TooShort { len: 2 }));
    // Checksummed but cut inside the message: a message error, not a CRC one (a peer of another version).
    let body = [0x06, 0x0A, 0xD7]; // PlanHeader with 2 of the 4 bytes of its period
    let r = decode_one::<ToFirmware>(&raw_frame(&body));
    assert_eq!(r, Err(FrameError::Message(MessageError::Truncated)));
}

/// A frame around arbitrary bytes with a correct CRC (what a peer of another version could send).
fn raw_frame(body: &[u8]) -> Vec<u8> {
    let mut raw = body.to_vec();
    raw.extend_from_slice(&crc_by_definition(body).to_le_bytes());
    let mut out = vec![0u8; raw.len() + 2];
    let n = cobs::encode(&raw, &mut out);
    out.truncate(n);
    out.push(0);
    out
}

#[test]
fn checksummed_bytes_that_are_no_message_are_told_apart() {
    // Tag 12 is past the last ToFirmware variant; trailing bytes after a whole Commit; a bool of 2.
    assert_eq!(decode_one::<ToFirmware>(&raw_frame(&[12])), Err(FrameError::Message(MessageError::Invalid)));
    assert_eq!(
        decode_one::<ToFirmware>(&raw_frame(&[5, 1, 2])),
        Err(FrameError::Message(MessageError::TrailingBytes { count: 2 }))
    );
    let mut run = frame_of(&ToFirmware::Run(run()));
    let mut raw = run[..run.len() - 1].to_vec();
    let n = cobs::decode_in_place(&mut raw).unwrap();
    let mut body = raw[..n - 2].to_vec();
    assert_eq!(body[9], 0, "hold_after_interrupt is the byte after tag and two f32");
    body[9] = 2;
    run = raw_frame(&body);
    assert_eq!(decode_one::<ToFirmware>(&run), Err(FrameError::Message(MessageError::Invalid)));
}

#[test]
fn a_flipped_bit_is_a_crc_error() {
    let header = frame_of(&ToFirmware::PlanHeader { period: 0.01, len: 1000 });
    // Bit 0 of the byte of the period (index 3: 0xD7 -> 0xD6): COBS intact, so the CRC must catch it.
    let mut bad = header.clone();
    bad[3] ^= 0x01;
    assert_eq!(
        decode_one::<ToFirmware>(&bad),
        Err(FrameError::Crc {
            computed: crc_by_definition(&[0x06, 0x0A, 0xD6, 0x23, 0x3C, 0xE8, 0x07]),
            received: 0x7375
        })
    );
}

#[test]
fn no_single_bit_flip_gives_a_message() {
    // Every bit of every byte but the delimiter, over a short and a long frame with zeros inside. A
    // flip in a COBS code moves zeros around, and one that makes a byte 0x00 splits the frame in two:
    // none of it may come out as a message (CRC-16 catches every error burst up to 16 bits; here it is
    // checked, not assumed).
    for msg in [ToFirmware::PlanHeader { period: 0.01, len: 1000 }, ToFirmware::Cable { index: 1, cable: cable(true) }]
    {
        let frame = frame_of(&msg);
        for i in 0..frame.len() - 1 {
            for bit in 0..8 {
                let mut bad = frame.clone();
                bad[i] ^= 1 << bit;
                let mut d = FirmwareDecoder::new();
                for r in d.feed(&bad) {
                    assert!(r.is_err(), "byte {i} bit {bit} of {msg:?} decoded as {r:?}");
                }
            }
        }
    }
}

#[test]
fn garbage_then_a_good_frame_resynchronises() {
    let good = frame_of(&ToFirmware::Heartbeat);
    // A receiver that joins mid-frame: the tail of some frame, its delimiter, then a good frame.
    let mut stream = vec![0x37, 0xFE, 0x12, 0x99, 0x00];
    stream.extend_from_slice(&good);
    let mut d = FirmwareDecoder::new();
    let results: Vec<_> = d.feed(&stream).collect();
    assert_eq!(results.len(), 2, "{results:?}");
    assert!(results[0].is_err());
    assert_eq!(results[1], Ok(ToFirmware::Heartbeat));
    // A flush byte before a frame and empty frames between frames are skipped without a result.
    let mut stream = vec![0x00, 0x00];
    stream.extend_from_slice(&good);
    stream.push(0x00);
    stream.extend_from_slice(&good);
    let results: Vec<_> = d.feed(&stream).collect();
    assert_eq!(results, vec![Ok(ToFirmware::Heartbeat), Ok(ToFirmware::Heartbeat)]);
}

#[test]
fn an_overlong_frame_is_reported_once_and_dropped_to_the_next_delimiter() {
    let mut d = Decoder::<ToFirmware, 16>::new();
    let good = frame_of(&ToFirmware::Start);
    let mut stream = vec![0x55u8; 40]; // no zero: 24 bytes past the capacity
    stream.push(0);
    stream.extend_from_slice(&good);
    let results: Vec<_> = d.feed(&stream).collect();
    assert_eq!(results, vec![Err(FrameError::Overlong { capacity: 16 }), Ok(ToFirmware::Start)]);
    // The boundary: a decoder of capacity N takes a frame of N bytes before its delimiter, and not N + 1.
    let hello = frame_of(&ToFirmware::Hello { version: 1 });
    assert_eq!(hello.len(), 6);
    let mut exact = Decoder::<ToFirmware, 5>::new();
    assert_eq!(decode_one_with(&mut exact, &hello), Ok(ToFirmware::Hello { version: 1 }));
    let mut short = Decoder::<ToFirmware, 4>::new();
    assert_eq!(decode_one_with(&mut short, &hello), Err(FrameError::Overlong { capacity: 4 }));
    // ... and the largest frame fits the default decoder.
    let largest = frame_of(&ToFirmware::Cable { index: 255, cable: worst_cable() });
    let mut d = FirmwareDecoder::new();
    assert!(matches!(decode_one_with(&mut d, &largest), Ok(ToFirmware::Cable { index: 255, .. })));
}

fn decode_one_with<M: Message + core::fmt::Debug, const N: usize>(
    d: &mut Decoder<M, N>,
    bytes: &[u8],
) -> Result<M, FrameError> {
    let mut results: Vec<_> = d.feed(bytes).collect();
    assert_eq!(results.len(), 1, "{results:?}");
    results.pop().unwrap()
}

#[test]
fn bytes_arrive_one_at_a_time_or_in_any_split() {
    let frames: Vec<u8> = all_to_firmware().iter().flat_map(frame_of).collect();
    let expected = all_to_firmware();
    // One byte at a time through `push`.
    let mut d = FirmwareDecoder::new();
    let got: Vec<_> = frames.iter().filter_map(|&b| d.push(b)).collect();
    assert_eq!(got, expected.iter().copied().map(Ok).collect::<Vec<_>>());
    // In chunks of 7 through `push_slice`, which stops after each result.
    let mut got = Vec::new();
    for chunk in frames.chunks(7) {
        let mut rest = chunk;
        while let Some(r) = d.push_slice(&mut rest) {
            got.push(r);
        }
        assert!(rest.is_empty());
    }
    assert_eq!(got, expected.iter().copied().map(Ok).collect::<Vec<_>>());
    assert_eq!(d.buffered(), 0);
}

#[test]
fn a_small_buffer_is_an_error_not_a_panic() {
    let msg = ToFirmware::Cycle(cycle());
    let needed = frame_of(&msg).len();
    for size in 0..needed {
        let mut buf = vec![0u8; size];
        match encode(&msg, &mut buf) {
            Err(EncodeError::BufferTooSmall { needed: n, available }) => {
                assert_eq!(available, size);
                assert_eq!(n, MAX_FRAME, "a MAX_FRAME buffer always suffices");
            }
            Ok(f) => panic!("{size} bytes cannot hold a {needed}-byte frame, got {f:02x?}"),
        }
    }
    let mut buf = vec![0u8; needed];
    assert_eq!(encode(&msg, &mut buf).unwrap().len(), needed);
}

/// The cable with every varint at its longest and the pulley present: the largest message.
fn worst_cable() -> Cable {
    Cable {
        pulley: Some(Pulley { radius: 0.01, frame: Matrix3::repeat(1.0) }),
        winch: Winch { steps_per_rev: u32::MAX, direction: i32::MIN, zero_offset: i32::MIN, ..winch() },
        ..cable(true)
    }
}

#[test]
fn largest_frames_fit() {
    // Frame sizes with every varint at its longest (u32::MAX, i32::MIN): postcard is fixed-size but for
    // varints, and COBS adds exactly one byte below 254, so these are the maxima, delimiter included.
    let worst_telemetry = Telemetry {
        consumed: u32::MAX,
        received: u32::MAX,
        goals: [i32::MIN; 4],
        positions: [i32::MIN; 4],
        compute_us: u32::MAX,
        worst_compute_us: u32::MAX,
        bus_us: u32::MAX,
        host_us: u32::MAX,
        period_us: u32::MAX,
        overruns: u32::MAX,
        stack_free: u16::MAX,
        tracking_error: f32::MAX,
        rx_lost_host: u8::MAX,
        rx_lost_bus: u8::MAX,
        ..telemetry()
    };
    let worst_cycle = CycleConfig {
        supervision: SupervisorConfig {
            goal_mismatch_cycles: u32::MAX,
            goal_tolerance: i32::MIN,
            ..cycle().supervision
        },
        fk: FkSettings { max_iterations: u32::MAX, ..cycle().fk },
        ..cycle()
    };
    let three = SampleChunk::new(&[sample(1.0); 3]).unwrap();
    let to_firmware = [
        (ToFirmware::Cable { index: 255, cable: worst_cable() }, 126),
        (ToFirmware::Samples { first: u32::MAX, samples: three }, 119),
        // The controller's part is fixed-size (34 bytes), the platform 13 floats (52 bytes);
        // supervision's two varints at their longest.
        (ToFirmware::Cycle(worst_cycle), 150),
        (
            ToFirmware::Sensor {
                index: 255,
                calibration: LoadCalibration {
                    newton_per_count: 1.0,
                    offset: 1.0,
                    friction: 1.0,
                    back_emf: 1.0,
                    still_speed: 1.0,
                    winding: 1.0,
                },
            },
            30,
        ),
        (ToFirmware::Run(RunSettings { telemetry_every: u16::MAX, ..run() }), 25),
        (ToFirmware::PlanHeader { period: 1.0, len: u32::MAX }, 14),
        (ToFirmware::Hello { version: u16::MAX }, 8),
        (ToFirmware::Commit, 5),
    ];
    for (msg, size) in to_firmware {
        assert_eq!(frame_of(&msg).len(), size, "{:?}", msg.kind());
    }
    let to_host = [
        (ToHost::Telemetry(worst_telemetry), 156),
        (ToHost::Armed { pose: [0.1, -0.2, 0.0], positions: [i32::MIN; 4] }, 37),
        (ToHost::Ack { of: MessageKind::Heartbeat }, 6),
        (
            ToHost::HelloReply(HelloReply {
                version: u16::MAX,
                board: name("arduino-mega"),
                cpu_hz: u32::MAX,
                plan_capacity: u16::MAX,
            }),
            40,
        ),
        (
            ToHost::Fault(Fault::Invalid {
                cable: Some(255),
                field: name("max_length_correction"),
                problem: Problem::BoundsOrder,
                value: 1.0,
            }),
            37,
        ),
        (ToHost::Done(Outcome::SafetyStop(StopReason::Controller(CoreError::NotFinite { what: name("x") }))), 32),
    ];
    for (msg, size) in to_host {
        assert_eq!(frame_of(&msg).len(), size, "{msg:?}");
    }
    // Every message of the round-trip lists fits too (`frame_of` encodes into MAX_FRAME bytes), none
    // above the worst-case telemetry (156 B).
    let largest = all_to_firmware()
        .iter()
        .map(|m| frame_of(m).len())
        .chain(all_to_host().iter().map(|m| frame_of(m).len()))
        .max();
    assert!(largest.is_some_and(|n| n <= 156), "{largest:?}");
    assert!(frame_of(&ToFirmware::Cable { index: 255, cable: worst_cable() }).len() <= MAX_FRAME);
    // Three samples keep a `Samples` frame within the Mega's 128-byte receive ring.
    assert!(max_frame_len(1 + 5 + 1 + 3 * 36) <= 128);
}

#[cfg(feature = "std")]
#[test]
fn host_conveniences_produce_the_same_frame() {
    let msg = ToFirmware::Samples { first: 3, samples: SampleChunk::new(&[sample(2.0); 2]).unwrap() };
    assert_eq!(encode_to_vec(&msg), frame_of(&msg));
    let mut out = Vec::new();
    write_message(&mut out, &msg).unwrap();
    assert_eq!(out, frame_of(&msg));
}

#[test]
fn errors_say_what_happened() {
    let e = FrameError::Crc { computed: 0x1234, received: 0xABCD };
    assert_eq!(e.to_string(), "CRC mismatch: computed 0x1234, frame carries 0xABCD");
    assert_eq!(e.kind(), FrameErrorKind::Crc);
    let e = EncodeError::BufferTooSmall { needed: 126, available: 64 };
    assert!(e.to_string().contains("126") && e.to_string().contains("64"));
    assert!(FrameError::Overlong { capacity: 128 }.to_string().contains("128"));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Random bytes never panic either decoder, and whatever they leave behind, a 0x00 and a good
    /// frame after them decode to the good message.
    #[test]
    fn random_bytes_never_panic_and_never_block_the_next_frame(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let mut d = FirmwareDecoder::new();
        for r in d.feed(&bytes) {
            let _ = r;
        }
        let mut h = HostDecoder::new();
        for &b in &bytes {
            let _ = h.push(b);
        }
        let mut tail = vec![0u8];
        tail.extend_from_slice(&frame_of(&ToFirmware::Stop));
        let results: Vec<_> = d.feed(&tail).collect();
        prop_assert_eq!(results.last(), Some(&Ok(ToFirmware::Stop)));
    }

    /// Random bytes with zeros sprinkled in (so that many short frames reach the COBS, CRC and postcard
    /// stages), and checksummed random bodies (so that postcard sees arbitrary input past the CRC).
    #[test]
    fn random_frames_never_panic(chunks in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..140), 0..8)) {
        let mut d = FirmwareDecoder::new();
        let mut h = HostDecoder::new();
        for body in &chunks {
            let mut noisy = body.clone();
            noisy.push(0);
            let _ = d.feed(&noisy).count();
            let _ = h.feed(&raw_frame(body)).count();
            let _ = d.feed(&raw_frame(body)).count();
        }
    }

    /// Telemetry with arbitrary values (NaN included) comes back bit for bit.
    #[test]
    fn telemetry_round_trips_bit_for_bit(
        time in any::<f32>(), consumed in any::<u32>(), tensions in any::<[f32; 4]>(), goals in any::<[i32; 4]>(),
        slack in 0u32..16, overruns in any::<u32>(),
    ) {
        let t = Telemetry { time, consumed, tensions_est: tensions, goals, overruns,
            flags: Flags { slack, ..Flags::default() }, ..telemetry() };
        let frame = frame_of(&ToHost::Telemetry(t));
        prop_assert!(frame.len() <= MAX_FRAME);
        let back = match decode_one::<ToHost>(&frame) {
            Ok(ToHost::Telemetry(b)) => b,
            other => return Err(TestCaseError::fail(format!("{other:?}"))),
        };
        prop_assert_eq!(back.time.to_bits(), time.to_bits());
        prop_assert_eq!(back.tensions_est.map(f32::to_bits), tensions.map(f32::to_bits));
        prop_assert_eq!((back.consumed, back.goals, back.overruns, back.flags.slack), (consumed, goals, overruns, slack));
    }
}
