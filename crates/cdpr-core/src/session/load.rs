//! The load calibration's procedure (std): static holds with a known weight and steady sweeps at a
//! [`Station`], then the fit of each servo's gain, offset, friction and back-EMF
//! ([`crate::sensing::fit`], [`crate::sensing::fit_motion`]). `cdpr-cli calibrate load` runs it on the
//! servo bus (or its simulation), `cdpr-cli simulate --calibrate` on the in-process plant: one
//! procedure, so what the simulator exercises is what users run.
//!
//! The platform holds still under closed-loop tension control at each hold pose, at two pretension
//! levels, with nothing hung on it and with the known weight pulling along +x and along +y (over a
//! pulley at the frame's edge). During each hold it circles the pose by 2 mm every two seconds, so
//! that every winch moves both ways equally often and friction, stiction and back-EMF cancel in the
//! mean of the loads. Then steady sweeps through the middle pose, both ways along x and y at 10 and 25
//! mm/s, add moving holds, whose loads carry each servo's friction (flipping with the direction) and
//! back-EMF (growing with the speed). The statics `A F + w = 0` of all holds fix the gains' ratios, the
//! weight their scale, and the sweeps the friction and the back-EMF.

use crate::Real;
use std::vec::Vec;

use nalgebra::SVector;

use super::station::{LoadShell, Station, StationError};
use crate::kinematics::inverse;
use crate::pattern::MotionPattern;
use crate::robot::Robot;
use crate::sensing::{CalibrationError, Hold, TensionSensor, fit, fit_motion};

/// What the load calibration does (the defaults are what `calibrate load` runs).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadPlan {
    /// The known weight's force, N (0.5 kg: 4.9 N).
    pub force: Real,
    /// Hold positions (the first two pose coordinates), m.
    pub poses: Vec<[Real; 2]>,
    /// Pretension levels of the holds (scales of the robot's tension limits).
    pub levels: Vec<Real>,
    /// Smallest planned tension of the holds, N: the holds circle, so the drums turn, and the
    /// estimate's error while they do (a newton or two before calibration) must stay clear of slack.
    pub floor: Real,
    /// Each hold's time, s (whole dither turns).
    pub hold: Real,
    /// Dither radius, m, and time of one turn, s.
    pub dither: (Real, Real),
    /// Sweep speeds, m/s.
    pub sweep_speeds: Vec<Real>,
    /// Half the length of a sweep through the middle pose, m.
    pub sweep_half: Real,
    /// An averaged hold whose smallest estimated tension falls below this went slack: an error, N.
    pub min_hold_tension: Real,
}

impl LoadPlan {
    /// The procedure with a weight of `kg` at the seed's hold poses.
    pub fn seed(kg: Real) -> Self {
        LoadPlan {
            force: kg * 9.81,
            poses: crate::seed::LOAD_HOLD_POSES.to_vec(),
            levels: std::vec![0.55, 0.75],
            floor: 3.5,
            hold: 4.0,
            dither: (0.002, 2.0),
            sweep_speeds: std::vec![0.01, 0.025],
            sweep_half: 0.05,
            min_hold_tension: 1.0,
        }
    }
}

/// Why the load calibration failed.
#[derive(Debug, Clone, PartialEq)]
pub enum LoadError {
    /// The station stopped (a safety stop, a request, the bus).
    Station(StationError),
    /// A cable carried less than the plan's minimum over a hold: the holds cannot be trusted.
    Slack {
        /// The hold position, m.
        at: [Real; 2],
        /// The averaged smallest tension, N.
        tension: Real,
    },
    /// The holds do not determine the calibration.
    Fit(CalibrationError),
    /// A hold pose is outside the robot's frame.
    Pose([Real; 2]),
}

impl core::fmt::Display for LoadError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LoadError::Station(e) => write!(f, "{e}"),
            LoadError::Slack { at, tension } => write!(
                f,
                "a cable went slack during the hold at ({:.0}, {:.0}) mm ({tension:.2} N averaged)",
                at[0] * 1e3,
                at[1] * 1e3
            ),
            LoadError::Fit(e) => write!(f, "{e}"),
            LoadError::Pose(p) => write!(f, "hold pose ({:.0}, {:.0}) mm is outside the frame", p[0] * 1e3, p[1] * 1e3),
        }
    }
}

