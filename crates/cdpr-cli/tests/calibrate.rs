//! End-to-end tests of `cdpr-cli calibrate` on the in-process simulated robot (issue 10): the sheet,
//! the geometry fit from the sheet's targets, the load calibration, and what `run` does without one.

use std::time::Duration;

use cdpr_e2e::{json_stdout, run, scratch};

const BIN: &str = env!("CARGO_BIN_EXE_cdpr-cli");

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn the_sheet_has_its_targets_a_scale_bar_and_a_coordinates_file() {
    let dir = scratch("sheet");
    let svg = dir.join("sheet.svg");
    let out =
        run(BIN, &["calibrate", "sheet", "--svg", svg.to_str().unwrap(), "--points", "4x3"], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(text.matches("class=\"target\"").count(), 12);
    assert!(text.contains(">100 mm<") && text.contains("mm\" height=\""));
    let csv = std::fs::read_to_string(dir.join("sheet.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| !l.starts_with('#')).count(), 13, "{csv}");
}

#[test]
fn a_sheet_calibration_beats_the_uncalibrated_model_on_the_circle() {
    let dir = scratch("geometry");
    let file = dir.join("calibrated.toml");
    let out = run(
        BIN,
        &[
            "calibrate",
            "geometry",
            "--mock",
            "--seed",
            "2",
            "--sheet",
            "3x3",
            "--out",
            file.to_str().unwrap(),
            "--json",
        ],
        Duration::from_secs(120),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let r = json_stdout(&out);
    assert_eq!(r["samples"], 9 + 50, "the 9 targets and 50 free poses");
    assert!(r["converged"].as_bool().unwrap(), "{r}");
    // The guard's trial fit held every fifth free pose out (10 of 50) and explains them better than
    // the nominal file: 2 mm anchor errors leave 0.14-0.73 mm of length residual on four cables over
    // three degrees of freedom, a sheet calibration 0.03-0.05 mm (seeds 0-3, 101-105; this seed:
    // 0.57 and 0.04 mm).
    let h = &r["holdout"];
    assert_eq!(h["free_poses_held_out"], 10, "{r}");
    assert!(h["after_mm"].as_f64().unwrap() < 0.5 * h["before_mm"].as_f64().unwrap(), "{r}");
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("[calibration.geometry]") && text.contains("sheet 3x3"), "{text}");
    let sim = |robot: &str| {
        let o = run(
            BIN,
            &["simulate", "circle", "--seed", "2", "--rate", "200", "--robot", robot, "--json"],
            Duration::from_secs(120),
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        json_stdout(&o)["max_true_error_m"].as_f64().unwrap()
    };
    let (before, after) = (sim("seed"), sim(file.to_str().unwrap()));
    // The plant's anchors are 2 mm off and its drums 0.2 % large: uncalibrated, the circle ends near
    // 2 mm; the sheet's 9 targets placed to 0.3 mm bring it under 1 mm (the study over 20 seeds, in
    // docs/calibration.md, finds the 95th percentile) and at least halve it.
    assert!(after < 1e-3 && after < 0.5 * before, "before {before} m, after {after} m");
}

#[test]
fn the_load_calibration_recovers_the_servos_gains() {
    let dir = scratch("load");
    let file = dir.join("load.toml");
    let out = run(
        BIN,
        &["calibrate", "load", "--mock", "--seed", "1", "--weight", "0.5", "--out", file.to_str().unwrap(), "--json"],
        Duration::from_secs(120),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let r = json_stdout(&out);
    for s in r["servos"].as_array().unwrap() {
        let (f, t) = (s["newton_per_count"].as_f64().unwrap(), s["plant_newton_per_count"].as_f64().unwrap());
        // The plant's gains are drawn within +-3 % of nominal; averaged over motion both ways, the
        // statics and the 4.9 N weight fix them within 2 % (issue 10).
        assert!((f / t - 1.0).abs() < 0.02, "servo {}: fitted {f}, true {t}", s["servo"]);
        // Its no-load speeds within +-5 %: the sweeps at two speeds fix each back-EMF within 2 % (seen:
        // about 1 % low, the gear's torque-proportional friction that the model keeps constant).
        let (b, bt) = (s["back_emf_counts_per_step_s"].as_f64().unwrap(), s["plant_back_emf"].as_f64().unwrap());
        assert!((b / bt - 1.0).abs() < 0.02, "servo {}: back-EMF fitted {b}, true {bt}", s["servo"]);
    }
    // `simulate --calibrate` runs the same procedure (cdpr_core::session::load) on the same plant (seed
    // 1, quiet, from the frame's centre, at the stations' 5 ms period): the in-process plant where the
    // bus was, so the same gains to the last bit (seen: identical to 17 digits), asserted to 1e-12
    // relative.
    let sim = run(
        BIN,
        &["simulate", "circle", "--calibrate", "--seed", "1", "--speed", "0.2", "--json"],
        Duration::from_secs(120),
    );
    assert_eq!(sim.status.code(), Some(0), "{}", stderr(&sim));
    let cal = json_stdout(&sim)["calibration"].as_array().cloned().expect("simulate --calibrate reports its fit");
    for (a, b) in r["servos"].as_array().unwrap().iter().zip(&cal) {
        for key in ["newton_per_count", "offset_n", "friction_n", "back_emf_counts_per_step_s"] {
            let (x, y) = (a[key].as_f64().unwrap(), b[key].as_f64().unwrap());
            assert!((x - y).abs() <= 1e-12 * x.abs().max(1.0), "servo {}: {key} {x} vs {y}", a["servo"]);
        }
    }
    // The file now carries the calibration: hybrid control takes it without a warning.
    let out = run(
        BIN,
        &[
            "run",
            "circle",
            "--mock",
            "--laps",
            "0.05",
            "--robot",
            file.to_str().unwrap(),
            "--require-calibration",
            "-q",
        ],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(!stderr(&out).contains("no load calibration"), "{}", stderr(&out));
}

#[test]
fn hybrid_control_without_a_load_calibration_warns_or_is_refused() {
    let out = run(BIN, &["run", "circle", "--mock", "--laps", "0.02", "-q"], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(stderr(&out).contains("no load calibration"), "{}", stderr(&out));
    let out = run(BIN, &["run", "circle", "--mock", "--require-calibration"], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert!(stderr(&out).contains("--require-calibration"), "{}", stderr(&out));
}
