//! Float micro-benchmark: cycles per f32 mul+add, div and sqrt, as linked (with or without feature avr-libc-float).
//!
//! Prints `mul_add=.. div=.. sqrt=.. loop=..` (cycles per iteration over 100 iterations; `loop`
//! is the bare loop, not subtracted), then the
//! results' bits (identical under both linkings) and `sqrt64_ok`, then spins.
#![no_std]
#![no_main]
#![feature(core_float_math)]
// (f64 sqrt, for the guard below, needs the same feature)

mod common;

use core::hint::black_box;

use cdpr_firmware::Board;
use cdpr_fw_mega::Mega;
use common::{put_kv, report};

const N: u32 = 100;

#[avr_device::entry]
fn main() -> ! {
    let mut board = Mega::take();
    let (x, y) = (black_box(1.000_1f32), black_box(0.5f32));

    let t0 = board.cycles();
    let mut acc = black_box(0.0f32);
    for _ in 0..N {
        acc = black_box(acc * x + y);
    }
    let mul_add = board.cycles().wrapping_sub(t0) / N;

    let t0 = board.cycles();
    let mut q = black_box(1.0e30f32);
    for _ in 0..N {
        q = black_box(q / x);
    }
    let div = board.cycles().wrapping_sub(t0) / N;

    let t0 = board.cycles();
    let mut s = black_box(0.0f32);
    for _ in 0..N {
        s = black_box(core::f32::math::sqrt(black_box(y)));
    }
    let sqrt = board.cycles().wrapping_sub(t0) / N;

    // the same loops' skeleton without the float op, to subtract
    let t0 = board.cycles();
    let mut z = black_box(0.0f32);
    for _ in 0..N {
        z = black_box(z);
    }
    let overhead = board.cycles().wrapping_sub(t0) / N;

    put_kv(&mut board, b"mul_add", mul_add);
    put_kv(&mut board, b"div", div);
    put_kv(&mut board, b"sqrt", sqrt);
    put_kv(&mut board, b"loop", overhead);
    // results as bits, to compare the two linkings: they must agree
    put_kv(&mut board, b"acc", acc.to_bits());
    put_kv(&mut board, b"q", q.to_bits());
    put_kv(&mut board, b"s", s.to_bits());
    put_kv(&mut board, b"z", z.to_bits());
    // guard for feature avr-libc-float: f64 sqrt must still be the double-precision one
    // (avr-libc's `sqrt` is single precision and must not be linked under that name)
    let d = core::f64::math::sqrt(black_box(2.0f64));
    put_kv(&mut board, b"sqrt64_ok", (d.to_bits() == 0x3FF6_A09E_667F_3BCD) as u32);
    // comparisons (AVR's libcalls return an 8-bit result: the ABI must match) and conversions
    let (a, b, nan) = (black_box(-1.5f32), black_box(2.25f32), black_box(f32::NAN));
    #[allow(clippy::eq_op, reason = "NaN compared with itself is what the comparison routines are checked on")]
    let cmp = [a < b, a <= b, a == b, a > b, a >= b, a != b, nan < a, nan == nan, nan != nan, b > a];
    let cmp_ok = cmp == [true, true, false, false, false, true, false, false, true, true];
    let conv_ok = (b * 1000.0) as i32 == 2250
        && (a * 3.0) as i32 == -4
        && black_box(-7i32) as f32 == -7.0
        && black_box(4_000_000_000u32) as f32 == 4.0e9
        && (black_box(3.0e9f32) as u32) == 3_000_000_000;
    // subnormals: a product that underflows into one, and one computed from one (IEEE: 71362, 34086074)
    let sub_out = (black_box(1.0e-38f32) * black_box(0.01f32)).to_bits();
    let sub_in = (black_box(f32::from_bits(71_362)) * black_box(1.0e3f32)).to_bits();
    put_kv(&mut board, b"sub_out", sub_out);
    put_kv(&mut board, b"sub_in", sub_in);
    put_kv(&mut board, b"cmp_ok", cmp_ok as u32);
    report(&mut board, &[(b"conv_ok", conv_ok as u32)])
}
