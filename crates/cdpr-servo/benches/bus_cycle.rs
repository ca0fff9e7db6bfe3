//! One control cycle for 4 servos (SYNC_WRITE of goals + SYNC_READ of the 15-byte feedback block, sent
//! in one write) against the virtual bus with wire-time emulation at 1 Mbit/s.
//!
//! The wire limit is 116 bytes = 1.16 ms per cycle, i.e. 862 cycles/s (ref §7); criterion's
//! "thrpt" line is cycles per second. Two transports:
//! * `in_process`: `VirtualLink`, the virtual bus in the client's thread, bytes released at wire time;
//! * `pty`: the `PtyServer` thread behind a real pseudo-terminal (adds two thread wake-ups per cycle).

use std::time::Duration;

use cdpr_servo::bus::{BusConfig, Goal};
use cdpr_servo::link::VirtualLink;
use cdpr_servo::port::{Port, open_serial};
use cdpr_servo::{Bus, Feedback, PtyOptions, PtyServer, ServoId, VirtualBus};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn ids() -> Vec<ServoId> {
    (1..=4).filter_map(ServoId::new).collect()
}

fn cycle<P: Port>(
    bus: &mut Bus<P>,
    goals: &mut [(ServoId, Goal)],
    ids: &[ServoId],
    fb: &mut [Feedback; 4],
    k: &mut i32,
) {
    *k = (*k + 1) % 1000;
    for (_, g) in goals.iter_mut() {
        g.position = 1500 + *k;
    }
    if let Err(e) = bus.cycle(goals, ids, fb) {
        panic!("cycle failed: {e}");
    }
}

fn bench(c: &mut Criterion) {
    let ids = ids();
    let mut goals: Vec<_> = ids.iter().map(|&i| (i, Goal { position: 2048, ..Goal::default() })).collect();
    let mut fb = [Feedback::default(); 4];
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
    g.bench_function("in_process", |b| b.iter(|| cycle(&mut bus, &mut goals, &ids, &mut fb, &mut k)));

    let server = PtyServer::start(
        VirtualBus::new(&ids),
        PtyOptions { emulate_wire: true, baud: Some(1_000_000), ..PtyOptions::default() },
    )
    .expect("pty server");
    let port = open_serial(server.path().to_str().expect("utf-8"), 1_000_000).expect("open pty");
    let mut bus = Bus::new(port, config);
    g.bench_function("pty", |b| b.iter(|| cycle(&mut bus, &mut goals, &ids, &mut fb, &mut k)));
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
