//! The live view (`--live`) read by a Foxglove WebSocket client, for `run`, `mock-bus` and `simulate`.
//!
//! The client is Python `websockets` (`scripts/live_client.py`). It connects while `run circle --mock
//! --realtime` goes on, subscribes to the scene and tension channels and checks what arrives; another
//! client stops reading and a third vanishes without a close handshake, and the run is not
//! disturbed. `mock-bus --live` serves the plant's truth the same way; `simulate --live` is paced to
//! the wall clock. The interpreter is `$CDPR_PYTHON` (set by `scripts/test.sh`, with
//! `scripts/requirements-test.txt` installed); without it a venv is made under the target dir.
//! Fails, never skips.

use std::path::{Path, PathBuf};
use std::process::Command;

use cdpr_e2e::spawn_until;

const BIN: &str = env!("CARGO_BIN_EXE_cdpr-cli");
const WEBSOCKETS: &str = "websockets==15.0.1";

fn python() -> PathBuf {
    cdpr_e2e::python(env!("CARGO_TARGET_TMPDIR"), "live-venv", "websockets", WEBSOCKETS)
}

fn client(py: &Path, url: &str, seconds: &str, extra: &[&str]) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/live_client.py");
    let out = Command::new(py)
        .arg(script)
        .args([url, seconds, "/cdpr/scene", "/cdpr/cables/tension"])
        .args(extra)
        .output()
        .expect("running the client");
    assert!(out.status.success(), "client failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("client output: {e}"))
}

