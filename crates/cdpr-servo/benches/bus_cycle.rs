//! One control cycle for 4 servos (SYNC_WRITE of goals + SYNC_READ of the 15-byte feedback block, sent
//! in one write) against the virtual bus with wire-time emulation at 1 Mbit/s.
//!
//! The wire limit is 116 bytes = 1.16 ms per cycle, i.e. 862 cycles/s (ref §7); criterion's
//! "thrpt" line is cycles per second. Two transports:
//! * `in_process`: `VirtualLink`, the virtual bus in the client's thread, bytes released at wire time;
//! * `pty`: the `PtyServer` thread behind a real pseudo-terminal (adds two thread wake-ups per cycle).

use std::time::Duration;

use cdpr_servo::bus::BusConfig;
use cdpr_servo::link::VirtualLink;
use cdpr_servo::port::{Port, open_serial};
use cdpr_servo::transaction::Transaction;
use cdpr_servo::{Bus, PtyOptions, PtyServer, ServoId, VirtualBus};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn ids() -> [ServoId; 4] {
    ServoId::of_cables::<4>()
}

/// One control cycle through the transaction state machine the session's shells and the firmware run.
fn cycle<P: Port>(bus: &mut Bus<P>, t: &mut Transaction<4, 128>, k: &mut i32) {
    *k = (*k + 1) % 1000;
    if let Err(e) = bus.control_cycle(t, Some((&[1500 + *k; 4], &[0; 4]))) {
        panic!("cycle failed: {e}");
    }
}

fn bench(c: &mut Criterion) {
    let ids = ids();
    let mut t = Transaction::<4, 128>::new(ids, 1_000_000, 0);
    // Return delay 0 on the virtual servos (factory default, ref §2); the bus expects none either.
    let config = BusConfig {
        baud: 1_000_000,
        return_delay: Duration::ZERO,
        latency_margin: Duration::from_millis(20),
        ..BusConfig::default()
    };
    let mut g = c.benchmark_group("bus_cycle_4_servos_1mbaud");
    g.throughput(Throughput::Elements(1));

    let mut bus = Bus::new(VirtualLink::new(VirtualBus::new(&ids), true), config);
    let mut k = 0;
    g.bench_function("in_process", |b| b.iter(|| cycle(&mut bus, &mut t, &mut k)));

    let server = PtyServer::start(
        VirtualBus::new(&ids),
        PtyOptions { emulate_wire: true, baud: Some(1_000_000), ..PtyOptions::default() },
    )
    .expect("pty server");
    let port = open_serial(server.path().to_str().expect("utf-8"), 1_000_000).expect("open pty");
    let mut bus = Bus::new(port, config);
    g.bench_function("pty", |b| b.iter(|| cycle(&mut bus, &mut t, &mut k)));
    g.finish();
    drop(bus);
    let _ = server.stop();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! { name = benches; config = config(); targets = bench }
criterion_main!(benches);
