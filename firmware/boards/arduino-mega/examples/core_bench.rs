//! Where the control cycle's time goes on the ATmega2560: cycles of inverse kinematics, forward
//! kinematics from a warm start, the closed-form tension distribution and one tension estimate, on
//! the seed robot in f32. Prints `ik=.. fk=.. fk_iter=.. td=.. sin=.. sqrt=..` (cycles), then spins.
#![no_std]
#![no_main]

mod common;

use core::hint::black_box;

use cdpr_core_f32::nalgebra::SVector;
use cdpr_firmware::Board;
use cdpr_fw_mega::Mega;
use common::report;

#[avr_device::entry]
fn main() -> ! {
    let mut board = Mega::take();
    let robot = cdpr_core_f32::seed::robot();
    let pose = black_box(SVector::<f32, 3>::new(0.1, -0.05, 0.01));
    let t0 = board.cycles();
    let k = cdpr_core_f32::kinematics::inverse(&robot, &pose);
    let ik = board.cycles().wrapping_sub(t0);
    let steps: [i32; 4] =
        core::array::from_fn(|i| robot.cable(i).winch.steps(i, k.as_ref().map_or(1.0, |k| k.lengths[i])).unwrap_or(0));
    let guess = black_box(SVector::<f32, 3>::new(0.101, -0.051, 0.011));
    let settings = cdpr_core_f32::fk::FkSettings { max_iterations: 20, step_tolerance: 1e-6, ..Default::default() };
    let t0 = board.cycles();
    let fk = cdpr_core_f32::fk::pose_from_encoders(&robot, &steps, &SVector::zeros(), &guess, &settings);
    let fkc = board.cycles().wrapping_sub(t0);
    let iters = fk.map_or(999, |r| r.iterations);
    let t0 = board.cycles();
    let td = k.as_ref().ok().map(|k| {
        cdpr_core_f32::tension::closed_form(&k.structure, &SVector::<f32, 3>::new(0.0, -0.98, 0.0), robot.limits())
    });
    let tdc = board.cycles().wrapping_sub(t0);
    black_box(td);
    let t0 = board.cycles();
    let s = black_box(libm::sinf(black_box(0.3)));
    let sinc = board.cycles().wrapping_sub(t0);
    let t0 = board.cycles();
    let q = black_box(libm::sqrtf(black_box(0.3)));
    let sqrtc = board.cycles().wrapping_sub(t0);
    black_box((s, q));
    report(
        &mut board,
        &[(b"ik", ik), (b"fk", fkc), (b"fk_iter", iters), (b"td", tdc), (b"sin", sinc), (b"sqrt", sqrtc)],
    )
}
