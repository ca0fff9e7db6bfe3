//! How the three controllers degrade with the servo's load-gain error and its stiction band.
//!
//! The seed circle (eq. 7) on the ideal plant (`PlantConfig::ideal()`: perfect geometry, drums and
//! sensing model) plus exactly one error at a time:
//!
//! - `ModelErrors::load_gain_error` 0, 2, 5, 10 % (each servo's torque per duty drawn uniformly in
//!   +-this), with the nominal sensor and, for comparison, with the static-hold calibration;
//! - `ModelErrors::speed_error` 5 % (nominal and calibrated) and `duty_offset_error` 1 count: the
//!   seed plant's other sensing errors, for comparison;
//! - `ServoModel::stiction` 0.1, 0.3 (the default), 1.0, 2.0 N at the cable, nominal sensor.
//!
//! Every run goes through the one control cycle (`cdpr_core::cycle`) at 1 kHz with the default gains
//! and a disturbance below 2 N; each line is the mean over seeds 0..SEEDS (and the worst seed for the
//! max error). The controller only ever sees the robot file and the readings.
//!
//! Run with `cargo run --release -p cdpr-sim --example sweep` (under a minute); prints a markdown
//! table.

use cdpr_core::SeedRobot;
use cdpr_core::control::ControlKind;
use cdpr_core::cycle::{Cycle, CycleConfig};
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::{Outcome, Session, SessionConfig, locate};
use cdpr_sim::scenario::{Curve, Scenario, ScenarioError, calibrate};
use cdpr_sim::{Plant, PlantConfig, Record, ServoModel, run};

/// Seeds per configuration.
const SEEDS: u64 = 5;

/// Control period, s.
const PERIOD: f64 = 1e-3;

const KINDS: [ControlKind; 3] = [ControlKind::Position, ControlKind::Tension, ControlKind::Hybrid];

/// One configuration of the sweep.
struct Case {
    /// What is swept, for the table.
    factor: &'static str,
    /// Its value, for the table.
    value: String,
    plant: PlantConfig,
    calibrated: bool,
}

/// Means over seeds of one controller on one case.
#[derive(Default)]
struct Stats {
    runs: usize,
    completed: usize,
    max_error: f64,
    worst_max_error: f64,
    rms_error: f64,
    tension_error_rms: f64,
    tracking_rms: f64,
    tension_min: f64,
    tension_max: f64,
    slack: usize,
    /// Runs that did not complete: seed and how they ended.
    stops: Vec<(u64, String)>,
}

impl Stats {
    fn add(&mut self, seed: u64, rec: &Record<4>) {
        let s = rec.summary();
        if self.runs == 0 {
            self.tension_min = f64::INFINITY;
            self.tension_max = f64::NEG_INFINITY;
        }
        self.runs += 1;
        match rec.outcome {
            Some(Outcome::Completed) => self.completed += 1,
            Some(Outcome::SafetyStop(r)) => {
                self.stops.push((seed, format!("{r} at t = {:.2} s", rec.t.last().copied().unwrap_or(0.0))))
            }
            other => self.stops.push((seed, format!("{other:?}"))),
        }
        self.max_error += s.max_error;
        self.worst_max_error = self.worst_max_error.max(s.max_error);
        self.rms_error += s.rms_error;
        self.tension_error_rms += s.tension_error_rms;
        self.tracking_rms += tracking_rms(rec);
        self.tension_min = self.tension_min.min(s.tension_min);
        self.tension_max = self.tension_max.max(s.tension_max);
        self.slack += s.slack_samples;
    }

    fn row(&self, case: &Case, kind: ControlKind) -> String {
        let n = self.runs.max(1) as f64;
        format!(
            "| {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.2} | {:.2} | {:.2} - {:.2} | {} | {}/{} |",
            case.factor,
            case.value,
            if case.calibrated { "calibrated" } else { "nominal" },
            kind.name(),
            self.max_error / n * 1e3,
            self.worst_max_error * 1e3,
            self.rms_error / n * 1e3,
            self.tension_error_rms / n,
            self.tracking_rms / n,
            self.tension_min,
            self.tension_max,
            self.slack,
            self.completed,
            self.runs,
        )
    }
}

