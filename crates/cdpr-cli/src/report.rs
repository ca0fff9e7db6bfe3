//! `report RUN.mcap [--out DIR]`: a run's summary and plots from the log `run --log` wrote.
//!
//! Plots of lengths, tensions, pose error and loop timing; also from a log cut short by a kill.
//! The summary is recomputed from the per-cycle messages with the same definitions as `run`'s (the
//! same percentiles, errors against the same set pose, the same tension ranges), so on a complete
//! log the two agree; what only `run` knew (bus retries, CPU time) is not in the log and not here.
//! The outcome is the log's typed outcome record (`/cdpr/outcome`, docs/logs.md); a log without one
//! (a run killed before it ended) is reported as ended early.

use std::path::{Path, PathBuf};

use clap::Args;
use plotters::style::RGBColor;
use serde::Serialize;

use crate::args::robot as robot_arg;
use crate::exit;
use crate::plot::{self, Figure, Limit, PALETTE, Panel, Series};
use crate::run_log::{self, Placement, RunLog};
use cdpr_host::stats::{MinMax, Percentiles, percentiles_us};

/// `report` options.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// The MCAP log of a run (`run ... --log FILE.mcap`).
    pub log: PathBuf,
    /// Folder for the plots (default: `<log>-report` beside the log).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The summary of a logged run (`--json`: this object). Units as in `run`'s summary.
#[derive(Serialize, Debug)]
struct Summary {
    log: String,
    /// The file has its summary section and end magic; false for a run killed before it finished.
    complete: bool,
    robot: Option<String>,
    control: Option<String>,
    /// `completed`, `interrupted`, `safety_stop`, `ended_early` (fewer cycles than planned, no stop
    /// event: a lost port, or a log cut short).
    outcome: String,
    message: Option<String>,
    samples: usize,
    plan_samples: Option<usize>,
    duration_s: f64,
    rate_hz: Option<f64>,
    achieved_rate_hz: f64,
    jitter_us: Percentiles,
    period_us: Percentiles,
    bus_time_us: Percentiles,
    compute_us: Percentiles,
    max_tracking_error_m: f64,
    rms_tracking_error_m: f64,
    max_true_error_m: Option<f64>,
    rms_true_error_m: Option<f64>,
    tension_desired_n: Option<MinMax>,
    tension_estimated_n: Option<MinMax>,
    tension_true_n: Option<MinMax>,
    slack_samples: usize,
    over_tension_samples: usize,
    saturated_samples: usize,
    infeasible_samples: usize,
    goal_mismatch_samples: usize,
    estimate_lost_samples: usize,
    /// Warning and error events, in order (stops, interrupts, torque release).
    faults: Vec<String>,
    /// The plots written.
    plots: Vec<String>,
}

/// Runs `report`.
pub fn run(a: &ReportArgs) -> anyhow::Result<u8> {
    let log = run_log::read(&a.log)?;
    let dir = a.out.clone().unwrap_or_else(|| default_dir(&a.log));
    std::fs::create_dir_all(&dir).map_err(|e| exit::coded(exit::ERROR, format!("{}: {e}", dir.display())))?;
    let limits = Limits::of(&log);
    let mut plots = Vec::new();
    for (name, fig) in figures(&log, &limits) {
        let file = dir.join(format!("{name}.svg"));
        std::fs::write(&file, fig.svg()?).map_err(|e| exit::coded(exit::ERROR, format!("{}: {e}", file.display())))?;
        plots.push(file.display().to_string());
    }
    let s = summarise(&log, limits.lc, plots);
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        print_human(&s);
    }
    if !log.complete {
        eprintln!(
            "cdpr-cli: {}: the log was cut short (no summary section); read up to its last complete record",
            s.log
        );
    }
    if limits.from.is_none() {
        eprintln!(
            "cdpr-cli: the log names no limits and its robot is not at hand: plots without f_min/f_max and length limits"
        );
    }
    eprintln!("cdpr-cli: wrote {} plots to {}", s.plots.len(), dir.display());
    Ok(exit::OK)
}

fn default_dir(log: &Path) -> PathBuf {
    let stem = log.file_stem().map_or("run".into(), |s| s.to_string_lossy().into_owned());
    log.with_file_name(format!("{stem}-report"))
}

/// The robot's limits per cable (N, m): from the log's metadata, else from the robot it names.
struct Limits {
    f_min: Vec<f64>,
    f_max: Vec<f64>,
    l_min: Vec<f64>,
    l_max: Vec<f64>,
    /// Characteristic length, m: the tracking error weighs rotation by it, as the cycle does.
    lc: Option<f64>,
    /// Where they came from (`None`: not known, none drawn).
    from: Option<&'static str>,
}

