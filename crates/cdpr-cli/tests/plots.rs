//! The plots of `simulate --out` and `workspace --svg`, read back from the SVG the binary writes.
//!
//! Titles, axis labels with units, round ticks, legends, limits and series counts.

use std::time::Duration;

use cdpr_e2e::svg::{read, round_ticks};
use cdpr_e2e::{run, scratch};

const BIN: &str = env!("CARGO_BIN_EXE_cdpr-cli");

#[test]
fn simulate_out_plots_lengths_tensions_and_error_with_their_limits() {
    let dir = scratch("plots-sim");
    // 200 Hz (the rate of `run`) keeps the lap short: about 8,800 cycles.
    let out = run(
        BIN,
        &["simulate", "circle", "--rate", "200", "--json", "--out", dir.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(cdpr_e2e::json_stdout(&out)["outcome"], "completed");

    let t = read(&dir.join("hybrid-tensions.svg"));
    for s in
        ["Fig. 6: true cable tensions (hybrid control)", "s [deg]", "true tension F [N]", "f_min = 1 N", "f_max = 20 N"]
    {
        assert!(t.has(s), "{s} missing: {:?}", t.texts);
    }
    for i in 1..=4 {
        assert!(t.has(&format!("cable {i}")), "{:?}", t.texts);
    }
    assert!(round_ticks(&t.x_ticks) && round_ticks(&t.y_ticks), "{:?} {:?}", t.x_ticks, t.y_ticks);
    // The data stay within about 1.4-15 N; the axis reaches f_max = 20 N because the limit is drawn.
    assert!(t.y_ticks.iter().any(|&v| v >= 20.0), "{:?}", t.y_ticks);
    assert!(t.x_ticks.iter().any(|&v| v >= 300.0), "{:?}", t.x_ticks);
    // Four tension lines of hundreds of points (decimated to about 2000).
    assert_eq!(t.long_lines(100), 4, "{:?}", t.lines);

    let l = read(&dir.join("hybrid-lengths.svg"));
    for s in ["s [deg]", "commanded length L [mm]", "L_min = 250 mm", "L_max = 1850 mm", "cable 4"] {
        assert!(l.has(s), "{s} missing: {:?}", l.texts);
    }
    assert!(round_ticks(&l.y_ticks), "{:?}", l.y_ticks);
    // The seed's length limits, 250 and 1850 mm, are inside the axis.
    assert!(l.y_ticks.iter().any(|&v| v <= 400.0) && l.y_ticks.iter().any(|&v| v >= 1800.0), "{:?}", l.y_ticks);
    assert_eq!(l.long_lines(100), 4, "{:?}", l.lines);

    let e = read(&dir.join("hybrid-error.svg"));
    for s in ["true position error [mm]", "dX", "dY", "|e|", "0 mm"] {
        assert!(e.has(s), "{s} missing: {:?}", e.texts);
    }
    assert!(round_ticks(&e.y_ticks) && e.y_ticks.contains(&0.0), "{:?}", e.y_ticks);
    assert_eq!(e.long_lines(100), 3, "{:?}", e.lines);
}

#[test]
fn the_workspace_map_shows_axes_colour_bar_anchors_and_the_literal_wirings_infeasible_arc() {
    let dir = scratch("plots-ws");
    let mut bad = Vec::new();
    for robot in ["seed", "seed-literal"] {
        let svg = dir.join(format!("{robot}.svg"));
        let out = run(
            BIN,
            &["workspace", "--robot", robot, "--nx", "40", "--ny", "40", "--circle", "--svg", svg.to_str().unwrap()],
            Duration::from_secs(60),
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let m = read(&svg);
        for s in [
            "x [mm]",
            "y [mm]",
            "capacity margin [N]",
            "A1",
            "A2",
            "A3",
            "A4",
            "infeasible (margin < 0)",
            "circle (planned)",
        ] {
            assert!(m.has(s), "{robot}: {s} missing: {:?}", m.texts);
        }
        assert!(m.texts.iter().any(|t| t.starts_with(&format!("{robot}: wrench-feasible workspace"))), "{:?}", m.texts);
        assert!(round_ticks(&m.x_ticks), "{robot}: {:?}", m.x_ticks);
        // x in mm: the frame spans -940 .. 670 mm.
        assert!(m.x_ticks.iter().any(|&v| v <= -800.0) && m.x_ticks.iter().any(|&v| v >= 600.0), "{:?}", m.x_ticks);
        // 1600 grid cells and 100 colour-bar steps.
        assert!(m.rects >= 1700, "{robot}: {} rects", m.rects);
        let legend = m.texts.iter().find(|t| t.starts_with("infeasible: ")).expect("the path's legend entry");
        let n: usize = legend["infeasible: ".len()..].split(' ').next().unwrap().parse().unwrap();
        assert!(legend.ends_with(" of 721 points"), "{legend}");
        bad.push(n);
    }
    // The seed circle lies inside the seed's +-2 N workspace; the literal wiring loses much of it
    // (`check circle --robot seed-literal` refuses it).
    assert_eq!(bad[0], 0);
    assert!(bad[1] > 100, "{bad:?}");
}

#[test]
fn the_workspace_map_overlays_a_path_file() {
    let dir = scratch("plots-path");
    let csv = dir.join("square.csv");
    // A 400 mm square about (-125, -110) mm, inside the seed's workspace.
    std::fs::write(&csv, "x_mm,y_mm\n-325,-310\n75,-310\n75,90\n-325,90\n-325,-310\n").unwrap();
    let svg = dir.join("w.svg");
    let out = run(
        BIN,
        &["workspace", "--nx", "30", "--ny", "30", "--path", csv.to_str().unwrap(), "--svg", svg.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m = read(&svg);
    assert!(m.has("square.csv (planned)") && m.has("infeasible: 0 of 721 points"), "{:?}", m.texts);
}

#[test]
fn workspace_refuses_an_unreadable_path_file_naming_it() {
    let dir = scratch("plots-badpath");
    let missing = dir.join("none.csv");
    let out = run(
        BIN,
        &["workspace", "--path", missing.to_str().unwrap(), "--svg", dir.join("w.svg").to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("none.csv"));
}