#[test]
fn a_foxglove_client_sees_the_scene_and_tensions_while_the_run_goes_on() {
    let py = python();
    let args = ["run", "circle", "--mock", "--realtime", "--start=0.20,-0.10", "--laps", "0.12", "--json", "-q"];
    let (mut run, url, drain) = spawn_until(BIN, &[&args[..], &["--live", "127.0.0.1:0"]].concat(), "live view on ");
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");

    // A viewer that stops reading for 4 s (beside the others), one that goes away without closing,
    // then one that watches for 3 s.
    let stalled = {
        let (py, url) = (py.clone(), url.clone());
        std::thread::spawn(move || client(&py, &url, "4", &["--stall"]))
    };
    let gone = client(&py, &url, "0.5", &["--vanish"]);
    let seen = client(&py, &url, "3", &[]);
    let stalled = stalled.join().unwrap();
    assert!(stalled["advertised"]["/cdpr/scene"].is_object());

    let status = run.wait().unwrap();
    let mut stdout = String::new();
    std::io::Read::read_to_string(&mut run.stdout.take().unwrap(), &mut stdout).unwrap();
    let err = drain.join().unwrap();
    assert!(status.success(), "run failed: {err}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["outcome"], "completed", "{summary}");
    // No cycle was lost to the viewers: every cycle reached the writer, and the loop kept its rate
    // (the in-process wall-clock mock at 200 Hz; within 2 % even on a loaded machine).
    assert_eq!(summary["log"]["dropped"], 0, "{summary}");
    let rate = summary["achieved_rate_hz"].as_f64().unwrap();
    assert!((rate - 200.0).abs() < 4.0, "{rate} Hz");

    // Every channel of the log is advertised, with the log's schemas.
    let adv = &seen["advertised"];
    for (topic, schema) in [
        ("/cdpr/scene", "foxglove.SceneUpdate"),
        ("/cdpr/cables/tension", "cdpr.CableTensions"),
        ("/cdpr/cables/length", "cdpr.CableLengths"),
        ("/cdpr/pose/estimated", "foxglove.PoseInFrame"),
        ("/cdpr/timing", "cdpr.LoopTiming"),
        ("/cdpr/events", "foxglove.Log"),
    ] {
        assert_eq!(adv[topic]["schemaName"], schema, "{topic}: {adv}");
        assert_eq!(adv[topic]["encoding"], "json");
    }
    assert!(gone["advertised"]["/cdpr/scene"].is_object());

    // Tensions: 200 Hz for about 3 s (the run lasts ~6 s; the client joined after the first); each
    // message a cycle with four desired and four true (simulated) tensions in [0, 30] N.
    let t = &seen["topics"]["/cdpr/cables/tension"];
    let n = t["count"].as_u64().unwrap();
    assert!(n >= 200, "{n} tension messages in 3 s at 200 Hz");
    assert_eq!(t["stamps_increase"], true);
    for m in t["first"].as_array().unwrap() {
        // Planned tensions keep the controller's 0.5 N margin inside [f_min, f_max] = [1, 20] N; the
        // plant's true tensions stay taut (above the 0.5 N slack threshold) and below the supervisor's
        // 1.2 f_max = 24 N, or the run would have stopped.
        for (key, lo, hi) in [("desired", 1.5 - 1e-6, 19.5 + 1e-6), ("true", 0.5, 24.0)] {
            let f = m[key].as_array().unwrap_or_else(|| panic!("{key}: {m}"));
            assert_eq!(f.len(), 4);
            assert!(f.iter().all(|v| (lo..=hi).contains(&v.as_f64().unwrap())), "{key}: {m}");
        }
    }
    let c0 = t["first"][0]["cycle"].as_u64().unwrap();
    let c1 = t["last"]["cycle"].as_u64().unwrap();
    assert!(c1 > c0 + 100, "cycles {c0}..{c1}");

    // The scene: the robot at 30 Hz (cables as a line list of 8 points) and, although the client
    // joined late, the frame (repeated every second for late clients).
    let s = &seen["topics"]["/cdpr/scene"];
    assert!(s["count"].as_u64().unwrap() >= 45, "{s}");
    let ids = s["entities"].as_array().unwrap();
    assert!(ids.iter().any(|i| i == "robot") && ids.iter().any(|i| i == "frame"), "{ids:?}");
    let robot = s["first"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|m| m["entities"].as_array().unwrap())
        .find(|e| e["id"] == "robot")
        .unwrap();
    assert_eq!(robot["lines"][0]["points"].as_array().unwrap().len(), 8);
    assert!(seen_frame(&py, &url).is_none(), "the run is over: nothing serves {url} any more");
}

/// After the run the server is gone: connecting fails (returns the client's error text).
fn seen_frame(py: &Path, url: &str) -> Option<String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/live_client.py");
    let out = Command::new(py).arg(script).args([url, "0.2", "/cdpr/scene"]).output().unwrap();
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn mock_bus_serves_the_plants_truth_live() {
    let py = python();
    let (mut mock, url, drain) = spawn_until(BIN, &["mock-bus", "--live", "127.0.0.1:0"], "live view on ");
    let seen = client(&py, &url, "1.5", &[]);
    cdpr_e2e::signal(mock.id(), "TERM");
    assert!(mock.wait().unwrap().success());
    let _ = drain.join();

    // 50 Hz for 1.5 s: about 75 samples (40 asked, for a loaded machine) of the resting plant's true
    // tensions, the pretension it was homed at: taut (above the 0.5 N slack threshold) and below the
    // 20 N f_max; nothing desired or estimated.
    let t = &seen["topics"]["/cdpr/cables/tension"];
    assert!(t["count"].as_u64().unwrap() >= 40, "{t}");
    for m in t["first"].as_array().unwrap() {
        assert!(m["desired"].is_null() && m["estimated"].is_null(), "{m}");
        let f = m["true"].as_array().unwrap();
        assert_eq!(f.len(), 4);
        assert!(f.iter().all(|v| (0.5..=20.0).contains(&v.as_f64().unwrap())), "{m}");
    }
    let ids = seen["topics"]["/cdpr/scene"]["entities"].as_array().unwrap();
    assert!(ids.iter().any(|i| i == "robot") && ids.iter().any(|i| i == "frame"), "{ids:?}");
}

#[test]
fn simulate_live_runs_in_real_time_and_serves_the_run() {
    let py = python();
    let (mut sim, url, drain) =
        spawn_until(BIN, &["simulate", "circle", "--rate", "200", "--live", "127.0.0.1:0"], "live view on ");
    let seen = client(&py, &url, "2", &[]);
    // The lap takes 44 s in real time; the test has seen enough.
    let _ = sim.kill();
    let _ = sim.wait();
    let _ = drain.join();

    let t = &seen["topics"]["/cdpr/cables/tension"];
    let first = t["first"][0]["cycle"].as_u64().unwrap();
    let last = t["last"]["cycle"].as_u64().unwrap();
    // Paced to the wall clock: about 400 cycles of 5 ms in 2 s (unpaced, the whole lap's 8,838 cycles
    // take a fraction of a second). Bounds for a loaded machine and the client's start-up.
    assert!((200..=600).contains(&(last - first)), "cycles {first}..{last} in 2 s");
    assert!(t["count"].as_u64().unwrap() >= 200, "{t}");
    for m in t["first"].as_array().unwrap() {
        for key in ["desired", "estimated", "true", "f_max"] {
            assert_eq!(m[key].as_array().map(Vec::len), Some(4), "{key}: {m}");
        }
    }
    let ids = seen["topics"]["/cdpr/scene"]["entities"].as_array().unwrap();
    assert!(ids.iter().any(|i| i == "robot") && ids.iter().any(|i| i == "frame"), "{ids:?}");
}