impl Limits {
    fn of(log: &RunLog) -> Limits {
        let arrays = ["f_min_n", "f_max_n", "length_min_m", "length_max_m"].map(|k| log.meta_array(k));
        if let [Some(f_min), Some(f_max), Some(l_min), Some(l_max)] = arrays {
            let lc = log.meta.get("characteristic_length_m").and_then(|v| v.parse().ok());
            return Limits { f_min, f_max, l_min, l_max, lc, from: Some("log") };
        }
        // Older logs name only the robot: the built-in ones (or a file still at hand) give the limits.
        if let Some(Ok(r)) = log.meta.get("robot").map(|name| robot_arg::load_any(Some(name))) {
            let (cables, lc) =
                cdpr_core::with_any_robot!(&r.robot, x => (x.cables().to_vec(), x.characteristic_length()));
            let get = |f: fn(&cdpr_core::robot::Cable) -> f64| cables.iter().map(f).collect();
            return Limits {
                f_min: get(|c| c.f_min),
                f_max: get(|c| c.f_max),
                l_min: get(|c| c.length_min),
                l_max: get(|c| c.length_max),
                lc: Some(lc),
                from: Some("robot"),
            };
        }
        Limits { f_min: vec![], f_max: vec![], l_min: vec![], l_max: vec![], lc: None, from: None }
    }
}

