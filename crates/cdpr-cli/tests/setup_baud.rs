//! `setup --new-baud` end to end: over the pty of `cdpr-cli mock-bus` the command writes the baud code,
//! opens the port again at the new rate and pings every servo there; with `--mock` it says that the
//! in-process mock cannot check the rate and reads register 6 back instead.
//!
//! A pty ignores the baud rate (ref §9), so over `mock-bus` every servo still answers after the switch:
//! this test shows the reopen-and-ping path and the report, not a rate mismatch. The message for
//! servos that stay silent at the new rate is unit-tested in `src/setup.rs`.

use std::time::Duration;

use cdpr_e2e::{MockBus, json_stdout, run};

const BIN: &str = env!("CARGO_BIN_EXE_cdpr-cli");

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn new_baud_over_the_pty_mock_reopens_at_the_new_rate_and_pings_every_servo() {
    let mock = MockBus::spawn(BIN, &[]);
    let out = run(
        BIN,
        &["setup", "--port", &mock.path, "--ids", "1-4", "--new-baud", "500000", "--no-multi-turn", "--yes"],
        Duration::from_secs(60),
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{err}");
    let s = json_stdout(&out);
    assert_eq!(s["new_baud_check"]["baud"], 500_000, "{s}");
    assert_eq!(s["new_baud_check"]["answered"], serde_json::json!([1, 2, 3, 4]), "{s}");
    assert!(err.contains("every servo answers at 500000 bit/s"), "{err}");
    // The servos now hold baud code 1 (500 000 bit/s, ref §3) and the EEPROM lock is closed again.
    let scan = run(
        BIN,
        &["scan", "--port", &mock.path, "--baud", "500000", "--ids", "1-4", "--json"],
        Duration::from_secs(60),
    );
    let stats = mock.stop();
    assert!(scan.status.success(), "{}", stderr(&scan));
    let found = json_stdout(&scan);
    let codes: Vec<u64> = found.as_array().unwrap().iter().map(|f| f["baud_code"].as_u64().unwrap()).collect();
    assert_eq!(codes, [1, 1, 1, 1], "{found}");
    assert_eq!(stats["goal_position_writes"], 0, "setup writes no goal: {stats}");
}

#[test]
fn new_baud_on_the_in_process_mock_says_it_cannot_check_the_rate() {
    let out = run(BIN, &["setup", "--mock", "--ids", "1-4", "--new-baud", "115200", "--yes"], Duration::from_secs(60));
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{err}");
    assert!(err.contains("--mock does not model the baud rate"), "{err}");
    let s = json_stdout(&out);
    assert_eq!(s["new_baud_check"]["baud"], 115_200, "{s}");
}
