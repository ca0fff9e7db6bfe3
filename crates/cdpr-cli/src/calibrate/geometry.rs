//! `calibrate geometry`: anchors, drum scales and length offsets from encoder readings, either at the
//! printed sheet's known targets (`--sheet`) or at free poses the robot visits by itself from a known
//! home (`--self N`), fitted by `cdpr_core::calibration::fit` and written as a robot file.
//!
//! Each sample is taken with the platform still and every cable taut under tension control at a low
//! set tension; the fit stretches each encoder length by the estimated tension. With `--mock` the user
//! placing the platform on a target is simulated: the platform ends up a random `--placement-error-mm`
//! (and `--placement-error-mrad`) from it, as a careful eye leaves it.

use std::path::PathBuf;

use anyhow::Context as _;
use cdpr_core::calibration::{FitOptions, Frame, Sample, consistency_rms, fit};
use cdpr_core::control::ControlKind;
use cdpr_core::description::{CalibrationRecord, Description};
use cdpr_core::nalgebra::SVector;
use cdpr_core::session::station::Averages;
use cdpr_sim::Rng;
use clap::Args;

use super::prompt::Prompt;
use super::{BusStation, BusTarget, targets, today, write_robot};
use crate::args::robot as robot_arg;
use crate::exit;

/// `calibrate geometry` options.
#[derive(Args, Debug)]
pub struct GeometryArgs {
    #[command(flatten)]
    pub bus: BusTarget,
    /// Known points: the printed sheet's targets as columns x rows (its coordinates from `--targets`,
    /// else the grid `calibrate sheet` draws for the robot).
    #[arg(long, value_name = "NxM", value_parser = targets::parse_grid, conflicts_with = "self_poses", required_unless_present = "self_poses")]
    pub sheet: Option<(usize, usize)>,
    /// The targets' coordinates as written by `calibrate sheet` (x_mm,y_mm).
    #[arg(long, value_name = "FILE.csv", requires = "sheet")]
    pub targets: Option<PathBuf>,
    /// Self-calibration: visit N free poses from the known home pose (`--home`).
    #[arg(long = "self", value_name = "N")]
    pub self_poses: Option<usize>,
    /// With --sheet: free poses the robot also visits by itself (unknown poses; they tie the targets
    /// together through the encoders).
    #[arg(long, default_value_t = 50, requires = "sheet")]
    pub free: usize,
    /// The home pose the robot was homed at (`home --pose`), X,Y[,PHI]; with --mock, the start.
    #[arg(long, value_name = "X,Y[,PHI]", value_parser = crate::args::parse::pose, allow_hyphen_values = true)]
    pub home: Option<SVector<f64, 3>>,
    /// Robot before calibration: `seed` (default), `seed-literal` or a description file.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<String>,
    /// Write the calibrated robot file here.
    #[arg(long, value_name = "FILE.toml")]
    pub out: PathBuf,
    /// With --mock: the simulated placement error on a target, mm (radius, uniform in the disc).
    #[arg(long, default_value_t = 0.3)]
    pub placement_error_mm: f64,
    /// With --mock: the simulated placement error of the orientation, mrad (uniform in +-this).
    #[arg(long, default_value_t = 4.0)]
    pub placement_error_mrad: f64,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Every HOLD_OUT-th sample of a free pose is held out of the guard's trial fit (a fifth).
const HOLD_OUT: usize = 5;

/// The set tension of the samples: half the limits about their mean (about 5 N on the seed): every
/// cable taut, the stretch small.
const TENSION_LEVEL: f64 = 0.65;

/// Runs `calibrate geometry`.
pub fn run(a: &GeometryArgs) -> anyhow::Result<u8> {
    for (name, v) in
        [("--placement-error-mm", a.placement_error_mm), ("--placement-error-mrad", a.placement_error_mrad)]
    {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(exit::coded(exit::USAGE, format!("{name} {v} must be finite and >= 0")));
        }
    }
    // 16 samples take part in a fit at least (`cdpr_core::calibration`); the guard's trial fit holds a
    // fifth of the free poses out: 18 poses and home leave 16.
    if a.self_poses.is_some_and(|n| !(18..=500).contains(&n)) {
        return Err(exit::coded(
            exit::USAGE,
            "--self N takes 18 to 500 poses (a fit needs 16 samples after a fifth of the poses are held out for its check)",
        ));
    }
    let loaded = robot_arg::load(a.robot.as_deref())?;
    let robot = loaded.robot.clone();
    let mut rig = a.bus.open(&loaded)?;
    let simulated = rig.probe.is_some();
    let home_default = a.bus.start_pose(&loaded);
    let seed = a.bus.sim.seed;
    // Closed on the sensed tensions while moving (open loop on a geometry not yet calibrated leaves some
    // cables newtons below plan), frozen for each sample so that the drums stand still.
    let (samples, frame, method) =
        super::with_station(&mut rig, &loaded, ControlKind::Hybrid, loaded.sensor_or_nominal(), |st| {
            let start = st.pose;
            st.set_level(TENSION_LEVEL, 3.0)?;
            let mut rng = Rng::new(seed ^ 0x5EED_CA1B);
            let mut samples: Vec<Sample<4>> = Vec::new();
            let (frame, method) = match (a.sheet, a.self_poses) {
                (Some(grid), _) => {
                    let pts = match &a.targets {
                        Some(p) => targets::read_csv(p)?,
                        None => targets::grid(&robot, grid)?,
                    };
                    let prompt = (!simulated).then(Prompt::new);
                    for (k, p) in pts.iter().enumerate() {
                        let target = SVector::from([p[0], p[1], 0.0]);
                        st.move_to(target, SVector::zeros(), 0.3)?;
                        if simulated {
                            place(st, &target, a.placement_error_mm * 1e-3, a.placement_error_mrad * 1e-3, &mut rng)?;
                        } else {
                            jog(st, k, &target, prompt.as_ref().expect("a prompt on hardware"))?;
                        }
                        let avg = st.hold(st.pose, SVector::zeros(), 0.5, None)?;
                        samples.push(take(&avg, Some(target))?);
                        eprintln!("cdpr-cli: target {} of {} sampled", k + 1, pts.len());
                    }
                    visit_free(st, &robot, a.free, &mut rng, &mut samples)?;
                    (Frame::KnownPoints, format!("sheet {}x{} + {} free", grid.0, grid.1, a.free))
                }
                (None, Some(n)) => {
                    let home = a.home.unwrap_or(home_default);
                    // The first sample is at home, whose pose is known; then N poses over the sheet's square.
                    st.move_to(start, SVector::zeros(), 0.5)?;
                    let avg = st.hold(start, SVector::zeros(), 0.5, None)?;
                    samples.push(take(&avg, None)?);
                    visit_free(st, &robot, n, &mut rng, &mut samples)?;
                    (Frame::Home(home), format!("self {n}"))
                }
                _ => unreachable!("clap requires --sheet or --self"),
            };
            st.move_to(start, SVector::zeros(), 0.2)?;
            Ok((samples, frame, method))
        })?;

