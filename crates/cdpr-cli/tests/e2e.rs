//! End-to-end tests of the `cdpr-cli` binary over real pseudo-terminals (issue 5, item 7). Each test
//! starts `cdpr-cli mock-bus` (the virtual servo bus and the physical simulator behind a pty) and
//! drives it with the same binary, or runs the in-process `--mock`. Helpers: the `cdpr-e2e` crate.
//!
//! Bounds of the first test come from the simulator (`cdpr_sim::PlantConfig::seed()`): at 60 mm/s the
//! servos' lag, the 2 mm anchor errors and the 2 N disturbance keep the FK-on-encoder tracking error
//! near 1 mm (seen: 0.5-1.5 mm); the bound is 5 mm, and the true error at the end of the arc (the
//! plant's own pose, reported by `mock-bus`) is bounded by the geometry errors: 2 mm anchors move the
//! platform by up to ~3 mm (seen: ~1.5 mm). Planned tensions stay in [f_min, f_max] = [1, 20] N.
//! Estimated tensions come from the servos' duty through the nominal calibration: the rotor's inertia
//! and the gear's stiction put a few newtons into them during accelerations, and on a loaded machine
//! the wall clock's jitter (seen: p99 30 ms at 200 Hz) stops and restarts the servos, which shows in
//! the duty too (seen: -12 to 30 N for single cycles); what is asserted is the supervisor's verdict
//! (no stop: no estimate stayed out of bounds for its 100 ms grace) and that out-of-bound estimates
//! are rare (under 5 % of the cycles).

use std::time::Duration;

use cdpr_e2e::{MockBus, json_stdout, read_mcap, run, run_killed, scratch, signal, terminal_stdin, topic_messages};

const BIN: &str = env!("CARGO_BIN_EXE_cdpr-cli");
/// Near the circle's start (0.225, -0.110), so the ramp is short.
const START: &str = "--start=0.20,-0.10";

/// Wall-clock runs over a pty are real-time: two at once on a 2-core machine starve each other's
/// schedule, so the tests that start `mock-bus` take turns.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|p| p.into_inner())
}

fn s_json_outcome(out: &std::process::Output) -> String {
    json_stdout(out)["outcome"].as_str().unwrap_or("").to_string()
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn run_circle_over_the_pty_mock_completes_with_bounded_errors_and_a_full_log() {
    let _turn = serial();
    let dir = scratch("circle");
    let log = dir.join("x.mcap");
    let mock = MockBus::spawn(BIN, &[START]);
    let out = run(
        BIN,
        &[
            "run",
            "circle",
            "--port",
            &mock.path,
            "--laps",
            "0.1",
            "--speed",
            "0.06",
            "--log",
            log.to_str().unwrap(),
            "--json",
        ],
        Duration::from_secs(120),
    );
    let stats = mock.stop();
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", stderr(&out));
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "completed");
    let samples = s["samples"].as_u64().unwrap();
    assert_eq!(samples, s["plan_samples"].as_u64().unwrap());
    assert!(samples > 100);
    // A loop stalled by the machine for dt leaves the platform v dt behind (60 mm/s): on a loaded
    // machine the bounds grow by that much for the largest and the 99th-percentile lateness.
    let (jmax, j99) = (s["jitter_us"]["max"].as_f64().unwrap() * 1e-6, s["jitter_us"]["p99"].as_f64().unwrap() * 1e-6);
    assert!(s["max_tracking_error_m"].as_f64().unwrap() < 0.005 + 0.06 * jmax, "{s}");
    assert!(s["rms_tracking_error_m"].as_f64().unwrap() < 0.003 + 0.06 * j99, "{s}");
    let (dmin, dmax) =
        (s["tension_desired_n"]["min"].as_f64().unwrap(), s["tension_desired_n"]["max"].as_f64().unwrap());
    assert!(dmin >= 1.0 && dmax <= 20.0, "{s}");
    assert!(s["slack_samples"].as_u64().unwrap() * 20 < samples, "{s}");
    assert!(s["over_tension_samples"].as_u64().unwrap() * 20 < samples, "{s}");
    assert_eq!(s["faults"].as_array().unwrap().len(), 0, "{s}");
    // Where the platform really is at the end: the plan ends at 0.1 lap of the circle (36 degrees).
    let end = [-0.125 + 0.35 * 36f64.to_radians().cos(), -0.110 + 0.35 * 36f64.to_radians().sin()];
    let truth = stats["true_pose"].as_array().expect("mock-bus reports the true pose");
    let e = ((truth[0].as_f64().unwrap() - end[0]).powi(2) + (truth[1].as_f64().unwrap() - end[1]).powi(2)).sqrt();
    assert!(e < 0.003, "true end pose {truth:?} is {:.2} mm from {end:?}", e * 1e3);
    assert!(s["achieved_rate_hz"].as_f64().unwrap() > 150.0, "{s}");
    // Every cycle wrote its goals once (plus the arming write) and nothing else wrote goals.
    assert_eq!(stats["goal_position_writes"].as_u64().unwrap(), 4 * (samples + 1), "{stats}");

    let m = read_mcap(&log).expect("the log parses");
    assert!(m.complete);
    let scene_every = s["log"]["scene_every"].as_u64().unwrap();
    for topic in [
        "/cdpr/cables/length",
        "/cdpr/cables/tension",
        "/cdpr/pose/set",
        "/cdpr/pose/estimated",
        "/cdpr/timing",
        "/cdpr/servo/status",
    ] {
        assert_eq!(m.counts.get(topic).copied(), Some(samples), "{topic}: {:?}", m.counts);
    }
    assert_eq!(m.counts["/cdpr/scene"], 1 + samples.div_ceil(scene_every), "{:?}", m.counts);
    assert!(m.counts["/cdpr/events"] >= 1);
    assert_eq!(m.schemas["/cdpr/scene"], "foxglove.SceneUpdate");
    assert_eq!(m.schemas["/cdpr/pose/set"], "foxglove.PoseInFrame");
    assert_eq!(m.first["/cdpr/cables/length"]["commanded"].as_array().unwrap().len(), 4);
    assert!(m.first["/cdpr/scene"]["entities"][0]["lines"].is_array());
}

