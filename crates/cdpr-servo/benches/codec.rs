//! Encode and decode cost per packet (sans-IO codec only, no I/O).

use std::hint::black_box;
use std::time::Duration;

use cdpr_servo::instruction::{encode_sync_read, encode_sync_write};
use cdpr_servo::packet::encode_status;
use cdpr_servo::{Feedback, Instruction, InstructionDecoder, ServoId, StatusDecoder, StatusFlags};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn ids() -> [ServoId; 4] {
    [1, 2, 3, 4].map(|i| ServoId::new(i).expect("id"))
}

fn encode(c: &mut Criterion) {
    let mut g = c.benchmark_group("encode");
    g.throughput(Throughput::Elements(1));
    let mut buf = [0u8; 256];
    let id1 = ids()[0];
    g.bench_function("ping", |b| b.iter(|| Instruction::Ping.encode(black_box(id1), &mut buf)));
    g.bench_function("read_feedback", |b| {
        b.iter(|| Instruction::Read { address: 0x38, length: 15 }.encode(black_box(id1), &mut buf))
    });
    let goals = [1000u16, 2000, 3000, 4000].map(u16::to_le_bytes);
    g.bench_function("sync_write_4x2", |b| {
        b.iter(|| encode_sync_write(&mut buf, 0x2A, 2, ids().iter().zip(goals.iter()).map(|(i, d)| (*i, &d[..]))))
    });
    g.bench_function("sync_read_4x15", |b| b.iter(|| encode_sync_read(&mut buf, 0x38, 15, black_box(&ids()))));
    let fb = Feedback {
        position: -1234,
        speed: 50,
        load: -300,
        voltage: 121,
        temperature: 35,
        current: 20,
        ..Feedback::default()
    };
    g.bench_function("status_feedback_reply", |b| {
        b.iter(|| encode_status(&mut buf, id1, StatusFlags::NONE, &black_box(fb).encode()))
    });
    g.finish();
}

fn decode(c: &mut Criterion) {
    let mut g = c.benchmark_group("decode");
    g.throughput(Throughput::Elements(1));
    let mut reply = [0u8; 32];
    let fb = Feedback {
        position: 2048,
        speed: -100,
        load: -50,
        voltage: 121,
        temperature: 35,
        current: 20,
        ..Feedback::default()
    };
    let n = encode_status(&mut reply, ServoId::new(1).expect("id"), StatusFlags::NONE, &fb.encode()).expect("fits");
    let reply = &reply[..n];
    let mut d = StatusDecoder::new();
    g.bench_function("status_feedback_reply", |b| {
        b.iter(|| {
            d.push(black_box(reply));
            let p = d.poll().and_then(Result::ok).map(|p| Feedback::decode(p.params));
            black_box(p);
        })
    });
    let mut ins = [0u8; 64];
    let goals = [1000u16, 2000, 3000, 4000].map(u16::to_le_bytes);
    let n =
        encode_sync_write(&mut ins, 0x2A, 2, ids().iter().zip(goals.iter()).map(|(i, d)| (*i, &d[..]))).expect("fits");
    let ins = &ins[..n];
    let mut di = InstructionDecoder::new();
    g.bench_function("instruction_sync_write_4x2", |b| {
        b.iter(|| {
            di.push(black_box(ins));
            let p = di.poll().and_then(Result::ok).map(|p| Instruction::parse(&p).is_ok());
            black_box(p);
        })
    });
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! { name = benches; config = config(); targets = encode, decode }
criterion_main!(benches);
