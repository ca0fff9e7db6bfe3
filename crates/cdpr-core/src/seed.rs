//! The built-in robots of the seed paper (Xin, Wang, Yang 2022): Tables 1 and 3, and its circle (eq. 7).
//!
//! Two wirings are bundled:
//! - [`robot`] (`seed`): the crossed wiring b1 = (50, 50) mm on A1, b2 = (50, -50) on A2,
//!   b3 = (-50, -50) on A3, b4 = (-50, 50) on A4. Table 3 taken literally loses wrench closure on the
//!   paper's own circle for s between about 131 and 316 degrees (no positive tensions balance the platform
//!   there), while the paper reports feasible tensions all round; of the 24 corner-to-anchor wirings, this
//!   one keeps closure on the whole circle with the best tension factor (0.28), so it is what the paper's
//!   simulation must have used in effect (cdpr-math.md section 4). Cables 1-2 and 3-4 cross near the
//!   platform and must run at different heights.
//! - [`literal`] (`seed-literal`): Table 3 as printed, each corner on its nearest anchor, because it is
//!   what a reader of the paper tries first.
//!
//! Values the paper does not give are assumptions, each stated here:
//! - tension limits 1 N to 20 N: those of the reference values in cdpr-math.md. The SM30's 3 N m on a
//!   16 mm drum radius stalls at about 190 N and its rated 0.98 N m gives about 60 N, so 20 N leaves a
//!   safety factor of 3 on the rated torque;
//! - EA = 10 kN for the 2.5 m steel wire (0.5 mm wire ropes measure 8-25 kN);
//! - cable diameter 0.5 mm and lead-screw pitch 1 mm (the pitch must exceed the cable diameter);
//! - lengths 0.25 m to 1.85 m, centred on the winch zero so that the range fits the servo's
//!   +-32767-step multi-turn register (1.6 m is 64 200 steps on the 32 mm drum);
//! - exit points are the Table 3 points themselves (no pulley radius), as in the paper's model.
use crate::Real;
use nalgebra::{SVector, Vector3};

use crate::SeedRobot;
use crate::robot::Cable;
use crate::winch::Winch;

/// Frame anchors A1..A4 of Table 3, m.
pub const ANCHORS: [[Real; 2]; 4] = [[0.590, -0.670], [0.670, 0.850], [-0.590, 0.430], [-0.940, -0.580]];
/// Platform size a = b of the simulation (section 4.1), m.
pub const PLATFORM_SIZE: Real = 0.100;
/// The platform's mass as the model knows it, kg: the 100 x 100 mm plate with a pen, rounded up
/// (acrylic 5 mm: 0.06 kg; a marker pen and its holder ~0.04 kg). The simulator's plant differs.
pub const PLATFORM_MASS: Real = 0.1;
/// The platform's inertia about z as the model knows it, kg m^2: a uniform plate, m (a^2 + b^2) / 12.
pub const PLATFORM_INERTIA: Real = PLATFORM_MASS * 2.0 * PLATFORM_SIZE * PLATFORM_SIZE / 12.0;
/// Static-hold poses of the load calibration, m (x, y; phi = 0): a 3 x 3 grid over the middle of the
/// seed workspace, where every cable carries a clear tension with a known weight hung on.
pub const LOAD_HOLD_POSES: [[Real; 2]; 9] = [
    [-0.30, -0.35],
    [-0.05, -0.35],
    [0.20, -0.35],
    [-0.30, -0.05],
    [-0.05, -0.05],
    [0.20, -0.05],
    [-0.30, 0.25],
    [-0.05, 0.25],
    [0.20, 0.25],
];
/// Circle of eq. 7: radius, m.
pub const CIRCLE_RADIUS: Real = 0.350;
/// Circle of eq. 7: centre (x', y'), m.
pub const CIRCLE_CENTRE: [Real; 2] = [-0.125, -0.110];

/// Attachments of the crossed wiring, m (platform frame).
pub const CROSSED_ATTACHMENTS: [[Real; 2]; 4] = [[0.05, 0.05], [0.05, -0.05], [-0.05, -0.05], [-0.05, 0.05]];
/// Attachments of Table 3 as printed, m (platform frame).
pub const LITERAL_ATTACHMENTS: [[Real; 2]; 4] = [[0.05, -0.05], [0.05, 0.05], [-0.05, 0.05], [-0.05, -0.05]];

/// The seed robot's winch: 32 mm drum on a 1 mm lead screw, 4096 steps per turn, zero at 1.05 m.
pub const WINCH: Winch = Winch {
    drum_diameter: 0.032,
    cable_diameter: 0.0005,
    pitch: 0.001,
    steps_per_rev: 4096,
    gear_ratio: 1.0,
    direction: 1,
    zero_offset: 0,
    reference_length: 1.05,
};

fn build(attachments: &[[Real; 2]; 4]) -> SeedRobot {
    let cables = core::array::from_fn(|i| Cable {
        anchor: Vector3::new(ANCHORS[i][0], ANCHORS[i][1], 0.0),
        attachment: Vector3::new(attachments[i][0], attachments[i][1], 0.0),
        pulley: None,
        f_min: 1.0,
        f_max: 20.0,
        length_min: 0.25,
        length_max: 1.85,
        ea: 10_000.0,
        winch: WINCH,
    });
    match SeedRobot::new(cables) {
        Ok(r) => r,
        // The constants above are valid; a failure here is a bug caught by the unit tests.
        Err(_) => unreachable!("the built-in seed robot is valid"),
    }
}

/// The seed robot with the crossed wiring (see the module docs).
pub fn robot() -> SeedRobot {
    build(&CROSSED_ATTACHMENTS)
}

/// The seed robot with Table 3's wiring taken literally.
pub fn literal() -> SeedRobot {
    build(&LITERAL_ATTACHMENTS)
}

/// The pose on the seed circle (eq. 7) at angle `s` (rad), with phi = 0.
pub fn circle_pose(s: Real) -> SVector<Real, 3> {
    SVector::from([
        CIRCLE_CENTRE[0] + CIRCLE_RADIUS * crate::math::cos(s),
        CIRCLE_CENTRE[1] + CIRCLE_RADIUS * crate::math::sin(s),
        0.0,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse;

    #[test]
    fn crossed_wiring_lengths_on_the_circle_match_the_reference() {
        // cdpr-math.md section 4 table, mm; asserted to 0.01 mm as issue 2 asks (the table has 3 decimals).
        let table = [
            (0.0, [686.531, 1084.493, 966.087, 1230.295]),
            (72.0, [1095.025, 929.557, 582.931, 1220.569]),
            (144.0, [1250.762, 1305.359, 406.264, 871.120]),
            (216.0, [1030.746, 1592.197, 806.574, 575.276]),
            (288.0, [621.994, 1486.227, 1060.840, 892.983]),
        ];
        let robot = robot();
        for (s, l) in table {
            let k = inverse(&robot, &circle_pose(Real::to_radians(s))).unwrap();
            for i in 0..4 {
                assert!((k.lengths[i] * 1e3 - l[i]).abs() < 0.01, "s = {s}, L{}", i + 1);
            }
        }
    }

    #[test]
    fn literal_wiring_lengths_at_144_match_the_reference() {
        let k = inverse(&literal(), &circle_pose(Real::to_radians(144.0))).unwrap();
        let expect = [1187.965, 1246.238, 313.361, 789.750];
        for i in 0..4 {
            assert!((k.lengths[i] * 1e3 - expect[i]).abs() < 0.01); // 3-decimal reference
        }
    }
}