#[test]
fn a_mock_killed_mid_run_stops_the_run_with_a_clear_message_and_a_readable_log() {
    let _turn = serial();
    let dir = scratch("killed");
    let log = dir.join("killed.mcap");
    let mock = MockBus::spawn(BIN, &[START]);
    let path = mock.path.clone();
    let killer = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_secs(3));
        mock.kill();
    });
    let out = run(
        BIN,
        &["run", "circle", "--port", &path, "--laps", "1", "--log", log.to_str().unwrap(), "--json"],
        Duration::from_secs(60),
    );
    killer.join().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(4), "stderr:\n{err}");
    assert!(err.contains("lost the port") || err.contains("bus error"), "stderr:\n{err}");
    assert!(err.contains(&path), "the message names the port:\n{err}");
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "bus_lost");
    let m = read_mcap(&log).expect("the log of a failed run still reads");
    let n = m.counts.get("/cdpr/timing").copied().unwrap_or(0);
    assert!(n > 50, "{:?}", m.counts);
    assert_eq!(n, s["samples"].as_u64().unwrap());
}

#[test]
fn an_infeasible_trajectory_is_refused_before_any_goal_reaches_the_bus() {
    let _turn = serial();
    // Table 3 taken literally loses wrench closure on the seed circle for s in about 131-316 degrees.
    let mock = MockBus::spawn(BIN, &["--robot", "seed-literal", "--start=0.225,-0.11"]);
    let out = run(
        BIN,
        &["run", "circle", "--robot", "seed-literal", "--port", &mock.path, "--json"],
        Duration::from_secs(60),
    );
    let stats = mock.stop();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(3), "stderr:\n{err}");
    assert!(
        err.contains("refused by the pre-flight check") && err.contains("sample") && err.contains("wrench-feasible"),
        "{err}"
    );
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "refused");
    assert!(s["first_violation"]["t"].as_f64().unwrap() > 0.0);
    assert_eq!(stats["goal_position_writes"], 0, "{stats}");
    assert_eq!(stats["sync_write"], 0, "{stats}");
    assert_eq!(stats["write"], 0, "{stats}");
}

#[test]
fn a_bad_robot_file_is_refused_with_the_field_named() {
    let dir = scratch("badrobot");
    let good = run(BIN, &["config"], Duration::from_secs(30));
    assert!(good.status.success());
    let text = String::from_utf8(good.stdout).unwrap();
    let file = dir.join("robot.toml");
    std::fs::write(&file, &text).unwrap();
    let ok = run(BIN, &["check", "circle", "--robot", file.to_str().unwrap()], Duration::from_secs(60));
    assert_eq!(ok.status.code(), Some(0), "the printed config loads back:\n{}", stderr(&ok));

    // A missing key.
    std::fs::write(&file, text.replace("f_max_n = 20.0\n", "")).unwrap();
    let out = run(BIN, &["run", "circle", "--mock", "--robot", file.to_str().unwrap()], Duration::from_secs(30));
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("f_max") && err.contains("robot.toml"), "{err}");
    // A wrong type.
    std::fs::write(&file, text.replace("ea_n = 10000.0", "ea_n = \"stiff\"")).unwrap();
    let out = run(BIN, &["run", "circle", "--mock", "--robot", file.to_str().unwrap()], Duration::from_secs(30));
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("ea_n"), "{err}");
}

