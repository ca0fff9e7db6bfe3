//! Cycles of one whole control cycle (`Cycle::step`) on the ATmega2560, hybrid and position control, on
//! the seed robot in f32 at 50 Hz along the seed circle, with readings a servo would give there (the
//! winch steps of the planned rest lengths, the loads of the planned tensions). Prints
//! `hybrid_p50=.. hybrid_max=.. position_p50=.. position_max=..` (cycles), then spins.
#![no_std]
#![no_main]

mod common;

use core::hint::black_box;
use core::mem::MaybeUninit;

use cdpr_core_f32::SeedRobot;
use cdpr_core_f32::control::ControlKind;
use cdpr_core_f32::cycle::{Cycle, CycleConfig, Reading, SetPoint};
use cdpr_core_f32::nalgebra::SVector;
use cdpr_core_f32::sensing::TensionSensor;
use cdpr_firmware::Board;
use cdpr_fw_mega::Mega;
use common::report;

const STEPS: usize = 16;
const PERIOD: f32 = 0.02;

static mut ROBOT: MaybeUninit<SeedRobot> = MaybeUninit::uninit();
static mut CYCLE: MaybeUninit<Cycle<3, 4>> = MaybeUninit::uninit();

#[inline(never)]
fn run(board: &Mega, kind: ControlKind) -> (u32, u32) {
    // The robot and the cycle live in statics, as in the firmware: on the 8 KB stack beside the
    // cycle's own frames they would not fit.
    let slot = (&raw mut ROBOT).cast::<SeedRobot>();
    // SAFETY: the benchmark runs once per kind, from main only; the slot is written before it is read.
    let robot: &SeedRobot = unsafe {
        slot.write(cdpr_core_f32::seed::robot());
        &*slot
    };
    let sensor = TensionSensor::nominal(robot);
    let config = CycleConfig::new(kind, PERIOD);
    let start = cdpr_core_f32::seed::circle_pose(0.0);
    let Ok(fresh) = Cycle::new(robot, config, sensor, start) else { return (0, 0) };
    let slot = (&raw mut CYCLE).cast::<Cycle<3, 4>>();
    // SAFETY: as for the robot.
    let cycle = unsafe {
        slot.write(fresh);
        &mut *slot
    };
    let mut took = [0u32; STEPS];
    for (k, slot) in took.iter_mut().enumerate() {
        // 0.1 m/s along the circle of radius 0.35 m: 2 mm per cycle.
        let s = k as f32 * 0.1 * PERIOD / cdpr_core_f32::seed::CIRCLE_RADIUS;
        let pose = cdpr_core_f32::seed::circle_pose(s);
        let readings = readings_at(robot, &sensor, &pose);
        let set = SetPoint::still(pose);
        let t0 = board.cycles();
        let out = step(cycle, robot, black_box(k as f32 * PERIOD), black_box(&set), black_box(&readings));
        *slot = board.cycles().wrapping_sub(t0);
        let _ = black_box(out);
    }
    took.sort_unstable();
    (took[STEPS / 2], took[STEPS - 1])
}

/// One cycle, out of line: inlined into the loop, the whole cycle becomes one function too large for
/// the AVR's relative branches.
#[inline(never)]
fn step(
    cycle: &mut Cycle<3, 4>,
    robot: &SeedRobot,
    t: f32,
    set: &SetPoint<3>,
    readings: &[Reading; 4],
) -> cdpr_core_f32::cycle::Output<3, 4> {
    cycle.step(robot, t, set, readings)
}

/// What the servos would report with the platform at `pose` under its planned tensions.
#[inline(never)]
fn readings_at(robot: &SeedRobot, sensor: &TensionSensor<4>, pose: &SVector<f32, 3>) -> [Reading; 4] {
    let Ok(k) = cdpr_core_f32::kinematics::inverse(robot, pose) else { return [Reading::default(); 4] };
    let w = SVector::<f32, 3>::new(0.0, 0.0, 0.0);
    let f = cdpr_core_f32::tension::closed_form(&k.structure, &w, robot.limits()).tensions;
    let rest = cdpr_core_f32::stretch::rest_lengths(robot, &k.lengths, &f);
    core::array::from_fn(|i| {
        let position = robot.cable(i).winch.steps(i, rest[i]).unwrap_or(0);
        let load = (f[i] / sensor.servos[i].newton_per_count) as i32;
        Reading { position, speed: 0, load, status: 0, goal: position }
    })
}

#[avr_device::entry]
fn main() -> ! {
    let mut board = Mega::take();
    let (h50, hmax) = run(&board, ControlKind::Hybrid);
    let (p50, pmax) = run(&board, ControlKind::Position);
    report(&mut board, &[(b"hybrid_p50", h50), (b"hybrid_max", hmax), (b"position_p50", p50), (b"position_max", pmax)])
}
