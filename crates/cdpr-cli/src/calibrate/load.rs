//! `calibrate load`: each servo's load-to-tension gain, offset and friction from static holds with a
//! known weight (`cdpr_core::sensing::fit`), guided, written into the robot file.
//!
//! The platform holds still under tension control at 3 x 3 poses over the middle of the workspace, at
//! two pretension levels, with nothing hung on it and with the known weight pulling along +x and along
//! +y over a pulley at the frame's edge (prompted on hardware, applied by the simulator with `--mock`).
//! During each hold it circles the pose by 2 mm every two seconds, so that every winch moves both ways
//! equally often and friction, stiction and back-EMF cancel in the mean of the loads. Then steady
//! sweeps through the middle pose, both ways along x and y at 10 and 25 mm/s, add moving holds, whose
//! loads carry each servo's friction (flipping with the direction) and back-EMF (growing with the
//! speed). The statics `A F + w = 0` of all holds fix the gains' ratios, the weight their scale, and
//! the sweeps the friction and the back-EMF.

use std::path::PathBuf;

use anyhow::Context as _;
use cdpr_core::control::ControlKind;
use cdpr_core::description::CalibrationRecord;
use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::{Hold, TensionSensor, fit, fit_motion};
use clap::Args;
use serde::Serialize;

use super::station::{Prompt, Station};
use super::{BusTarget, locate, today, write_robot};
use crate::exit;
use crate::robot_arg;

