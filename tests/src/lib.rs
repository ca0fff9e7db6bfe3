//! Helpers for the end-to-end tests: spawning `cdpr-cli mock-bus` on a real pseudo-terminal, running
//! the CLI binary, reading MCAP logs (also truncated ones) into per-topic message counts, and reading
//! back SVG plots ([`svg`]).
//!
//! The tests that run the built binary live in `crates/cdpr-cli/tests/` (there Cargo builds the binary
//! and tells its path through `CARGO_BIN_EXE_cdpr-cli`) and use this crate as a dev-dependency; the
//! tests in `tests/tests/` exercise these helpers and cross-crate paths without the binary.

pub mod emulator;

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, ChildStdout, Command, Output, Stdio};
use std::time::{Duration, Instant};

use mcap::read::Options;

pub mod svg;

/// What an MCAP file holds.
#[derive(Debug, Default, Clone)]
pub struct McapContents {
    /// Messages per topic.
    pub counts: BTreeMap<String, u64>,
    /// Schema name per topic.
    pub schemas: BTreeMap<String, String>,
    /// The first message of each topic, parsed as JSON.
    pub first: BTreeMap<String, serde_json::Value>,
    /// False when the file ended early (no summary / end magic) and reading stopped at the damage.
    pub complete: bool,
}

/// Every message of `topic` in the log at `path`, in order (a cut file: up to its damage).
pub fn topic_messages(path: &Path, topic: &str) -> Vec<serde_json::Value> {
    let bytes = std::fs::read(path).unwrap_or_default();
    let Ok(stream) = mcap::MessageStream::new_with_options(&bytes, Options::IgnoreEndMagic.into()) else {
        return Vec::new();
    };
    stream
        .map_while(Result::ok)
        .filter(|m| m.channel.topic == topic)
        .filter_map(|m| serde_json::from_slice(&m.data).ok())
        .collect()
}

/// A pseudo-terminal to give a child as its stdin (a user's terminal, for the code paths that ask
/// `is_terminal()`): keep the returned master open while the child runs.
pub fn terminal_stdin() -> (serialport::TTYPort, std::process::Stdio) {
    use std::os::fd::{FromRawFd, IntoRawFd};
    let (master, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    // SAFETY: the descriptor is the slave's own, handed over whole (`into_raw_fd` gives up ownership).
    let stdin = unsafe { std::fs::File::from_raw_fd(slave.into_raw_fd()) };
    (master, std::process::Stdio::from(stdin))
}

/// Reads an MCAP file with the mcap crate's reader. A file without its end (a killed writer) is read
/// up to the last complete record; `complete` tells which case it was. Fails if nothing can be read.
pub fn read_mcap(path: &Path) -> Result<McapContents, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = McapContents { complete: true, ..McapContents::default() };
    if let Err(e) = collect(&bytes, Default::default(), &mut out) {
        out = McapContents::default();
        collect(&bytes, Options::IgnoreEndMagic.into(), &mut out)
            .map_err(|e2| format!("{}: {e}; lenient: {e2}", path.display()))?;
        out.complete = false;
    }
    Ok(out)
}

fn collect(bytes: &[u8], opts: enumset::EnumSet<Options>, out: &mut McapContents) -> Result<(), String> {
    let stream = mcap::MessageStream::new_with_options(bytes, opts).map_err(|e| e.to_string())?;
    for m in stream {
        match m {
            Ok(m) => {
                let topic = m.channel.topic.clone();
                *out.counts.entry(topic.clone()).or_insert(0) += 1;
                if let Some(s) = &m.channel.schema {
                    out.schemas.entry(topic.clone()).or_insert_with(|| s.name.clone());
                }
                if let std::collections::btree_map::Entry::Vacant(e) = out.first.entry(topic.clone()) {
                    let v = serde_json::from_slice(&m.data)
                        .map_err(|err| format!("{topic}: message is not JSON: {err}"))?;
                    e.insert(v);
                }
            }
            // Damage at the end of a killed file: keep what was read, unless it was nothing.
            Err(e) if opts.contains(Options::IgnoreEndMagic) && !out.counts.is_empty() => {
                let _ = e;
                return Ok(());
            }
            Err(e) => return Err(e.to_string()),
        }
    }
    Ok(())
}

/// A `cdpr-cli mock-bus` child process and its pty path.
pub struct MockBus {
    child: Child,
    stdout: BufReader<ChildStdout>,
    /// The pty the mock serves.
    pub path: String,
}

impl MockBus {
    /// Starts `bin mock-bus ARGS` and waits for the pty path on its first stdout line.
    pub fn spawn(bin: &str, args: &[&str]) -> MockBus {
        let mut child = Command::new(bin)
            .arg("mock-bus")
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawning cdpr-cli mock-bus");
        let mut stdout = BufReader::new(child.stdout.take().expect("piped stdout"));
        let mut line = String::new();
        stdout.read_line(&mut line).expect("reading the pty path");
        let path = line.trim().to_string();
        assert!(path.starts_with('/'), "mock-bus printed `{path}` instead of a pty path");
        MockBus { child, stdout, path }
    }