#[test]
fn config_prints_a_template_for_every_supported_type_and_other_robots_are_refused_with_the_reason() {
    let dir = scratch("templates");
    // A suspended type (2 cables for 2 degrees of freedom) and a fully constrained spatial one: each
    // template is a file `config --robot` reads back to the same text (normalised).
    for (pattern, cables) in [("planar-point", "2"), ("spatial-pose", "8"), ("planar-pose", "4")] {
        let out = run(BIN, &["config", "--pattern", pattern, "--cables", cables], Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(text.contains(&format!("pattern = \"{pattern}\"")), "{text}");
        assert_eq!(text.matches("[[cable]]").count(), cables.parse::<usize>().unwrap(), "{text}");
        let file = dir.join(format!("{pattern}-{cables}.toml"));
        std::fs::write(&file, &text).unwrap();
        let back = run(BIN, &["config", "--robot", file.to_str().unwrap()], Duration::from_secs(30));
        assert_eq!(back.status.code(), Some(0), "{}", stderr(&back));
        let body = |t: &str| t.lines().filter(|l| !l.starts_with('#')).collect::<Vec<_>>().join("\n");
        assert_eq!(body(&String::from_utf8(back.stdout).unwrap()), body(&text));
    }
    // The suspended template says why it needs gravity.
    let wall = run(BIN, &["config", "--pattern", "planar-point", "--cables", "2"], Duration::from_secs(30));
    let wall = String::from_utf8(wall.stdout).unwrap();
    assert!(wall.contains("gravity_m_s2 = [0.0, -9.81]") && wall.contains("[frame]"), "{wall}");
    // Outside the set: exit 2 and the reason.
    let out = run(BIN, &["config", "--pattern", "spatial-pose", "--cables", "5"], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("spatial-pose with 5 cables is not supported: spatial-pose runs with 6 to 8 cables"));
    // Every example robot reads; the commands that run only the seed's type say so and exit 2 before
    // anything moves (here `calibrate load --mock`).
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robots");
    for name in ["seed", "planar-point-3", "wall-plotter", "maslow", "hangprinter", "ipanema-8"] {
        let file = examples.join(format!("{name}.toml"));
        let out = run(BIN, &["config", "--robot", file.to_str().unwrap()], Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(0), "{name}: {}", stderr(&out));
        if name != "seed" {
            let out_file = dir.join(format!("{name}-load.toml"));
            let args = [
                "calibrate",
                "load",
                "--mock",
                "--robot",
                file.to_str().unwrap(),
                "--weight",
                "0.2",
                "--out",
                out_file.to_str().unwrap(),
            ];
            let run_out = run(BIN, &args, Duration::from_secs(60));
            let err = stderr(&run_out);
            assert_eq!(run_out.status.code(), Some(2), "{name}: {err}");
            assert!(err.contains("this command runs planar-pose robots with 4 cables so far"), "{err}");
        }
    }
}

#[test]
fn workspace_maps_any_robot_with_its_weight() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robots");
    let dir = scratch("anyworkspace");
    // The wall plotter on a grid with a column at x = 0, with no disturbance to hold (the default is
    // +-2 N) but its weight: its cells agree with the 2 x 2 statics by hand. Each cable carries m g / (2 sin t) there, sin t = |y| / sqrt(0.36 + y^2), so the cells
    // above y = -36.9 mm need more than f_max = 20 N, and below it (to the frame's -0.9 m) both
    // tensions lie in [1.23, 20] N.
    let plotter = examples.join("wall-plotter.toml");
    let csv = dir.join("wall.csv");
    let out = run(
        BIN,
        &[
            "workspace",
            "--robot",
            plotter.to_str().unwrap(),
            "--disturbance",
            "0",
            "--nx",
            "11",
            "--ny",
            "89",
            "--csv",
            csv.to_str().unwrap(),
        ],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut centre = 0;
    for line in text.lines().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        let (x, y, feasible): (f64, f64, bool) = (v[0].parse().unwrap(), v[1].parse().unwrap(), v[3] == "1");
        if x.abs() < 1e-9 {
            centre += 1;
            // The grid's step is 10 mm; a cell within 1 mm of the boundary is not judged.
            if (y + 0.0369).abs() > 0.001 {
                assert_eq!(feasible, y < -0.0369, "x = 0, y = {y}: {line}");
            }
        }
    }
    assert_eq!(centre, 89, "the grid has a column at x = 0");
    // A spatial robot: a slice at --z, summarised as JSON, and drawn.
    let hp = examples.join("hangprinter.toml");
    let svg = dir.join("hp.svg");
    let out = run(
        BIN,
        &["workspace", "--robot", hp.to_str().unwrap(), "--z", "0.3", "--json", "--svg", svg.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json_stdout(&out);
    assert_eq!(
        (s["pattern"].as_str(), s["cables"].as_u64(), s["z_m"].as_f64()),
        (Some("spatial-point"), Some(4), Some(0.3))
    );
    assert_eq!(s["weight"], true);
    // The effector hangs inside the low anchors' triangle; the corners of the frame box are out.
    let share = s["feasible_fraction"].as_f64().unwrap();
    assert!(share > 0.05 && share < 0.5, "{s}");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("z = 0.3 m"));
    // Options that do not apply to the robot are refused, naming why.
    let out = run(BIN, &["workspace", "--robot", plotter.to_str().unwrap(), "--z", "0.1"], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--z slices spatial robots; planar-point is planar"), "{}", stderr(&out));
    let out = run(BIN, &["workspace", "--robot", plotter.to_str().unwrap(), "--phi", "0.1"], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("a planar-point platform does not turn"), "{}", stderr(&out));
}

#[test]
fn simulate_follows_a_circle_with_every_example_robot_on_its_own_plant() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robots");
    // Each example's file is the controller's model and the start of its plant (the seed plant's
    // errors: anchors 2 mm off, drums 0.2 %, load gains 3 %, the platform 15 % heavier than the file
    // says). Hybrid control at 200 Hz on a circle of the default centre (frame centre or anchors'
    // centroid). Bounds: the anchor errors move the platform by up to ~3 mm (seen 0.3-1.4 mm), no
    // true cable goes slack, and the planned circle stays inside the frame.
    let cases: [(&str, &str, usize, &[&str]); 5] = [
        ("planar-point-3", "planar-point", 3, &[]),
        ("maslow", "planar-point", 4, &[]),
        // Two cables hold the 0.25 kg pen at 1-4 N: the SM30's load reading is ~0.2 N a count and its
        // back-EMF share, uncalibrated, errs by ~1 N per 10 mm/s of cable, and the seed's 2 N
        // disturbance is as large as the pen's weight. At 10 mm/s under a 0.2 N disturbance the
        // estimate stays above the 0.5 N slack threshold (seen: true tensions 1.6-3.1 N).
        ("wall-plotter", "planar-point", 2, &["--speed", "0.01", "--disturbance", "0.2", "--radius", "0.06"]),
        ("hangprinter", "spatial-point", 4, &[]),
        // A 50 mm circle keeps the 6 x 8 cycle's debug build within seconds.
        ("ipanema-8", "spatial-pose", 8, &["--radius", "0.05"]),
    ];
    for (name, pattern, cables, extra) in cases {
        let file = examples.join(format!("{name}.toml"));
        let mut args = vec!["simulate", "circle", "--robot", file.to_str().unwrap(), "--rate", "200", "--json"];
        args.extend_from_slice(extra);
        let out = run(BIN, &args, Duration::from_secs(240));
        assert_eq!(out.status.code(), Some(0), "{name}: {}", stderr(&out));
        let s = json_stdout(&out);
        assert_eq!(s["outcome"], "completed", "{name}: {s}");
        assert_eq!((s["pattern"].as_str(), s["cables"].as_u64()), (Some(pattern), Some(cables as u64)), "{name}");
        assert_eq!(s["z_m"].is_null(), pattern.starts_with("planar"), "{name}: {s}");
        assert!(s["max_true_error_m"].as_f64().unwrap() < 0.003, "{name}: {s}");
        assert_eq!(s["slack_samples"], 0, "{name}: {s}");
        assert!(s["tension_min_n"].as_f64().unwrap() > 0.5, "{name}: {s}");
    }
    // Without tension feedback the Hangprinter's four stiff cables (EA / L ~ 10 N/mm) fight over the
    // 2 mm anchor errors: position control loses a cable within the ramp and the supervisor stops
    // the run on its slack; the hybrid loop above holds all four. On an ideal plant the geometry
    // agrees and nothing fights.
    let file = examples.join("hangprinter.toml");
    let hp =
        ["simulate", "circle", "--robot", file.to_str().unwrap(), "--rate", "200", "--json", "--control", "position"];
    let out = run(BIN, &hp, Duration::from_secs(240));
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "safety_stop", "{s}");
    assert!(s["message"].as_str().unwrap().contains("slack"), "{s}");
    // Options of the seed's experiments are refused on other robots, with the reason.
    let out = run(BIN, &["simulate", "edge", "--robot", file.to_str().unwrap()], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("spatial-point with 4 cables"), "{}", stderr(&out));
}