    let mut options = FitOptions::new(frame);
    if simulated {
        options.placement_sigma = (a.placement_error_mm * 1e-3).max(1e-5);
        options.rotation_sigma = (a.placement_error_mrad * 1e-3).max(1e-4);
    }
    let refused =
        |e: cdpr_core::calibration::CalibrationError| exit::coded(exit::REFUSED, format!("geometry calibration: {e}"));
    // The guard: every HOLD_OUT-th free pose is held out of a trial fit, which must explain them
    // better than the file it started from (`consistency_rms`: their poses are unknown, but four
    // cables over-determine each). Then the file is fitted on every sample, as it is written.
    // (A known point held out instead judges the frame too, but one target's 0.3 mm placement error
    // outweighs the geometry's own error near the sheet's centre: it refused 2 of 12 sheet
    // calibrations that halve the circle's error.)
    let held: Vec<usize> =
        (0..samples.len()).filter(|&k| k > 0 && samples[k].known.is_none() && k % HOLD_OUT == 0).collect();
    let kept: Vec<Sample<4>> = (0..samples.len()).filter(|k| !held.contains(k)).map(|k| samples[k]).collect();
    let out: Vec<Sample<4>> = held.iter().map(|&k| samples[k]).collect();
    let trial = fit(&robot, &kept, &options).map_err(|e| {
        exit::coded(
            exit::REFUSED,
            format!("geometry calibration, holding {} free poses out for the check: {e}", out.len()),
        )
    })?;
    let (before, after) = (consistency_rms(&robot, &out), consistency_rms(&trial.robot, &out));
    let guard =
        serde_json::json!({ "free_poses_held_out": out.len(), "before_mm": before * 1e3, "after_mm": after * 1e3 });
    if !(after <= before) {
        let msg = format!(
            "geometry calibration: the fit explains the {} free poses held out of it worse than {} does \
             ({:.4} mm of length residual rms against {:.4} mm): nothing written. Take more poses (--self, \
             --free), or keep {}",
            out.len(),
            loaded.name,
            after * 1e3,
            before * 1e3,
            loaded.name
        );
        if a.json {
            outln!(
                "{}",
                serde_json::to_string_pretty(
                    &serde_json::json!({ "outcome": "refused", "message": msg, "holdout": guard })
                )?
            );
        }
        return Err(exit::coded(exit::REFUSED, msg));
    }
    let fitted = fit(&robot, &samples, &options).map_err(refused)?;
    let r = &fitted.report;
    let mut d = Description::of(&fitted.robot, &format!("{} calibrated ({method})", loaded.name));
    d.platform = loaded.description.platform.clone();
    d.calibration = loaded.description.calibration.clone();
    if let Some(sensor) = &loaded.sensor {
        d.set_sensor(sensor);
    }
    d.calibration.get_or_insert_with(Default::default).geometry = Some(CalibrationRecord {
        method: method.clone(),
        date: today(),
        residual_rms_mm: Some(r.residual_rms.iter().map(|v| v * 1e3).collect()),
        holdout_error_mm: r.holdout_error_m.map(|v| v * 1e3),
        samples: Some(r.samples_used),
    });
    write_robot(&d, &a.out).with_context(|| format!("writing {}", a.out.display()))?;
    if a.json {
        let j = serde_json::json!({
            "method": method, "samples": samples.len(), "samples_used": r.samples_used,
            "residual_rms_mm": r.residual_rms.map(|v| v * 1e3), "condition": r.condition,
            "outliers": r.outliers, "outlier_threshold_mm": r.outlier_threshold_m * 1e3,
            "holdout_error_mm": r.holdout_error_m.map(|v| v * 1e3), "converged": r.converged,
            "anchor_std_mm": r.anchor_std.map(|a| [a[0] * 1e3, a[1] * 1e3]),
            "drum_scale": r.drum_scale, "drum_scale_std": r.drum_scale_std,
            "offset_mm": r.offset.map(|v| v * 1e3), "offset_std_mm": r.offset_std.map(|v| v * 1e3),
            "holdout": guard, "out": a.out,
        });
        outln!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        outln!(
            "geometry calibration ({method}): {} samples, {} used, condition {:.3e}",
            samples.len(),
            r.samples_used,
            r.condition
        );
        outln!("cable  residual rms mm  drum scale (std)        offset mm (std)   anchor std mm");
        for i in 0..4 {
            outln!(
                "{:5}  {:15.4}  {:+.5} ({:.5})  {:+8.3} ({:.3})  {:.2}, {:.2}",
                i + 1,
                r.residual_rms[i] * 1e3,
                r.drum_scale[i],
                r.drum_scale_std[i],
                r.offset[i] * 1e3,
                r.offset_std[i] * 1e3,
                r.anchor_std[i][0] * 1e3,
                r.anchor_std[i][1] * 1e3
            );
        }
        outln!("outliers rejected: {:?} (threshold {:.3} mm)", r.outliers, r.outlier_threshold_m * 1e3);
        outln!(
            "held out of a trial fit: {} free poses, length residual rms {:.4} mm with {}, {:.4} mm fitted without them",
            out.len(),
            before * 1e3,
            loaded.name,
            after * 1e3
        );
        outln!(
            "written to {} (judge it by trajectory error: `simulate circle --robot {}`)",
            a.out.display(),
            a.out.display()
        );
    }
    Ok(exit::OK)
}