    /// The process id (to send signals).
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGTERM, then the instruction counts the mock prints as its last line.
    pub fn stop(mut self) -> serde_json::Value {
        signal(self.child.id(), "TERM");
        let mut rest = String::new();
        let _ = self.stdout.read_to_string(&mut rest);
        let status = self.child.wait().expect("waiting for mock-bus");
        assert!(status.success(), "mock-bus exited with {status}");
        serde_json::from_str(rest.trim()).unwrap_or_else(|e| panic!("mock-bus stats `{rest}`: {e}"))
    }

    /// SIGKILL (the mock dies as if the adapter were unplugged).
    pub fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for MockBus {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Sends a signal (`TERM`, `INT`, `KILL`) with kill(1).
pub fn signal(pid: u32, name: &str) {
    let _ = Command::new("kill").arg(format!("-{name}")).arg(pid.to_string()).status();
}

/// Runs `bin ARGS` to completion with a time limit; stdin is closed, stdout and stderr are collected
/// by reader threads (so a chatty child never blocks on a full pipe).
pub fn run(bin: &str, args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(bin)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawning cdpr-cli");
    let mut out = child.stdout.take().expect("piped stdout");
    let mut err = child.stderr.take().expect("piped stderr");
    let t_out = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = out.read_to_end(&mut v);
        v
    });
    let t_err = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = err.read_to_end(&mut v);
        v
    });
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("polling the child") {
            break s;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            panic!("cdpr-cli {args:?} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Output { status, stdout: t_out.join().unwrap_or_default(), stderr: t_err.join().unwrap_or_default() }
}

/// Stdout parsed as JSON (the `--json` summary).
pub fn json_stdout(out: &Output) -> serde_json::Value {
    let s = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(&s)
        .unwrap_or_else(|e| panic!("stdout is not JSON ({e}):\n{s}\nstderr:\n{}", String::from_utf8_lossy(&out.stderr)))
}

/// A fresh scratch directory under the target dir.
pub fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("cdpr-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("creating a scratch dir");
    d
}

/// The Python of the tests that drive third-party Python tools: `$CDPR_PYTHON` (set by
/// `scripts/test.sh`, with `scripts/requirements-test.txt` installed), else a venv `name` under the
/// target dir (`target_tmp` is the test's `CARGO_TARGET_TMPDIR`) with `package` installed unless
/// `module` already imports. Panics (fails the test, never skips) when it cannot be made.
pub fn python(target_tmp: &str, name: &str, module: &str, package: &str) -> std::path::PathBuf {
    if let Some(p) = std::env::var_os("CDPR_PYTHON") {
        return p.into();
    }
    // Two tests of one binary asking at once would both make the venv; one makes it, the other waits.
    static MAKING: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one = MAKING.lock().unwrap_or_else(|e| e.into_inner());
    let ok = |cmd: &mut Command| cmd.output().map(|o| o.status.success()).unwrap_or(false);
    let tmp = Path::new(target_tmp);
    let venv = tmp.parent().unwrap_or(tmp).join(name);
    let py = venv.join("bin").join("python");
    if !ok(Command::new(&py).args(["-c", &format!("import {module}")])) {
        assert!(ok(Command::new("python3").args(["-m", "venv"]).arg(&venv)), "cannot create a venv at {venv:?}");
        assert!(
            ok(Command::new(&py).args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", package])),
            "cannot install {package}"
        );
    }
    py
}

/// Starts `bin ARGS` with stderr read by a thread, and waits (up to 60 s) for a stderr line holding
/// `marker`: returns the child, the first word after the marker, and the thread (joined: all stderr).
pub fn spawn_until(bin: &str, args: &[&str], marker: &str) -> (Child, String, std::thread::JoinHandle<String>) {
    let mut child = Command::new(bin)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("starting {bin}: {e}"));
    let (tx, rx) = std::sync::mpsc::channel();
    let stderr = child.stderr.take().expect("piped stderr");
    let wanted = marker.to_string();
    let drain = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(rest) = line.split(wanted.as_str()).nth(1) {
                let _ = tx.send(rest.split_whitespace().next().unwrap_or("").to_string());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let word = rx.recv_timeout(Duration::from_secs(60)).unwrap_or_else(|_| panic!("{args:?}: no `{marker}` on stderr"));
    (child, word, drain)
}

/// Runs `bin ARGS` and kills it with SIGKILL after `after` (no handler runs: a writer never finishes
/// its file), then reaps it.
pub fn run_killed(bin: &str, args: &[&str], after: Duration) {
    let mut child = Command::new(bin)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("starting {bin}: {e}"));
    std::thread::sleep(after);
    let _ = child.kill();
    let _ = child.wait();
}