impl std::error::Error for LoadError {}

impl From<StationError> for LoadError {
    fn from(e: StationError) -> Self {
        LoadError::Station(e)
    }
}

/// What the procedure measured and fitted.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadResult<const N: usize, const M: usize> {
    /// The fitted sensor (the nominal one with the gains, offsets, friction and back-EMF fitted).
    pub sensor: TensionSensor<M>,
    /// The still holds.
    pub holds: Vec<Hold<N, M>>,
    /// The moving holds (sweeps).
    pub sweeps: Vec<Hold<N, M>>,
}

/// A pose from a hold position (the rest of the pose zero).
fn pose_at<const N: usize>(xy: [Real; 2]) -> SVector<Real, N> {
    let mut p = SVector::zeros();
    p[0] = xy[0];
    if N > 1 {
        p[1] = xy[1];
    }
    p
}

/// Runs the load calibration at `station` (armed, holding the robot at its own pretension), starting
/// from the `nominal` sensor; ends with the station back at the robot's own tension level.
pub fn calibrate_load<P: MotionPattern<N>, S: LoadShell<N, M> + ?Sized, const N: usize, const M: usize>(
    station: &mut Station<'_, P, S, N, M>,
    robot: &Robot<P, N, M>,
    nominal: &TensionSensor<M>,
    plan: &LoadPlan,
) -> Result<LoadResult<N, M>, LoadError> {
    let mut holds = Vec::new();
    let mut sweeps = Vec::new();
    let axis = |j: usize, v: Real| {
        let mut w = SVector::<Real, N>::zeros();
        if j < N {
            w[j] = v;
        }
        w
    };
    for &level in &plan.levels {
        station.set_level(level, plan.floor)?;
        for &xy in &plan.poses {
            let pose = pose_at::<N>(xy);
            let kin = inverse(robot, &pose).map_err(|_| LoadError::Pose(xy))?;
            for w in [SVector::zeros(), axis(0, plan.force), axis(1, plan.force)] {
                station.place_load(&w)?;
                // Planned for the known load, so that the hold stays where it is meant to be.
                station.move_to(pose, w, 0.5)?;
                let avg = station.hold(pose, w, plan.hold, Some(plan.dither))?;
                // Averaged over the hold, every cable must have carried a clear tension.
                if avg.tensions.min() < plan.min_hold_tension {
                    return Err(LoadError::Slack { at: xy, tension: avg.tensions.min() });
                }
                // Averaged over motion both ways: no friction side to fit (approach 0).
                holds.push(Hold {
                    structure: kin.structure,
                    wrench: w,
                    loads: avg.loads,
                    approach: [0.0; M],
                    speeds: [0.0; M],
                });
            }
        }
        // Moving holds: steady sweeps through the middle pose, both ways along x and y, at each speed,
        // with nothing hung on. Friction flips with the direction at any speed; the back-EMF grows with
        // the speed: two speeds tell them apart.
        station.place_load(&SVector::zeros())?;
        let mid = plan.poses[plan.poses.len() / 2];
        let centre = pose_at::<N>(mid);
        let kin = inverse(robot, &centre).map_err(|_| LoadError::Pose(mid))?;
        for &speed in &plan.sweep_speeds {
            for j in 0..N.min(2) {
                let d = axis(j, plan.sweep_half);
                for sense in [1.0, -1.0] {
                    let avg = station.sweep(centre - d * sense, centre + d * sense, speed, SVector::zeros())?;
                    let approach = core::array::from_fn(|i| {
                        // Winding in when the speed's sign, times the winch's sense, says so.
                        let winding = -(robot.cable(i).winch.direction as Real);
                        let v = avg.speeds[i] * winding;
                        if v.abs() < 5.0 { 0.0 } else { v.signum() }
                    });
                    sweeps.push(Hold {
                        structure: kin.structure,
                        wrench: SVector::zeros(),
                        loads: avg.loads,
                        approach,
                        speeds: avg.speeds,
                    });
                }
            }
        }
    }
    station.set_level(1.0, 0.0)?;
    // The known weights fix the scale, so the nominal sum of gains is only a weak tie-breaker.
    let sensor = fit(&holds, nominal, 1e3).and_then(|still| fit_motion(&sweeps, &still)).map_err(LoadError::Fit)?;
    Ok(LoadResult { sensor, holds, sweeps })
}