/// Turns a hold's averages into a sample, checking that the platform was still (the drums turning
/// slower than 20 steps/s, 0.5 mm/s of cable) and every cable taut.
fn take(avg: &Averages<4>, known: Option<SVector<f64, 3>>) -> anyhow::Result<Sample<4>> {
    if avg.speed_max > 20 || avg.tension_min < 0.5 {
        return Err(exit::coded(
            exit::SAFETY,
            format!(
                "the platform was not still and taut for the sample (speed {} steps/s, tension {:.2} N); the servos hold it there (torque on)",
                avg.speed_max, avg.tension_min
            ),
        ));
    }
    Ok(Sample { steps: avg.steps.map(|s| s.round() as i32), tensions: avg.tensions, known })
}

/// Visits `n` free poses drawn uniformly over the wrench-feasible workspace (phi = 0; for +-4 N and
/// 50 mm inside its edge, where every cable keeps its tension at the low set tension despite the
/// geometry errors) and samples each: the fit is only as good as the poses it has seen, so they cover
/// where the robot works, not only the sheet.
fn visit_free(
    st: &mut BusStation<'_, '_>,
    robot: &cdpr_core::SeedRobot,
    n: usize,
    rng: &mut Rng,
    samples: &mut Vec<Sample<4>>,
) -> anyhow::Result<()> {
    let (lo, hi) = (robot.frame_min(), robot.frame_max());
    let required = cdpr_core::workspace::WrenchBox::symmetric::<cdpr_core::PlanarPose>(4.0, 0.0);
    let inside = |p: &SVector<f64, 3>| {
        (0..8).all(|j| {
            let a = j as f64 * std::f64::consts::FRAC_PI_4;
            let q = p + SVector::from([0.05 * a.cos(), 0.05 * a.sin(), 0.0]);
            cdpr_core::kinematics::inverse(robot, &q).is_ok_and(|k| {
                cdpr_core::workspace::feasibility(robot, &k, &required).feasible
                    && (0..4).all(|i| (robot.cable(i).length_min..=robot.cable(i).length_max).contains(&k.lengths[i]))
            })
        })
    };
    for k in 0..n {
        let mut pose = SVector::from([rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), 0.0]);
        while !inside(&pose) {
            pose = SVector::from([rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), 0.0]);
        }
        st.move_to(pose, SVector::zeros(), 0.3)?;
        let avg = st.hold(pose, SVector::zeros(), 0.3, None)?;
        samples.push(take(&avg, None)?);
        if (k + 1) % 10 == 0 {
            eprintln!("cdpr-cli: {} of {n} free poses sampled", k + 1);
        }
    }
    Ok(())
}

