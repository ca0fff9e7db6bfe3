//! What the host link's framing costs on the ATmega2560: cycles to encode one telemetry frame, to
//! checksum its bytes, and to decode one plan-chunk frame (the firmware's every-cycle and
//! every-few-cycles framing work). Prints `tel=.. tel_bytes=.. crc=.. chunk=.. chunk_bytes=..`, then spins.
#![no_std]
#![no_main]

mod common;

use core::hint::black_box;

use cdpr_firmware::Board;
use cdpr_fw_mega::Mega;
use cdpr_link::cdpr_core_f32::nalgebra::Vector3;
use cdpr_link::{Flags, Phase, PlanSample, SampleChunk, Telemetry, ToFirmware, ToHost};
use common::report;

#[avr_device::entry]
fn main() -> ! {
    let mut board = Mega::take();
    // A telemetry frame as a 20 Hz run sends it (values of the seed circle's first second).
    let tel = black_box(ToHost::Telemetry(Telemetry {
        time: 1.25,
        consumed: 62,
        received: 70,
        phase: Phase::Follow,
        progress: 62.4,
        pose_est: [0.2213, -0.0987, 0.0012],
        tensions_est: [6.13, 5.87, 7.02, 6.55],
        tensions_set: [6.2, 5.9, 7.0, 6.5],
        goals: [10_321, -9_874, 11_002, -10_455],
        positions: [10_310, -9_880, 10_990, -10_460],
        flags: Flags::default(),
        compute_us: 17_640,
        worst_compute_us: 20_810,
        bus_us: 3_300,
        host_us: 1_850,
        period_us: 50_002,
        overruns: 0,
        stack_free: 1_910,
        tracking_error: 0.0012,
        rx_lost_host: 0,
        rx_lost_bus: 0,
    }));
    let mut buf = [0u8; cdpr_link::MAX_FRAME];
    let t0 = board.cycles();
    let n = cdpr_link::encode(&tel, &mut buf).map_or(0, |f| f.len());
    let telc = board.cycles().wrapping_sub(t0);
    let t0 = board.cycles();
    let crc = black_box(cdpr_link::crc16(black_box(&buf[..n])));
    let crcc = board.cycles().wrapping_sub(t0);
    black_box(crc);

    let sample = PlanSample {
        pose: Vector3::new(0.2, -0.1, 0.0),
        velocity: Vector3::new(0.01, 0.05, 0.0),
        acceleration: Vector3::new(-0.007, 0.001, 0.0),
    };
    let chunk =
        ToFirmware::Samples { first: 64, samples: SampleChunk::new(&[sample; 3]).unwrap_or_else(|| unreachable!()) };
    let mut frame = [0u8; cdpr_link::MAX_FRAME];
    let m = cdpr_link::encode(black_box(&chunk), &mut frame).map_or(0, |f| f.len());
    let mut decoder = cdpr_link::FirmwareDecoder::new();
    let t0 = board.cycles();
    let mut ok = 0;
    for &b in black_box(&frame[..m]) {
        if let Some(Ok(msg)) = decoder.push(b) {
            ok += u32::from(black_box(msg) == chunk);
        }
    }
    let chunkc = board.cycles().wrapping_sub(t0);
    report(
        &mut board,
        &[
            (b"tel", telc),
            (b"tel_bytes", n as u32),
            (b"crc", crcc),
            (b"chunk", chunkc),
            (b"chunk_bytes", m as u32),
            (b"ok", ok),
        ],
    )
}