#[test]
fn run_drives_every_example_robot_through_the_servo_bus_and_report_reads_its_log() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robots");
    let dir = scratch("run-any");
    // `run circle --mock`: the file's robot behind the virtual bus (M servos, the real wire protocol
    // on a simulated clock), the plant with the seed plant's unknown errors and a 15 % heavier
    // platform, hybrid control at 200 Hz on the default circle, logged to MCAP. Bounds as
    // for `simulate` (the anchor errors move the platform by up to ~3 mm; seen 0.5-1.7 mm). The
    // Hangprinter's 1 kg effector leaves its ceiling cable little margin: its pre-flight holds a
    // 0.5 N disturbance box but not the 2 N one, so its plant is pushed by 0.5 N.
    let cases: [(&str, usize, usize, &[&str]); 5] = [
        ("planar-point-3", 2, 3, &[]),
        ("maslow", 2, 4, &[]),
        ("wall-plotter", 2, 2, &["--speed", "0.01", "--disturbance", "0.2", "--radius", "0.06"]),
        ("hangprinter", 3, 4, &["--disturbance", "0.5"]),
        ("ipanema-8", 6, 8, &["--radius", "0.05"]),
    ];
    for (name, n, m, extra) in cases {
        let file = examples.join(format!("{name}.toml"));
        let log = dir.join(format!("{name}.mcap"));
        let mut args = vec![
            "run",
            "circle",
            "--mock",
            "--robot",
            file.to_str().unwrap(),
            "--rate",
            "200",
            "--json",
            "--log",
            log.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let out = run(BIN, &args, Duration::from_secs(240));
        assert_eq!(out.status.code(), Some(0), "{name}: {}", stderr(&out));
        let s = json_stdout(&out);
        assert_eq!(s["outcome"], "completed", "{name}: {s}");
        assert_eq!(s["start_pose"].as_array().unwrap().len(), n, "{name}: the pattern's coordinates");
        assert_eq!(s["samples"], s["plan_samples"], "{name}: {s}");
        let true_error = s["max_true_error_m"].as_f64().unwrap();
        assert!(true_error < 0.003, "{name}: {s}");
        assert_eq!(s["faults"].as_array().unwrap().len(), 0, "{name}: {s}");
        // The true tensions, from the log: the plant starts in the statics of its own (heavier)
        // weight with its own distribution, and the first goals hand it over to the controller's
        // (the Hangprinter's 1.15 kg effector slackens a low cable for up to 80 ms there). After
        // 100 ms no true cable goes slack (0.2 N: well above the plant's 1 ms tension noise). Only
        // the 15 % of weight the controller does not know loads a cable past its f_max, by at most
        // that much (the Hangprinter's ceiling cable: seen 21.5 N of 20 N).
        for t in topic_messages(&log, "/cdpr/cables/tension") {
            let k = t["cycle"].as_u64().unwrap();
            let truth: Vec<f64> = t["true"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
            let limit: Vec<f64> = t["f_max"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
            if k >= 20 {
                assert!(truth.iter().all(|&f| f > 0.2), "{name}: cycle {k}: true tensions {truth:?}");
            }
            assert!(truth.iter().zip(&limit).all(|(f, l)| *f <= 1.15 * l), "{name}: cycle {k}: {truth:?} of {limit:?}");
        }

        // The log has M cables on every channel, poses in 3-D, and `report` reads it back.
        let mcap = read_mcap(&log).expect("the log parses");
        assert_eq!(mcap.first["/cdpr/cables/length"]["commanded"].as_array().unwrap().len(), m, "{name}");
        assert_eq!(mcap.first["/cdpr/cables/tension"]["f_max"].as_array().unwrap().len(), m, "{name}");
        assert_eq!(mcap.first["/cdpr/servo/status"]["servos"].as_array().unwrap().len(), m, "{name}");
        let set_z = mcap.first["/cdpr/pose/set"]["pose"]["position"]["z"].as_f64().unwrap();
        assert_eq!(set_z != 0.0, n >= 3, "{name}: a spatial robot's circle lies at its height, z = {set_z}");
        let report_dir = dir.join(format!("{name}-report"));
        let out = run(
            BIN,
            &["report", log.to_str().unwrap(), "--json", "--out", report_dir.to_str().unwrap()],
            Duration::from_secs(120),
        );
        assert_eq!(out.status.code(), Some(0), "{name}: {}", stderr(&out));
        let r = json_stdout(&out);
        assert_eq!(r["outcome"], "completed", "{name}: {r}");
        // The same translation error from the log's poses as from the run's cycles (JSON's 17
        // significant digits and the quaternion's round trip: 1e-9 relative).
        let logged = r["max_true_error_m"].as_f64().unwrap();
        assert!((logged - true_error).abs() <= 1e-9 * true_error, "{name}: report {logged}, run {true_error}");
        // One tension panel per cable.
        let tensions = cdpr_e2e::svg::read(&report_dir.join("tensions.svg"));
        assert!(tensions.has(&format!("cable {m}")) && !tensions.has(&format!("cable {}", m + 1)), "{name}");
    }
}

#[test]
fn run_and_check_follow_a_path_file_in_the_robots_own_coordinates() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robots");
    let dir = scratch("path-any");
    let hp = examples.join("hangprinter.toml");
    let csv = dir.join("square.csv");
    // A square at 0.3 m and 0.32 m height: x, y, z columns with their unit.
    std::fs::write(&csv, "x_mm,y_mm,z_mm\n100,0,300\n100,60,300\n40,60,320\n40,0,320\n100,0,300\n").unwrap();
    let (hp, csv) = (hp.to_str().unwrap(), csv.to_str().unwrap());
    // The Hangprinter holds a 0.5 N disturbance box there, not the default 2 N (docs/robots.md).
    let out =
        run(BIN, &["check", "path", csv, "--robot", hp, "--disturbance", "0.5", "--json"], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(json_stdout(&out)["ok"], true);
    let out = run(
        BIN,
        &["run", "path", csv, "--mock", "--robot", hp, "--disturbance", "0.5", "--json", "-q"],
        Duration::from_secs(120),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json_stdout(&out);
    assert_eq!((s["outcome"].as_str(), s["trajectory"].as_str()), (Some("completed"), Some("path")), "{s}");
    // The mock starts on the file's first point: x, y, z of it (the anchor errors: ~3 mm).
    let p: Vec<f64> = s["start_pose"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(p.len(), 3);
    assert!(((p[0] - 0.1).powi(2) + p[1].powi(2) + (p[2] - 0.3).powi(2)).sqrt() < 0.003, "{s}");
    assert!(s["max_true_error_m"].as_f64().unwrap() < 0.003, "{s}");
    // `run goto` takes the pose in the robot's coordinates: x, y, z here; the mock starts at the
    // centre of the robot's default circle, (0, 0, 0.3) m.
    let out = run(
        BIN,
        &["run", "goto", "0.05", "0.02", "0.31", "--mock", "--robot", hp, "--disturbance", "0.5", "--json", "-q"],
        Duration::from_secs(120),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json_stdout(&out);
    assert_eq!((s["outcome"].as_str(), s["trajectory"].as_str()), (Some("completed"), Some("goto")), "{s}");
    assert!(s["max_true_error_m"].as_f64().unwrap() < 0.003, "{s}");
    let out = run(BIN, &["run", "goto", "0.05", "0.02", "--mock", "--robot", hp], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("run goto has 2 coordinates"), "{}", stderr(&out));
    // Another pattern's columns, and SVG for a spatial robot, are refused by name before anything moves.
    let maslow = examples.join("maslow.toml");
    let out = run(BIN, &["run", "path", csv, "--mock", "--robot", maslow.to_str().unwrap()], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("column z_mm: unknown column for a planar-point robot"), "{}", stderr(&out));
    let svg = dir.join("p.svg");
    std::fs::write(&svg, "M0 0 L 50 0 L 50 50").unwrap();
    let out = run(BIN, &["run", "path", svg.to_str().unwrap(), "--mock", "--robot", hp], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("SVG paths are planar"), "{}", stderr(&out));
}

#[test]
fn mock_bus_serves_the_servos_of_another_robot_type_in_real_time() {
    let _turn = serial();
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robots/planar-point-3.toml");
    let robot = file.to_str().unwrap();
    let mock = MockBus::spawn(BIN, &["--robot", robot]);
    let scan = run(BIN, &["scan", "--port", &mock.path, "--ids", "0-5", "--json"], Duration::from_secs(60));
    assert!(scan.status.success(), "{}", stderr(&scan));
    let ids: Vec<u64> = json_stdout(&scan).as_array().unwrap().iter().map(|f| f["id"].as_u64().unwrap()).collect();
    assert_eq!(ids, vec![1, 2, 3], "one servo per cable");
    let out = run(
        BIN,
        &[
            "run", "circle", "--port", &mock.path, "--robot", robot, "--laps", "0.1", "--radius", "0.1", "--center",
            "0,0", "--json",
        ],
        Duration::from_secs(120),
    );
    let stats = mock.stop();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(s["clock"], "wall", "{s}");
    let samples = s["samples"].as_u64().unwrap();
    // Each cycle wrote its three goals once, plus the arming write.
    assert_eq!(stats["goal_position_writes"].as_u64().unwrap(), 3 * (samples + 1), "{stats}");
    // The plan ends 36 degrees round the circle (0.1 m about (0, 0), from angle 0); the plant's own
    // point is there within the anchor errors' ~3 mm plus the lag of a loop stalled by a loaded
    // machine (50 mm/s times the largest lateness).
    let truth: Vec<f64> = stats["true_pose"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(truth.len(), 2, "a planar point's pose: {truth:?}");
    let end = [0.1 * 36f64.to_radians().cos(), 0.1 * 36f64.to_radians().sin()];
    let jmax = s["jitter_us"]["max"].as_f64().unwrap() * 1e-6;
    let e = (truth[0] - end[0]).hypot(truth[1] - end[1]);
    assert!(e < 0.003 + 0.05 * jmax, "true end {truth:?} is {:.2} mm from {end:?}", e * 1e3);
}

#[test]
fn check_judges_the_circle_of_any_robot_with_its_weight() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robots");
    let plotter = examples.join("wall-plotter.toml");
    let check = |file: &std::path::Path, extra: &[&str]| {
        let mut args = vec!["check", "circle", "--robot", file.to_str().unwrap(), "--json"];
        args.extend_from_slice(extra);
        run(BIN, &args, Duration::from_secs(60))
    };
    // The wall plotter's 0.25 kg pen hangs at 1.7-2.4 N a cable on its default circle (110 mm about
    // (0, -0.46) m): a 0.2 N disturbance is held, a 2 N push upward outweighs the pen and leaves no
    // cable above f_min = 1 N (exit 3, as `run` would refuse it).
    let out = check(&plotter, &["--disturbance", "0.2"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let r = json_stdout(&out);
    let t = &r["tensions_n"];
    // The statics of the weight alone, m g / (2 sin t) at the centre line and more to the sides:
    // between 1.5 and 3 N (seen 1.72-2.44 N), never the bare statics' zero.
    assert!(t["min"].as_f64().unwrap() > 1.5 && t["max"].as_f64().unwrap() < 3.0, "{r}");
    let out = check(&plotter, &[]);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert!(
        json_stdout(&out)["first_violation"]["reason"].as_str().unwrap_or("").contains("wrench"),
        "{}",
        stdout_of(&out)
    );
    // The 8-cable spatial robot's default circle (at the anchors' mean height) passes.
    let out = check(&examples.join("ipanema-8.toml"), &[]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(json_stdout(&out)["lengths_m"].as_array().map(|a| a.len()), Some(8));
}

fn stdout_of(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn mock_runs_in_process_on_simulated_time_and_report_the_true_error() {
    let out = run(
        BIN,
        &["run", "circle", "--mock", START, "--laps", "0.2", "--speed", "0.06", "--control", "position", "--json"],
        Duration::from_secs(120),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json_stdout(&out);
    assert_eq!(s["clock"], "simulated");
    // Position control on the seed plant: the 2 mm anchor errors and the stretch change along the arc
    // bound the true error by ~3 mm (seen 1.0 mm on this fifth of a lap); the true tensions stay inside
    // [f_min, f_max] = [1, 20] N here (seen 4.2-15.1 N; on the full lap they reach 24.9 N).
    assert!(s["max_true_error_m"].as_f64().unwrap() < 0.003, "{s}");
    let t = &s["tension_true_n"];
    assert!(t["min"].as_f64().unwrap() > 1.0 && t["max"].as_f64().unwrap() < 20.0, "{s}");
}

#[test]
fn ctrl_c_decelerates_to_a_stop_and_exits_130() {
    let dir = scratch("ctrlc");
    let log = dir.join("c.mcap");
    let child = std::process::Command::new(BIN)
        .args([
            "run",
            "circle",
            "--mock",
            "--realtime",
            START,
            "--laps",
            "1",
            "--quiet",
            "--json",
            "--log",
            log.to_str().unwrap(),
        ])
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    signal(child.id(), "INT");
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("decelerating"), "{err}");
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "interrupted");
    assert!(s["samples"].as_u64().unwrap() < s["plan_samples"].as_u64().unwrap());
    assert!(read_mcap(&log).unwrap().complete);
    // The log says how it ended, and the stop decelerated along the path: the set pose's speed, from
    // consecutive set poses, falls through the stop (from the circle's 50 mm/s to rest at 0.5 m/s^2:
    // about 0.1 s), never rising by more than the set pose's rounding in the log.
    let outcome = topic_messages(&log, "/cdpr/outcome");
    assert_eq!(outcome.len(), 1, "{outcome:?}");
    assert_eq!(outcome[0]["outcome"], "interrupted");
    assert_eq!(outcome[0]["interrupt"], "request");
    let speeds = stop_speeds(&log);
    assert!(speeds.len() >= 10, "{} stop cycles", speeds.len());
    assert!(speeds[0] > 0.03 && *speeds.last().unwrap() < 0.005, "{speeds:?}");
    assert!(speeds.windows(2).all(|w| w[1] <= w[0] + 1e-3), "the speed falls through the stop: {speeds:?}");
}

/// The set pose's speed (m/s) in the cycles of a log's `stop` phase, from consecutive set poses of a
/// 200 Hz run: the session advances the plan by each cycle's deadline, one 5 ms period apart however
/// late the cycle starts (the logged start times carry the wall clock's jitter).
fn stop_speeds(log: &std::path::Path) -> Vec<f64> {
    let lengths = topic_messages(log, "/cdpr/cables/length");
    let sets = topic_messages(log, "/cdpr/pose/set");
    let xy = |v: &serde_json::Value| {
        [v["pose"]["position"]["x"].as_f64().unwrap(), v["pose"]["position"]["y"].as_f64().unwrap()]
    };
    (1..lengths.len().min(sets.len()))
        .filter(|&k| lengths[k]["phase"] == "stop")
        .map(|k| {
            let (a, b) = (xy(&sets[k - 1]), xy(&sets[k]));
            (b[0] - a[0]).hypot(b[1] - a[1]) / 0.005
        })
        .collect()
}

#[test]
fn an_alarm_during_a_ctrl_c_stop_decides_the_exit_code() {
    // Ctrl-C at 1.5 s starts a slow stop (0.05 m/s^2 from 50 mm/s: one second); servo 3 reports an
    // overload at 2.0 s, in the middle of it. The run ends as the safety stop it then was: exit 5,
    // the fault in the summary and in the log's outcome record.
    let _turn = serial();
    let dir = scratch("ctrlc-alarm");
    let log = dir.join("a.mcap");
    let mock = MockBus::spawn(BIN, &[START, "--alarm", "3:overload", "--alarm-after", "2.0"]);
    let child = std::process::Command::new(BIN)
        .args(["run", "circle", "--port", &mock.path, "--laps", "1", "--stop-decel", "0.05", "--json", "-q"])
        .args(["--log", log.to_str().unwrap()])
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    signal(child.id(), "INT");
    let out = child.wait_with_output().unwrap();
    let _ = mock.stop();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(5), "{err}");
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "safety_stop");
    assert!(s["message"].as_str().unwrap().contains("servo 3") && err.contains("overload"), "{err}");
    let outcome = topic_messages(&log, "/cdpr/outcome");
    assert_eq!(outcome[0]["outcome"], "safety_stop", "{outcome:?}");
    assert_eq!(outcome[0]["reason"], "alarm");
    assert_eq!(outcome[0]["cable"], 3);
}

/// `run circle --mock --realtime --json` with a terminal on stdin (a Ctrl-C there stops and holds),
/// two seconds into the circle; the terminal's other end, which must live as long as the run.
fn circle_held_for_a_terminal() -> (serialport::TTYPort, std::process::Child) {
    let (terminal, stdin) = terminal_stdin();
    let child = std::process::Command::new(BIN)
        .args(["run", "circle", "--mock", "--realtime", START, "--laps", "1", "--json", "-q"])
        .stdin(stdin)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    (terminal, child)
}

#[test]
fn sigterm_ends_a_run_held_for_a_terminal_with_143_and_its_summary() {
    // With a terminal on stdin a Ctrl-C stops and holds (until a second one); SIGTERM, which no one at
    // a terminal sends, decelerates and then ends the run: exit 143 and the summary.
    let (_terminal, child) = circle_held_for_a_terminal();
    signal(child.id(), "TERM");
    let t0 = std::time::Instant::now();
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(143), "{err}");
    // The stop from 50 mm/s takes 0.1 s; the run must not hold (allow 5 s for a loaded machine).
    assert!(t0.elapsed() < Duration::from_secs(5), "{:?}", t0.elapsed());
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "interrupted");
    assert!(s["message"].as_str().unwrap().contains("SIGTERM"), "{s}");
}

#[test]
fn a_second_ctrl_c_releases_a_held_run() {
    // A terminal on stdin: the first Ctrl-C stops and holds (supervised), the second releases the
    // torque and ends the run: exit 130, the summary says so.
    let (_terminal, child) = circle_held_for_a_terminal();
    signal(child.id(), "INT");
    // Held: still running a second later (the stop takes 0.1 s).
    std::thread::sleep(Duration::from_secs(1));
    signal(child.id(), "INT");
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("torque released"), "{err}");
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "interrupted");
    assert!(s["message"].as_str().unwrap().contains("torque released"), "{s}");
    // It held for the second between the signals: about 200 cycles at 200 Hz after the stop.
    assert!(s["duration_s"].as_f64().unwrap() > 2.5, "{s}");
}

#[test]
fn rates_speeds_and_ramp_times_out_of_range_are_refused_with_exit_2() {
    // Before these bounds, `--rate 1e9` and `--speed 1e-9` asked for terabytes of plan.
    for args in [
        &["run", "circle", "--mock", "--rate", "1e9"][..],
        &["simulate", "circle", "--rate", "1e9"],
        &["run", "circle", "--mock", "--speed", "1e-9"],
        &["run", "circle", "--mock", "--rate=-5"],
        &["home", "--mock", "--pose=0.2,-0.1", "--ramp-s", "1e9"],
        &["check", "circle", "--speed", "NaN"],
    ] {
        let out = run(BIN, args, Duration::from_secs(30));
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("out of range") || err.contains("must be"), "{args:?}: {err}");
    }
}

#[test]
fn check_and_workspace_report_without_a_bus() {
    let dir = scratch("check");
    let svg = dir.join("c.svg");
    let out = run(
        BIN,
        &["check", "circle", "--robot", "seed-literal", "--json", "--svg", svg.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(3));
    let r = json_stdout(&out);
    assert_eq!(r["ok"], false);
    let first = r["first_violation"]["pose"].as_array().unwrap();
    assert_eq!(first.len(), 3);
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    let csv = dir.join("w.csv");
    let out = run(
        BIN,
        &[
            "workspace",
            "--nx",
            "20",
            "--ny",
            "20",
            "--csv",
            csv.to_str().unwrap(),
            "--svg",
            dir.join("w.svg").to_str().unwrap(),
        ],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 401);
}

#[test]
fn scan_finds_the_four_servos_of_the_mock_in_multi_turn_mode() {
    let _turn = serial();
    let mock = MockBus::spawn(BIN, &[]);
    let out = run(BIN, &["scan", "--port", &mock.path, "--ids", "0-10", "--json"], Duration::from_secs(60));
    let _ = mock.stop();
    assert!(out.status.success(), "{}", stderr(&out));
    let found = json_stdout(&out);
    let ids: Vec<u64> = found.as_array().unwrap().iter().map(|f| f["id"].as_u64().unwrap()).collect();
    assert_eq!(ids, vec![1, 2, 3, 4]);
    assert!(found.as_array().unwrap().iter().all(|f| f["multi_turn"] == true));
    // The register's code 0 is the 1 Mbit/s the mock runs at; the table says so in bit/s.
    assert!(found.as_array().unwrap().iter().all(|f| f["baud_code"] == 0 && f["baud"] == 1_000_000), "{found}");
}

#[test]
fn a_killed_run_keeps_its_log_up_to_the_last_flush() {
    let dir = scratch("sigkill");
    let log = dir.join("k.mcap");
    let args =
        ["run", "circle", "--mock", "--realtime", START, "--laps", "1", "--quiet", "--log", log.to_str().unwrap()];
    // SIGKILL: no handler runs, the writer never finishes the file.
    run_killed(BIN, &args, Duration::from_millis(2500));
    let m = read_mcap(&log).expect("a killed run's log still reads");
    assert!(!m.complete);
    // At 200 Hz and a flush at least every 0.5 s, well over a second of cycles is on disk.
    let n = m.counts.get("/cdpr/timing").copied().unwrap_or(0);
    assert!(n >= 200, "{:?}", m.counts);
}

#[test]
fn home_writes_a_homed_robot_that_run_accepts() {
    let _turn = serial();
    let dir = scratch("home");
    let homed = dir.join("homed.toml");
    let mock = MockBus::spawn(BIN, &[START]);
    let out = run(
        BIN,
        &["home", "--port", &mock.path, "--pose=0.20,-0.10,0", "--out", homed.to_str().unwrap(), "--no-pretension"],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&homed).unwrap();
    assert!(text.contains("zero_offset_steps"));
    let out = run(
        BIN,
        &["run", "goto", "0.15", "-0.05", "--port", &mock.path, "--robot", homed.to_str().unwrap(), "--json", "-q"],
        Duration::from_secs(60),
    );
    let _ = mock.stop();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json_stdout(&out);
    let p = s["start_pose"].as_array().unwrap();
    assert!((p[0].as_f64().unwrap() - 0.20).abs() < 0.003 && (p[1].as_f64().unwrap() + 0.10).abs() < 0.003, "{s}");
}

#[test]
fn a_suspended_robot_is_homed_under_its_weight_and_runs_from_there() {
    let _turn = serial();
    let dir = scratch("home-maslow");
    let homed = dir.join("homed.toml");
    // The Maslow-like frame: a 1 kg sled hanging in a plane tilted 15 degrees from vertical, on the
    // real-time bus. (A wall plotter's pen hangs at 1.5 N a cable, within the uncalibrated load
    // reading's noise on a loaded machine's real-time loop: seen -0.4 N estimated for 100 ms, a
    // slack stop. Its runs are tested on the simulated clock above.)
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robots/maslow.toml");
    let robot = file.to_str().unwrap();
    let mock = MockBus::spawn(BIN, &["--robot", robot, "--start=0.1,0.05"]);
    let out = run(
        BIN,
        &["home", "--port", &mock.path, "--robot", robot, "--pose=0.1,0.05", "--out", homed.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    // The targets hold the sled's 9.5 N: the hold is supervised like a run (slack, over-tension).
    assert!(stderr(&out).contains("homed at x = 0.1000 m, y = 0.0500 m; pretension"), "{}", stderr(&out));
    assert!(std::fs::read_to_string(&homed).unwrap().contains("gravity_m_s2"), "the homed file keeps the platform");
    let out = run(
        BIN,
        &["run", "circle", "--port", &mock.path, "--robot", homed.to_str().unwrap(), "--laps", "0.1", "--json", "-q"],
        Duration::from_secs(120),
    );
    let _ = mock.stop();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "completed", "{s}");
    // The homed file locates the sled where it was declared, within the anchor errors' ~3 mm.
    let p: Vec<f64> = s["start_pose"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!((p[0] - 0.1).hypot(p[1] - 0.05) < 0.003, "{s}");
}

#[test]
fn a_servo_alarm_leads_to_a_controlled_stop_with_exit_5() {
    let _turn = serial();
    let mock = MockBus::spawn(BIN, &[START, "--alarm", "2:overload", "--alarm-after", "2.0"]);
    let out =
        run(BIN, &["run", "circle", "--port", &mock.path, "--laps", "1", "--json", "-q"], Duration::from_secs(60));
    let _ = mock.stop();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(5), "{err}");
    assert!(err.contains("safety stop") && err.contains("servo 2") && err.contains("overload"), "{err}");
    assert!(s_json_outcome(&out) == "safety_stop");
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "safety_stop");
    assert!(s["faults"][0].as_str().unwrap().contains("overload"));
    assert!(s["samples"].as_u64().unwrap() < s["plan_samples"].as_u64().unwrap());
}

#[test]
fn run_path_follows_a_csv_file_on_the_in_process_mock() {
    let dir = scratch("path");
    let csv = dir.join("square.csv");
    std::fs::write(&csv, "x_mm,y_mm\n200,-100\n250,-100\n250,-50\n200,-50\n200,-100\n").unwrap();
    let out =
        run(BIN, &["run", "path", csv.to_str().unwrap(), "--mock", START, "--json", "-q"], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json_stdout(&out);
    assert_eq!(s["trajectory"], "path");
    assert!(s["max_true_error_m"].as_f64().unwrap() < 0.01, "{s}");
    std::fs::write(&csv, "x_mm,y_mm\n200,-100\n2x0,-100\n").unwrap();
    let out = run(BIN, &["run", "path", csv.to_str().unwrap(), "--mock"], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("line 3, column x_mm"), "{}", stderr(&out));
}

/// `run circle --mock` and `simulate circle` drive the same cycle against the same plant at the same
/// instants: their true maximum errors agree to 1 % (in fact to rounding) at every rate and seed tried.
#[test]
fn run_mock_and_simulate_report_the_same_true_error() {
    for (rate, seed, dist) in [("200", "0", "2"), ("100", "3", "1"), ("1000", "7", "2")] {
        let common = ["--control", "hybrid", "--rate", rate, "--seed", seed, "--disturbance", dist, "--json"];
        let mut b = vec!["simulate", "circle"];
        b.extend(common);
        let mut a = vec!["run", "circle", "--mock", "-q"];
        a.extend(common);
        let (r, s) = (run(BIN, &a, Duration::from_secs(120)), run(BIN, &b, Duration::from_secs(120)));
        // A run may end in a safety stop (seed 7 at 1 kHz: a cable's estimate reads slack for 100 ms
        // while its true tension does not, docs/paper-reproduction.md); then both must say so.
        assert!(matches!(r.status.code(), Some(0) | Some(5)), "{}", stderr(&r));
        assert_eq!(s.status.code(), Some(0), "{}", stderr(&s));
        let (r, s) = (json_stdout(&r), json_stdout(&s));
        assert_eq!(r["outcome"], s["outcome"], "run {r}\nsimulate {s}");
        let (er, es) = (r["max_true_error_m"].as_f64().unwrap(), s["max_true_error_m"].as_f64().unwrap());
        assert!(er > 1e-5 && (er / es - 1.0).abs() < 0.01, "rate {rate} seed {seed}: run {er} m, simulate {es} m");
    }
}

/// A servo that stops taking goals (a lost SYNC_WRITE) is caught within a few cycles by the goal it
/// reports holding, and the robot stops under control with exit 5 naming the servo.
#[test]
fn a_servo_that_ignores_its_goals_is_caught_and_the_run_stops() {
    let _turn = serial();
    let mock = MockBus::spawn(BIN, &[START, "--ignore-goals", "3", "--ignore-goals-after", "1.5"]);
    let out =
        run(BIN, &["run", "circle", "--port", &mock.path, "--laps", "1", "--json", "-q"], Duration::from_secs(60));
    let _ = mock.stop();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(5), "{err}");
    assert!(err.contains("servo 3") && err.contains("holds goal"), "{err}");
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "safety_stop");
    assert!(s["goal_mismatch_samples"].as_u64().unwrap() >= 3, "{s}");
    assert!(s["samples"].as_u64().unwrap() < s["plan_samples"].as_u64().unwrap());
}

/// The angle-sensor bit is an alarm like the others.
#[test]
fn an_angle_sensor_alarm_stops_the_run() {
    let _turn = serial();
    let mock = MockBus::spawn(BIN, &[START, "--alarm", "4:angle", "--alarm-after", "1.0"]);
    let out = run(BIN, &["run", "circle", "--port", &mock.path, "--json", "-q"], Duration::from_secs(60));
    let _ = mock.stop();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(5), "{err}");
    assert!(err.contains("servo 4") && err.contains("angle sensor"), "{err}");
}

