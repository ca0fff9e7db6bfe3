//! Third-party tools against `cdpr-cli mock-bus`: Feetech's own Python SDK (feetech-servo-sdk 1.0.0,
//! module `scservo_sdk`) pings servos 1-4 on the mock's pty and reads their feedback, as it would on a
//! USB-RS485 adapter. The interpreter is `$CDPR_PYTHON` (set by `scripts/test.sh`); without it a venv is
//! made under `target/feetech-venv` (as cdpr-servo's interoperability test does). Fails, never skips.

use std::path::PathBuf;
use std::process::Command;

use cdpr_e2e::MockBus;

const BIN: &str = env!("CARGO_BIN_EXE_cdpr-cli");
const SDK: &str = "feetech-servo-sdk==1.0.0";

fn python() -> PathBuf {
    cdpr_e2e::python(env!("CARGO_TARGET_TMPDIR"), "feetech-venv", "scservo_sdk", SDK)
}

const SCRIPT: &str = r#"
import sys
import scservo_sdk as sdk
port = sdk.PortHandler(sys.argv[1])
assert port.openPort() and port.setBaudRate(1000000)
ph = sdk.PacketHandler(0)
for i in (1, 2, 3, 4):
    model, res, err = ph.ping(port, i)
    assert res == sdk.COMM_SUCCESS and err == 0, (i, res, err)
    lo, hi, res, err = ph.read2ByteTxRx(port, i, 9)[0], ph.read2ByteTxRx(port, i, 11)[0], 0, 0
    pos, res, err = ph.read2ByteTxRx(port, i, 56)
    assert res == sdk.COMM_SUCCESS, (i, res)
    volt, res, err = ph.read1ByteTxRx(port, i, 62)
    print("servo %d model %d limits %d/%d position %d voltage %.1f" % (i, model, lo, hi, sdk.SCS_TOHOST(pos, 15), volt / 10.0))
print("PASS")
"#;

#[test]
fn feetech_python_sdk_reads_the_mock_bus() {
    let py = python();
    let mock = MockBus::spawn(BIN, &[]);
    let out = Command::new(&py).args(["-c", SCRIPT, &mock.path]).output().expect("running python");
    let stats = mock.stop();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.trim_end().ends_with("PASS"),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Multi-turn mode (angle limits 0/0) as after `setup`; positions are the simulator's winch steps.
    assert_eq!(stdout.matches("limits 0/0").count(), 4, "{stdout}");
    assert_eq!(stats["ping"], 4, "{stats}");
    assert_eq!(stats["decode_errors"], 0, "{stats}");
}
