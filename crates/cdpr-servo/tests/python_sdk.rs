//! Interoperability: Feetech's own Python SDK (feetech-servo-sdk 1.0.0, module `scservo_sdk`) pings,
//! reads, writes, sync-writes and sync-reads our virtual bus over a pseudo-terminal.
//!
//! The interpreter is `$CDPR_PYTHON` (set by `scripts/test.sh`); without it a venv is made under
//! `target/feetech-venv` with `python3 -m venv` and `pip install feetech-servo-sdk==1.0.0`. The test
//! fails, never skips, if the SDK cannot be run.

use std::path::{Path, PathBuf};
use std::process::Command;

use cdpr_servo::register;
use cdpr_servo::{PtyOptions, PtyServer, ServoId, VirtualBus};

const SDK: &str = "feetech-servo-sdk==1.0.0";

fn run(cmd: &mut Command) -> Result<(), String> {
    let out = cmd.output().map_err(|e| format!("{cmd:?}: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{cmd:?} failed: {}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("CDPR_PYTHON") {
        return PathBuf::from(p);
    }
    // CARGO_TARGET_TMPDIR is <target>/tmp; the venv lives next to it.
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let venv = tmp.parent().unwrap_or(tmp).join("feetech-venv");
    let py = venv.join("bin").join("python");
    if run(Command::new(&py).args(["-c", "import scservo_sdk"])).is_err() {
        run(Command::new("python3").args(["-m", "venv"]).arg(&venv))
            .unwrap_or_else(|e| panic!("cannot create venv: {e}"));
        run(Command::new(&py).args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", SDK]))
            .unwrap_or_else(|e| panic!("cannot install {SDK}: {e}"));
    }
    py
}

#[test]
fn feetech_python_sdk_talks_to_the_virtual_bus() {
    let py = python();
    run(Command::new(&py).args(["-c", "import scservo_sdk"]))
        .unwrap_or_else(|e| panic!("scservo_sdk not importable with {py:?}: {e}"));
    let ids: Vec<ServoId> = (1..=4).filter_map(ServoId::new).collect();
    let server = PtyServer::start(VirtualBus::new(&ids), PtyOptions::default()).expect("pty server");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/sdk_interop.py");
    let out =
        Command::new(&py).arg(&script).arg(server.path()).args(["1", "2", "3", "4"]).output().expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.trim_end().ends_with("PASS"),
        "SDK script failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // What the SDK wrote is what the servos hold (last write: sync write of 500·i, speed 100·i).
    server.with_bus(|b| {
        for (i, id) in ids.iter().enumerate() {
            let s = b.servo(*id).expect("servo");
            let n = i as i32 + 1;
            assert_eq!(s.get(&register::GOAL_POSITION), 500 * n);
            assert_eq!(s.get(&register::GOAL_SPEED), 100 * n);
            assert_eq!(s.get(&register::ACCELERATION), 10 + n);
        }
    });
    let st = server.stats();
    // 4 servos: one PING + one model READ each from ping(), 2 READs per servo in the unicast part.
    assert_eq!(st.ping, 4);
    assert_eq!(st.sync_write, 1);
    assert_eq!(st.sync_read, 2);
    assert_eq!(st.read, 4 + 2 * 4);
    assert_eq!(st.decode_errors, 0);
}