/// The summary; `lc` (m) weighs rotation in the tracking error as `cdpr_core::cycle::pose_distance`
/// does (without it, translation only).
fn summarise(log: &RunLog, lc: Option<f64>, plots: Vec<String>) -> Summary {
    let n = log.len();
    let plan_samples = log.meta.get("plan_samples").and_then(|s| s.parse::<usize>().ok()).filter(|&p| p > 0);
    let faults: Vec<String> = log.events.iter().filter(|e| e.1 >= 3).map(|e| e.2.clone()).collect();
    // The run's own outcome record; a log without one was cut short (or its run lost the bus).
    let (outcome, message) = match &log.outcome {
        Some((o, m)) => (o.clone(), m.clone()),
        None => {
            let why = if log.complete { "no outcome record" } else { "the log was cut short" };
            (
                "ended_early".to_string(),
                Some(format!("{n} of {} planned cycles; {why}", plan_samples.map_or("?".into(), |p| p.to_string()))),
            )
        }
    };
    let duration = if n > 1 { log.t[n - 1] - log.t[0] } else { 0.0 };
    let mut periods: Vec<f64> = log.period.iter().skip(1).copied().collect();
    let err = |a: &[Placement], b: &[Placement], lc: f64| -> (f64, f64) {
        let e: Vec<f64> = a.iter().zip(b).map(|(p, q)| p.distance(q).max(p.angle_to(q) * lc)).collect();
        let max = e.iter().copied().fold(0.0, f64::max);
        (max, (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt())
    };
    // The cycle's own tracking error where the log has it (`run` writes it); older logs, from the poses.
    let (track_max, track_rms) = if log.tracking.is_empty() {
        err(&log.pose_set, &log.pose_est, lc.unwrap_or(0.0))
    } else {
        let max = log.tracking.iter().copied().fold(0.0, f64::max);
        (max, (log.tracking.iter().map(|x| x * x).sum::<f64>() / log.tracking.len() as f64).sqrt())
    };
    // `run`'s true error is the translation only.
    let truth = (!log.pose_true.is_empty()).then(|| err(&log.pose_true, &log.pose_set, 0.0));
    let range = |rows: &[Vec<f64>], whole: bool| -> Option<MinMax> {
        // `run` takes the planned tensions only from cycles where all of them are finite.
        let vals = rows
            .iter()
            .filter(|r| !whole || r.iter().all(|x| x.is_finite()))
            .flatten()
            .copied()
            .filter(|x| x.is_finite());
        vals.fold(None, |m: Option<MinMax>, x| {
            Some(m.map_or(MinMax { min: x, max: x }, |m| MinMax { min: m.min.min(x), max: m.max.max(x) }))
        })
    };
    let count = |i: usize| log.flags.iter().filter(|f| f[i]).count();
    Summary {
        log: log.path.display().to_string(),
        complete: log.complete,
        robot: log.meta.get("robot").cloned(),
        control: log.meta.get("control").cloned(),
        outcome,
        message,
        samples: n,
        plan_samples,
        duration_s: duration,
        rate_hz: log.meta.get("rate_hz").and_then(|r| r.parse().ok()),
        achieved_rate_hz: if duration > 0.0 { (n - 1) as f64 / duration } else { 0.0 },
        jitter_us: percentiles_us(&mut log.jitter.clone()),
        period_us: percentiles_us(&mut periods),
        bus_time_us: percentiles_us(&mut log.bus_time.clone()),
        compute_us: percentiles_us(&mut log.compute_time.clone()),
        max_tracking_error_m: track_max,
        rms_tracking_error_m: track_rms,
        max_true_error_m: truth.map(|t| t.0),
        rms_true_error_m: truth.map(|t| t.1),
        tension_desired_n: range(&log.desired, true),
        tension_estimated_n: range(&log.estimated, false),
        tension_true_n: range(&log.truth, false),
        slack_samples: count(0),
        over_tension_samples: count(1),
        saturated_samples: count(2),
        infeasible_samples: count(3),
        goal_mismatch_samples: count(4),
        estimate_lost_samples: count(5),
        faults,
        plots,
    }
}

fn print_human(s: &Summary) {
    outln!(
        "log               {}{}",
        s.log,
        if s.complete { "" } else { " (cut short: read up to its last complete record)" }
    );
    outln!("outcome           {}{}", s.outcome, s.message.as_ref().map_or(String::new(), |m| format!(" ({m})")));
    outln!("robot             {} ({} control)", s.robot.as_deref().unwrap_or("?"), s.control.as_deref().unwrap_or("?"));
    outln!(
        "samples           {} of {} planned, {:.2} s",
        s.samples,
        s.plan_samples.map_or("?".into(), |p| p.to_string()),
        s.duration_s
    );
    outln!(
        "rate              {:.1} Hz achieved of {}",
        s.achieved_rate_hz,
        s.rate_hz.map_or("?".into(), |r| format!("{r:.1} Hz"))
    );
    outln!(
        "jitter            p50 {:.0} us, p99 {:.0} us, max {:.0} us",
        s.jitter_us.p50,
        s.jitter_us.p99,
        s.jitter_us.max
    );
    outln!("bus               cycle p50 {:.0} us, p99 {:.0} us", s.bus_time_us.p50, s.bus_time_us.p99);
    outln!(
        "compute           p50 {:.0} us, p99 {:.0} us per cycle (controller, FK, supervision)",
        s.compute_us.p50,
        s.compute_us.p99
    );
    outln!(
        "tracking error    max {:.3} mm, rms {:.3} mm (FK on encoders)",
        s.max_tracking_error_m * 1e3,
        s.rms_tracking_error_m * 1e3
    );
    if let (Some(m), Some(r)) = (s.max_true_error_m, s.rms_true_error_m) {
        outln!("true error        max {:.3} mm, rms {:.3} mm (simulator)", m * 1e3, r * 1e3);
    }
    for (name, t) in
        [("desired", &s.tension_desired_n), ("estimated", &s.tension_estimated_n), ("true", &s.tension_true_n)]
    {
        if let Some(t) = t {
            outln!("tension {name:<10}{:.2} .. {:.2} N", t.min, t.max);
        }
    }
    outln!("slack samples     {}", s.slack_samples);
    outln!("faults            {}", if s.faults.is_empty() { "none".to_string() } else { s.faults.join("; ") });
    for p in &s.plots {
        outln!("plot              {p}");
    }
}

/// Lengths, tensions (2 x 2 panels, one per cable), pose error and loop timing against t.
fn figures(log: &RunLog, lim: &Limits) -> Vec<(&'static str, Figure)> {
    let idx = plot::decimate(log.len(), 2000);
    let t = |k: usize| log.t[k];
    let line = |name: &str, colour: RGBColor, get: &dyn Fn(usize) -> f64| {
        Series::new(name, idx.iter().map(|&k| (t(k), get(k))).collect(), colour)
    };
    let grey = RGBColor(90, 90, 90);
    let robot = log.meta.get("robot").map_or("?", String::as_str);
    let per_cable = |i: usize, values: &[f64], name: &str, unit: &str, scale: f64| -> Vec<Limit> {
        values
            .get(i)
            .map(|v| Limit {
                name: format!("{name} = {} {unit}", plot::tick(v * scale)),
                value: v * scale,
                colour: grey,
            })
            .into_iter()
            .collect()
    };
    let cables = |y_label: &str, f: &dyn Fn(usize) -> (Vec<Series>, Vec<Limit>)| -> Vec<Panel> {
        (0..log.cables())
            .map(|i| {
                let (series, limits) = f(i);
                Panel {
                    caption: format!("cable {}", i + 1),
                    x_label: "t [s]".into(),
                    y_label: y_label.into(),
                    series,
                    limits,
                }
            })
            .collect()
    };
    let lengths = cables("length [mm]", &|i| {
        (
            vec![
                line("commanded", PALETTE[0], &|k| log.commanded[k][i] * 1e3).width(2),
                line("measured (encoders)", PALETTE[4], &|k| log.measured[k][i] * 1e3),
            ],
            [per_cable(i, &lim.l_min, "L_min", "mm", 1e3), per_cable(i, &lim.l_max, "L_max", "mm", 1e3)].concat(),
        )
    });
    let tensions = cables("tension [N]", &|i| {
        let mut s = vec![
            line("desired", PALETTE[0], &|k| log.desired[k][i]).width(2),
            line("estimated", PALETTE[4], &|k| log.estimated[k][i]),
        ];
        if !log.truth.is_empty() {
            s.push(line("true (simulator)", RGBColor(0, 0, 0), &|k| log.truth[k][i]));
        }
        (s, [per_cable(i, &lim.f_min, "f_min", "N", 1.0), per_cable(i, &lim.f_max, "f_max", "N", 1.0)].concat())
    });
    let zero = || vec![Limit { name: "0 mm".into(), value: 0.0, colour: grey }];
    // A spatial robot's path leaves the plane z = 0: its height error too.
    let spatial = log.pose_set.iter().any(|p| p.position[2] != 0.0);
    let axes: &[(&str, usize)] = if spatial { &[("dX", 0), ("dY", 1), ("dZ", 2)] } else { &[("dX", 0), ("dY", 1)] };
    let mut error = vec![Panel {
        caption: "tracking error: estimate (FK on encoders) minus set pose".into(),
        x_label: "t [s]".into(),
        y_label: "error [mm]".into(),
        series: axes
            .iter()
            .map(|&(name, j)| line(name, PALETTE[j], &diff_mm(&log.pose_est, &log.pose_set, j)))
            .collect(),
        limits: zero(),
    }];
    if !log.pose_true.is_empty() {
        error.push(Panel {
            caption: "true error: simulator's pose minus set pose".into(),
            x_label: "t [s]".into(),
            y_label: "error [mm]".into(),
            series: axes
                .iter()
                .map(|&(name, j)| line(name, PALETTE[j], &diff_mm(&log.pose_true, &log.pose_set, j)))
                .collect(),
            limits: zero(),
        });
    }
    let rate = log.meta.get("rate_hz").and_then(|r| r.parse::<f64>().ok()).filter(|r| *r > 0.0);
    let timing = vec![
        Panel {
            caption: "period (start to start)".into(),
            x_label: "t [s]".into(),
            y_label: "period [ms]".into(),
            series: vec![line("period", PALETTE[0], &to_ms(&log.period))],
            limits: rate
                .map(|r| Limit { name: format!("T = {} ms", plot::tick(1e3 / r)), value: 1e3 / r, colour: grey })
                .into_iter()
                .collect(),
        },
        Panel {
            caption: "jitter, bus transaction, compute".into(),
            x_label: "t [s]".into(),
            y_label: "time [ms]".into(),
            series: vec![
                line("jitter", PALETTE[1], &to_ms(&log.jitter)),
                line("bus", PALETTE[2], &to_ms(&log.bus_time)),
                line("compute", PALETTE[3], &to_ms(&log.compute_time)),
            ],
            limits: vec![Limit { name: "0 ms".into(), value: 0.0, colour: grey }],
        },
    ];
    let grid = |title: String, panels: Vec<Panel>| {
        // Four cables in a 2 x 2 grid; one or two panels stacked, wider.
        let (columns, panel_size) = if panels.len() > 2 { (2, (640, 340)) } else { (1, (900, 340)) };
        Figure { title, panels, columns, panel_size }
    };
    vec![
        ("lengths", grid(format!("Cable lengths ({robot})"), lengths)),
        (
            "tensions",
            grid(
                format!(
                    "Cable tensions: desired, estimated{} ({robot})",
                    if log.truth.is_empty() { "" } else { ", true" }
                ),
                tensions,
            ),
        ),
        ("error", grid(format!("Pose error ({robot})"), error)),
        ("timing", grid("Loop timing".into(), timing)),
    ]
}

/// Component `j` of `a - b` at sample k, mm.
fn diff_mm<'a>(a: &'a [Placement], b: &'a [Placement], j: usize) -> impl Fn(usize) -> f64 + 'a {
    move |k| (a[k].position[j] - b[k].position[j]) * 1e3
}

/// Sample k of `v` (s), ms.
fn to_ms(v: &[f64]) -> impl Fn(usize) -> f64 + '_ {
    move |k| v[k] * 1e3
}