/// The simulated user puts the platform on `target` within the stated error: they look at the real
/// platform (the simulator's true pose, as an eye sees it) and nudge the set pose until it sits there.
fn place(
    st: &mut BusStation<'_, '_>,
    target: &SVector<f64, 3>,
    error: f64,
    rot: f64,
    rng: &mut Rng,
) -> anyhow::Result<()> {
    let (r, a) = (error * rng.uniform().sqrt(), rng.range(0.0, 2.0 * std::f64::consts::PI));
    let aim = target + SVector::from([r * a.cos(), r * a.sin(), rng.range(-rot, rot)]);
    for _ in 0..8 {
        let Some(now) = st.shell().truth().map(|t| t.pose) else { break };
        let miss = aim - now;
        if miss.fixed_rows::<2>(0).norm() < 2e-5 && miss[2].abs() < 2e-4 {
            break;
        }
        let to = st.pose + miss;
        st.move_to(to, SVector::zeros(), 0.3)?;
    }
    Ok(())
}

/// On hardware the user jogs the platform onto the target from the keyboard: `dx dy [dphi]` in mm
/// (and mrad) moves it, an empty line takes the sample. The hold stays supervised meanwhile.
fn jog(st: &mut BusStation<'_, '_>, k: usize, target: &SVector<f64, 3>, prompt: &Prompt) -> anyhow::Result<()> {
    eprintln!(
        "cdpr-cli: target {} at ({:.1}, {:.1}) mm: type `dx dy [dphi]` (mm, mrad) to jog, Enter alone when the \
         platform's centre is on the target",
        k + 1,
        target[0] * 1e3,
        target[1] * 1e3
    );
    loop {
        let mut line = None;
        st.hold_until(|_| {
            line = prompt.poll();
            line.is_some()
        })?;
        let text = line.unwrap_or_default();
        let v: Vec<f64> = text.split_whitespace().filter_map(|t| t.parse::<f64>().ok()).collect();
        match v.as_slice() {
            [] => return Ok(()),
            [dx, dy] | [dx, dy, _] if v.iter().all(|x| x.is_finite() && x.abs() <= 20.0) => {
                let dphi = v.get(2).copied().unwrap_or(0.0) * 1e-3;
                let to = st.pose + SVector::from([dx * 1e-3, dy * 1e-3, dphi]);
                st.move_to(to, SVector::zeros(), 0.2)?;
            }
            _ => eprintln!("cdpr-cli: expected `dx dy [dphi]` in mm and mrad (each at most 20), or Enter"),
        }
    }
}