/// A safety stop stays exit 5 with its summary even when the log cannot be finished (here a log on
/// /dev/full: every write fails), and the summary says the log was not finished.
#[test]
fn a_safety_stop_keeps_exit_5_when_the_log_cannot_be_finished() {
    let _turn = serial();
    let mock = MockBus::spawn(BIN, &[START, "--alarm", "1:overheat", "--alarm-after", "1.0"]);
    let out = run(
        BIN,
        &["run", "circle", "--port", &mock.path, "--log", "/dev/full", "--json", "-q"],
        Duration::from_secs(60),
    );
    let _ = mock.stop();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(5), "{err}");
    let s = json_stdout(&out);
    assert_eq!(s["outcome"], "safety_stop");
    assert!(s["log_error"].as_str().is_some_and(|e| e.contains("MCAP")), "{s}");
}

/// `home --ramp-s` must be a positive number of seconds.
#[test]
fn home_refuses_a_ramp_time_that_is_not_positive() {
    for bad in ["0", "-1", "NaN"] {
        let arg = format!("--ramp-s={bad}");
        let out = run(BIN, &["home", "--mock", "--pose=0.0,0.0,0", &arg], Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(2), "{bad}: {}", stderr(&out));
        assert!(stderr(&out).contains("--ramp-s"), "{}", stderr(&out));
    }
}
