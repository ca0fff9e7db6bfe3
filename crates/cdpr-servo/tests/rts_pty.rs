//! RS485 direction control by RTS (`port::open_serial_with`) on a real pseudo-terminal: a pty may
//! refuse the modem-line ioctl (ENOTTY, ref §9), and then the open fails with an error that names the
//! port and RTS; if it accepts it, the bus works through the RTS sequencing as without it.

use std::time::Duration;

use cdpr_servo::port::{RtsDirection, SerialOptions, open_serial_with};
use cdpr_servo::{Bus, BusConfig, PtyOptions, PtyServer, ServoId, VirtualBus};

#[test]
fn rts_direction_on_a_pty_either_fails_clearly_at_open_or_pings() {
    let id = ServoId::new(1).expect("valid id");
    let server = PtyServer::start(VirtualBus::new(&[id]), PtyOptions::default()).expect("pty server starts");
    let path = server.path().to_str().expect("utf-8 path").to_string();
    let options = SerialOptions { rts_direction: Some(RtsDirection::one_byte(true, 1_000_000)) };
    match open_serial_with(&path, 1_000_000, &options) {
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(&path) && msg.contains("RTS"), "the error names the port and RTS: {msg}");
            eprintln!("pty refuses RTS, as expected: {msg}");
        }
        Ok(port) => {
            assert_eq!(port.direction(), options.rts_direction);
            let config = BusConfig { latency_margin: Duration::from_millis(20), ..BusConfig::default() };
            let mut bus = Bus::new(port, config);
            bus.ping(id).expect("servo 1 answers through the RTS-switched port");
        }
    }
    server.stop().expect("server stops");
}

#[test]
fn without_rts_direction_open_serial_with_behaves_like_open_serial() {
    let id = ServoId::new(1).expect("valid id");
    let server = PtyServer::start(VirtualBus::new(&[id]), PtyOptions::default()).expect("pty server starts");
    let path = server.path().to_str().expect("utf-8 path").to_string();
    let port = open_serial_with(&path, 1_000_000, &SerialOptions::default()).expect("a pty opens without RTS");
    assert_eq!(port.direction(), None);
    let config = BusConfig { latency_margin: Duration::from_millis(20), ..BusConfig::default() };
    Bus::new(port, config).ping(id).expect("servo 1 answers");
    server.stop().expect("server stops");
}