/// `calibrate load` options.
#[derive(Args, Debug)]
pub struct LoadArgs {
    #[command(flatten)]
    pub bus: BusTarget,
    /// The known weight, kg, hung over a pulley at the frame's edge (e.g. 0.5: 4.9 N).
    #[arg(long)]
    pub weight: f64,
    /// Robot before calibration: `seed` (default), `seed-literal` or a description file.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<String>,
    /// Write the calibrated robot file here.
    #[arg(long, value_name = "FILE.toml")]
    pub out: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct ServoResult {
    servo: u8,
    newton_per_count: f64,
    offset_n: f64,
    friction_n: f64,
    nominal_newton_per_count: f64,
    /// With --mock: the simulated servo's true gain (the simulator's truth, for judging the fit).
    plant_newton_per_count: Option<f64>,
    back_emf_counts_per_step_s: f64,
    nominal_back_emf: f64,
    /// With --mock: the simulated servo's true back-EMF.
    plant_back_emf: Option<f64>,
}

/// Runs `calibrate load`.
pub fn run(a: &LoadArgs) -> anyhow::Result<u8> {
    if !(a.weight > 0.0 && a.weight.is_finite()) {
        return Err(exit::coded(exit::USAGE, format!("--weight {} must be a positive mass in kg", a.weight)));
    }
    let loaded = robot_arg::load(a.robot.as_deref())?;
    let robot = loaded.robot.clone();
    let mut rig = a.bus.open(&loaded)?;
    let interrupts = crate::signals::install()?;
    let start = locate(&mut rig, &robot)?;
    let nominal = TensionSensor::nominal(&robot);
    let force = a.weight * 9.81;
    let prompt = rig.probe.is_none().then(Prompt::new);
    let mut holds = Vec::new();
    let mut moving = Vec::new();
    // The holds circle the pose, so the drums turn: 3.5 N keeps the estimate clear of slack.
    // Closed loop: the holds circle anyway, and open loop would leave a cable near slack at a corner.
    let mut st = Station::new(&mut rig, &robot, ControlKind::Hybrid, 3.5, nominal, start, &interrupts)?;
    for level in [0.55, 0.75] {
        st.set_level(level)?;
        for xy in cdpr_core::seed::LOAD_HOLD_POSES {
            let pose = SVector::from([xy[0], xy[1], 0.0]);
            for dir in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]] {
                let w = SVector::from([dir[0] * force, dir[1] * force, 0.0]);
                let applied = [w[0], w[1]];
                if !st.apply_force(applied) {
                    // On hardware the user hangs (or removes) the weight while the robot holds.
                    let what = match dir {
                        [0.0, 0.0] => "remove the weight".to_string(),
                        [1.0, _] => format!("hang {} kg pulling along +x", a.weight),
                        _ => format!("hang {} kg pulling along +y", a.weight),
                    };
                    eprintln!("cdpr-cli: at ({:.0}, {:.0}) mm: {what}, then press Enter", xy[0] * 1e3, xy[1] * 1e3);
                    let p = prompt.as_ref().expect("a prompt on hardware");
                    st.hold_until(|| p.poll().is_some())?;
                }
                // Plan for the known load so the hold stays where it is meant to be.
                st.move_to(pose, w, 0.5)?;
                let avg = st.hold(pose, w, 4.0, Some((0.002, 2.0)))?;
                // Averaged over the hold, every cable must have carried a clear tension.
                if avg.tensions.min() < 1.0 {
                    return Err(exit::coded(
                        exit::SAFETY,
                        format!("a cable went slack during the hold at ({:.0}, {:.0}) mm", xy[0] * 1e3, xy[1] * 1e3),
                    ));
                }
                let kin = inverse(&robot, &pose).map_err(|e| anyhow::anyhow!("hold pose: {e}"))?;
                // Averaged over motion both ways: no friction side to fit (approach 0).
                holds.push(Hold {
                    structure: kin.structure,
                    wrench: w,
                    loads: avg.loads,
                    approach: [0.0; 4],
                    speeds: [0.0; 4],
                });
            }
        }
        // Moving holds: steady sweeps through the middle pose, both ways along x and y, at two speeds,
        // with nothing hung on. Friction flips with the direction at any speed; the back-EMF grows with
        // the speed: the two speeds tell them apart.
        st.apply_force([0.0, 0.0]);
        let mid = cdpr_core::seed::LOAD_HOLD_POSES[4];
        let centre = SVector::from([mid[0], mid[1], 0.0]);
        let kin = inverse(&robot, &centre).map_err(|e| anyhow::anyhow!("sweep pose: {e}"))?;
        for speed in [0.01, 0.025] {
            for axis in [SVector::from([0.05, 0.0, 0.0]), SVector::from([0.0, 0.05, 0.0])] {
                for sense in [1.0, -1.0] {
                    let avg = st.sweep(centre - axis * sense, centre + axis * sense, speed, SVector::zeros())?;
                    let approach = std::array::from_fn(|i| {
                        // Winding in when the speed's sign, times the winch's sense, says so.
                        let winding = -(robot.cable(i).winch.direction as f64);
                        let v = avg.speeds[i] * winding;
                        if v.abs() < 5.0 { 0.0 } else { v.signum() }
                    });
                    moving.push(Hold {
                        structure: kin.structure,
                        wrench: SVector::zeros(),
                        loads: avg.loads,
                        approach,
                        speeds: avg.speeds,
                    });
                }
            }
        }
        st.apply_force([0.0, 0.0]);
    }
    st.set_level(1.0)?;
    let truth = rig.probe.as_ref().and_then(|p| p.true_calibration());
    let fitted = fit(&holds, &nominal, 1e3)
        .and_then(|still| fit_motion(&moving, &still))
        .map_err(|e| exit::coded(exit::REFUSED, format!("load calibration: {e}")))?;
    let results: Vec<ServoResult> = (0..4)
        .map(|i| ServoResult {
            servo: i as u8 + 1,
            newton_per_count: fitted.servos[i].newton_per_count,
            offset_n: fitted.servos[i].offset,
            friction_n: fitted.servos[i].friction,
            nominal_newton_per_count: nominal.servos[i].newton_per_count,
            plant_newton_per_count: truth.map(|t| t[i].newton_per_count),
            back_emf_counts_per_step_s: fitted.servos[i].back_emf,
            nominal_back_emf: nominal.servos[i].back_emf,
            plant_back_emf: truth.map(|t| t[i].back_emf),
        })
        .collect();
    let mut d = loaded.description.clone();
    d.set_sensor(&fitted);
    let record = CalibrationRecord {
        method: format!("holds with {} kg at 9 poses and 2 pretension levels, sweeps at 10 and 25 mm/s", a.weight),
        date: today(),
        residual_rms_mm: None,
        holdout_error_mm: None,
        samples: Some(holds.len()),
    };
    d.calibration.get_or_insert_with(Default::default).load = Some(record);
    write_robot(&d, &a.out).with_context(|| format!("writing {}", a.out.display()))?;
    if a.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({ "servos": results, "holds": holds.len(), "out": a.out })
            )?
        );
    } else {
        outln!("servo  N/count    (nominal)   offset N  friction N  back-EMF counts/(step/s) (nominal)");
        for r in &results {
            outln!(
                "{:5}  {:9.5}  ({:9.5})  {:8.3}  {:10.3}  {:8.4} ({:.4})",
                r.servo,
                r.newton_per_count,
                r.nominal_newton_per_count,
                r.offset_n,
                r.friction_n,
                r.back_emf_counts_per_step_s,
                r.nominal_back_emf
            );
        }
        outln!("written to {}", a.out.display());
    }
    Ok(exit::OK)
}