/// RMS of true minus planned tension over all cables and samples, N.
fn tracking_rms(rec: &Record<4>) -> f64 {
    let sq: f64 = rec.tensions.iter().zip(&rec.tensions_set).map(|(f, s)| (f - s).norm_squared() / 4.0).sum();
    (sq / rec.t.len().max(1) as f64).sqrt()
}

/// One controller on a fresh plant with a given sensor: `Scenario::run_with` without its own
/// calibration, so that one calibration serves all three controllers.
fn run_one(
    sc: &Scenario,
    robot: &SeedRobot,
    kind: ControlKind,
    sensor: TensionSensor<4>,
) -> Result<Record<4>, ScenarioError> {
    let plan = sc.plan().map_err(ScenarioError::Trajectory)?;
    let start = plan.samples.first().map(|s| s.pose).unwrap_or_else(|| robot.centre_pose());
    let mut plant = Plant::new(robot, sc.plant, start).map_err(ScenarioError::Core)?;
    let located =
        locate(robot, &plant.readings().map(|r| r.position)).map_err(|e| ScenarioError::Config(e.to_string()))?;
    let cycle = Cycle::new(robot, CycleConfig::new(kind, sc.period), sensor, located)
        .map_err(|e| ScenarioError::Config(e.to_string()))?;
    let mut session =
        Session::new(cycle, SessionConfig::default()).map_err(|e| ScenarioError::Config(e.to_string()))?;
    run(robot, &mut plant, &plan, &mut session).map_err(ScenarioError::Core)
}

fn cases() -> Vec<Case> {
    let ideal = PlantConfig::ideal();
    let mut cases = Vec::new();
    for calibrated in [false, true] {
        for gain in [0.0, 0.02, 0.05, 0.10] {
            let mut plant = ideal;
            plant.errors.load_gain_error = gain;
            cases.push(Case { factor: "load gain", value: format!("+-{:.0} %", gain * 100.0), plant, calibrated });
        }
    }
    // The seed plant's other sensing errors, one at a time: no-load speeds +-5 % (the back-EMF the
    // estimator subtracts) and duty offsets +-1 count.
    for calibrated in [false, true] {
        let mut plant = ideal;
        plant.errors.speed_error = 0.05;
        cases.push(Case { factor: "no-load speed", value: "+-5 %".into(), plant, calibrated });
    }
    let mut plant = ideal;
    plant.errors.duty_offset_error = 1.0;
    cases.push(Case { factor: "duty offset", value: "+-1 count".into(), plant, calibrated: false });
    for stiction in [0.1, 0.3, 1.0, 2.0] {
        let plant = PlantConfig { servo: ServoModel { stiction, ..ideal.servo }, ..ideal };
        cases.push(Case { factor: "stiction", value: format!("{stiction:.1} N"), plant, calibrated: false });
    }
    cases
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let robot = cdpr_core::seed::robot();
    let mut notes = Vec::new();
    println!(
        "Seed circle, ideal plant plus one error, {} Hz, disturbance < {} N, seeds 0..{SEEDS}; means over seeds.\n",
        1.0 / PERIOD,
        PlantConfig::ideal().disturbance
    );
    println!(
        "| error | value | sensor | controller | max error mm | worst max mm | rms error mm | \
         tension est. err rms N | true - planned rms N | true tensions N | slack samples | completed |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for case in cases() {
        let mut stats: [Stats; 3] = Default::default();
        for seed in 0..SEEDS {
            let mut sc = Scenario::new(Curve::SeedCircle, PlantConfig { seed, ..case.plant });
            sc.period = PERIOD;
            sc.calibrate = false;
            let sensor = if case.calibrated { calibrate(&robot, &sc.plant)? } else { TensionSensor::nominal(&robot) };
            for (k, kind) in KINDS.iter().enumerate() {
                stats[k].add(seed, &run_one(&sc, &robot, *kind, sensor)?);
            }
        }
        for (k, kind) in KINDS.iter().enumerate() {
            println!("{}", stats[k].row(&case, *kind));
            for (seed, how) in &stats[k].stops {
                notes.push(format!(
                    "- {} {}, {}, {}, seed {seed}: {how}",
                    case.factor,
                    case.value,
                    kind.name(),
                    if case.calibrated { "calibrated" } else { "nominal" }
                ));
            }
        }
    }
    if !notes.is_empty() {
        println!("\nRuns that did not complete (their samples up to the stop are in the means):\n");
        for n in notes {
            println!("{n}");
        }
    }
    Ok(())
}
