//! The seed paper's circle (eq. 7) on the built-in robots: cable lengths, closed-form tensions, winch
//! steps and wrench feasibility at Table 4's angles.
//!
//! `cargo run --release -p cdpr-core --example seed_circle`

use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::SVector;
use cdpr_core::tension::{Choice, closed_form, exact};
use cdpr_core::workspace::{WrenchBox, feasibility};
use cdpr_core::{PlanarPose, seed};

fn main() {
    let required = WrenchBox::symmetric::<PlanarPose>(2.0, 0.0);
    for (name, robot) in
        [("seed (crossed wiring)", seed::robot()), ("seed-literal (Table 3 as printed)", seed::literal())]
    {
        println!("{name}: circle R = 350 mm about (-125, -110) mm, phi = 0, disturbance box +-2 N");
        println!(
            "  s[deg]   L1..L4 [mm]                         CF tensions [N]              steps (cable 1)  +-2 N feasible"
        );
        for s in [0.0f64, 72.0, 144.0, 216.0, 288.0] {
            let pose = seed::circle_pose(s.to_radians());
            let k = match inverse(&robot, &pose) {
                Ok(k) => k,
                Err(e) => {
                    println!("  {s:6.0}   {e}");
                    continue;
                }
            };
            let cf = closed_form(&k.structure, &SVector::zeros(), robot.limits());
            let ex = exact(&k.structure, &SVector::zeros(), robot.limits(), Choice::ClampedClosedForm);
            let steps = robot.cable(0).winch.steps(0, k.lengths[0]);
            let f = feasibility(&robot, &k, &required);
            let l = k.lengths * 1e3;
            let t = cf.tensions;
            println!(
                "  {s:6.0}   {:8.3} {:8.3} {:8.3} {:8.3}   {:6.2} {:6.2} {:6.2} {:6.2} {:>12}  {:>6} {} (margin {:.2} N)",
                l[0],
                l[1],
                l[2],
                l[3],
                t[0],
                t[1],
                t[2],
                t[3],
                steps.map_or_else(|e| e.to_string(), |s| s.to_string()),
                f.feasible,
                match ex {
                    Ok(r) => format!("{:?}", r.status),
                    Err(e) => e.to_string(),
                },
                f.margin,
            );
        }
    }
}
