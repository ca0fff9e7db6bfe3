//! `calibrate load`: each servo's load-to-tension gain, offset, friction and back-EMF from holds with a
//! known weight and steady sweeps (`cdpr_core::session::load`, the procedure `simulate --calibrate`
//! runs too), guided, written into the robot file.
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
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::load::{LoadError, LoadPlan, calibrate_load};
use clap::Args;
use serde::Serialize;

use super::{BusTarget, today, write_robot};
use crate::args::robot as robot_arg;
use crate::exit;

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
    if !(a.weight > 0.0 && a.weight.is_finite() && a.weight <= 10.0) {
        return Err(exit::coded(
            exit::USAGE,
            format!("--weight {} must be a mass in kg, above 0 and at most 10", a.weight),
        ));
    }
    let loaded = robot_arg::load(a.robot.as_deref())?;
    let robot = loaded.robot.clone();
    let mut rig = a.bus.open(&loaded)?;
    let nominal = TensionSensor::nominal(&robot);
    let plan = LoadPlan::seed(a.weight);
    // Closed loop on the sensed tensions: the holds circle anyway, and open loop would leave a cable
    // near slack at a corner of the frame on a geometry not yet calibrated.
    let fitted = super::with_station(&mut rig, &loaded, ControlKind::Hybrid, nominal, |st| {
        calibrate_load(st, &robot, &nominal, &plan).map_err(|e| match e {
            LoadError::Station(s) => anyhow::Error::new(s),
            LoadError::Slack { .. } => exit::coded(exit::SAFETY, format!("load calibration: {e}")),
            e => exit::coded(exit::REFUSED, format!("load calibration: {e}")),
        })
    })?;
    let truth = rig.probe.as_ref().and_then(|p| p.true_calibration());
    let sensor = fitted.sensor;
    let results: Vec<ServoResult> = (0..4)
        .map(|i| ServoResult {
            servo: i as u8 + 1,
            newton_per_count: sensor.servos[i].newton_per_count,
            offset_n: sensor.servos[i].offset,
            friction_n: sensor.servos[i].friction,
            nominal_newton_per_count: nominal.servos[i].newton_per_count,
            plant_newton_per_count: truth.as_ref().and_then(|t| t.get(i)).map(|t| t.newton_per_count),
            back_emf_counts_per_step_s: sensor.servos[i].back_emf,
            nominal_back_emf: nominal.servos[i].back_emf,
            plant_back_emf: truth.as_ref().and_then(|t| t.get(i)).map(|t| t.back_emf),
        })
        .collect();
    let mut d = loaded.description.clone();
    d.set_sensor(&sensor);
    let record = CalibrationRecord {
        method: format!(
            "holds with {} kg at {} poses and {} pretension levels, sweeps at {} mm/s",
            a.weight,
            plan.poses.len(),
            plan.levels.len(),
            plan.sweep_speeds.iter().map(|v| format!("{:.0}", v * 1e3)).collect::<Vec<_>>().join(" and ")
        ),
        date: today(),
        residual_rms_mm: None,
        holdout_error_mm: None,
        samples: Some(fitted.holds.len()),
    };
    d.calibration.get_or_insert_with(Default::default).load = Some(record);
    write_robot(&d, &a.out).with_context(|| format!("writing {}", a.out.display()))?;
    if a.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({ "servos": results, "holds": fitted.holds.len(), "sweeps": fitted.sweeps.len(), "out": a.out })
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
