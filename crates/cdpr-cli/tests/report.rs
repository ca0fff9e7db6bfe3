//! `report RUN.mcap`: the summary and plots from a run's log.
//!
//! For a completed run (where the summary must agree with what `run` printed), for a run killed
//! mid-way, and refusals of bad input.

use std::time::Duration;

use cdpr_e2e::svg::{read, round_ticks};
use cdpr_e2e::{json_stdout, run, run_killed, scratch};

const BIN: &str = env!("CARGO_BIN_EXE_cdpr-cli");

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Relative difference, for values that went through the log as JSON (serde_json writes the shortest
/// representation that reads back to the same f64, so most agree exactly).
fn rel(a: &serde_json::Value, b: &serde_json::Value) -> f64 {
    let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn the_report_of_a_completed_run_agrees_with_its_summary_and_plots_every_channel() {
    let dir = scratch("report-full");
    let log = dir.join("run.mcap");
    let out = run(
        BIN,
        &["run", "circle", "--mock", "--laps", "0.25", "--json", "-q", "--log", log.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json_stdout(&out);
    let plots = dir.join("plots");
    let out = run(
        BIN,
        &["report", log.to_str().unwrap(), "--json", "--out", plots.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let r = json_stdout(&out);
    assert_eq!(r["complete"], true);
    assert_eq!(r["outcome"], "completed", "{r}");
    assert_eq!(r["samples"], s["samples"]);
    assert_eq!(r["plan_samples"], s["plan_samples"]);
    assert_eq!(r["robot"], "seed");
    assert_eq!(r["control"], "hybrid");
    // Quantities recomputed from the logged values with run's definitions: equal up to the rounding
    // of a sum in another order (1e-6 relative).
    for k in ["duration_s", "max_true_error_m", "rms_true_error_m", "max_tracking_error_m", "rms_tracking_error_m"] {
        assert!(rel(&r[k], &s[k]) < 1e-6, "{k}: report {} run {}", r[k], s[k]);
    }
    for k in ["tension_desired_n", "tension_estimated_n", "tension_true_n"] {
        for m in ["min", "max"] {
            assert!(rel(&r[k][m], &s[k][m]) < 1e-9, "{k}.{m}: report {} run {}", r[k][m], s[k][m]);
        }
    }
    for k in ["jitter_us", "period_us", "bus_time_us", "compute_us"] {
        for m in ["p50", "p99", "max"] {
            assert!(
                rel(&r[k][m], &s[k][m]) < 1e-9 || s[k][m] == 0.0 && r[k][m] == 0.0,
                "{k}.{m}: {} {}",
                r[k][m],
                s[k][m]
            );
        }
    }
    for k in ["slack_samples", "over_tension_samples", "saturated_samples", "infeasible_samples"] {
        assert_eq!(r[k], s[k], "{k}");
    }

    let t = read(&plots.join("tensions.svg"));
    for x in [
        "cable 1",
        "cable 4",
        "desired",
        "estimated",
        "true (simulator)",
        "f_min = 1 N",
        "f_max = 20 N",
        "t [s]",
        "tension [N]",
    ] {
        assert!(t.has(x), "{x} missing: {:?}", t.texts);
    }
    assert!(round_ticks(&t.x_ticks), "{:?}", t.x_ticks);
    // Four panels of three tension lines each.
    assert_eq!(t.long_lines(100), 12, "{:?}", t.lines);
    let l = read(&plots.join("lengths.svg"));
    assert!(l.has("L_min = 250 mm") && l.has("L_max = 1850 mm") && l.has("measured (encoders)"), "{:?}", l.texts);
    assert_eq!(l.long_lines(100), 8);
    let e = read(&plots.join("error.svg"));
    assert!(e.has("0 mm") && e.has("true error: simulator's pose minus set pose"), "{:?}", e.texts);
    assert_eq!(e.long_lines(100), 4);
    let tm = read(&plots.join("timing.svg"));
    // 200 Hz: the period's reference line is T = 5 ms.
    assert!(tm.has("T = 5 ms") && tm.has("period [ms]") && tm.has("jitter") && tm.has("bus") && tm.has("compute"));
    assert_eq!(tm.long_lines(100), 4);
}

#[test]
fn a_run_killed_mid_way_is_reported_up_to_its_last_flush() {
    let dir = scratch("report-killed");
    let log = dir.join("k.mcap");
    let args =
        ["run", "circle", "--mock", "--realtime", "--start=0.20,-0.10", "--quiet", "--log", log.to_str().unwrap()];
    // SIGKILL after 2.5 s: the writer never finishes the file.
    run_killed(BIN, &args, Duration::from_millis(2500));
    let out = run(BIN, &["report", log.to_str().unwrap(), "--json"], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(stderr(&out).contains("cut short"), "{}", stderr(&out));
    let r = json_stdout(&out);
    assert_eq!(r["complete"], false);
    assert_eq!(r["outcome"], "ended_early", "{r}");
    // At 200 Hz and a flush at least every 0.5 s, well over a second of cycles is on disk, and far
    // fewer than the lap's ~8,900.
    let n = r["samples"].as_u64().unwrap();
    assert!((200..8000).contains(&n), "{r}");
    assert!(r["duration_s"].as_f64().unwrap() > 0.9, "{r}");
    // The default folder is beside the log.
    let t = read(&dir.join("k-report").join("tensions.svg"));
    assert!(t.has("cable 1") && t.has("f_max = 20 N"), "{:?}", t.texts);
    assert_eq!(t.long_lines(100), 12, "{:?}", t.lines);
}

#[test]
fn report_refuses_a_file_that_is_not_a_log_and_a_log_without_cycles() {
    let dir = scratch("report-bad");
    let csv = dir.join("x.csv");
    std::fs::write(&csv, "x_m,y_m\n0,0\n").unwrap();
    let out = run(BIN, &["report", csv.to_str().unwrap()], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("x.csv") && err.contains("not an MCAP file"), "{err}");

    // A valid MCAP file with no messages: what a run that died before its first cycle leaves.
    let empty = dir.join("empty.mcap");
    {
        let f = std::io::BufWriter::new(std::fs::File::create(&empty).unwrap());
        let mut w = mcap::Writer::new(f).unwrap();
        w.finish().unwrap();
    }
    let out = run(BIN, &["report", empty.to_str().unwrap()], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("empty.mcap") && err.contains("no control cycles"), "{err}");

    let missing = dir.join("missing.mcap");
    let out = run(BIN, &["report", missing.to_str().unwrap()], Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("missing.mcap"));
}
