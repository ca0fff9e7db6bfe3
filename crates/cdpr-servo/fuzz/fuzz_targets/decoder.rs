//! Fuzz target: both decoders over arbitrary bytes, pushed in chunks whose sizes come from the input.
//! Invariants: no panic, and every accepted frame re-encodes to a checksum-valid substring of the input.
#![no_main]

use cdpr_servo::packet::{encode_frame, encode_status};
use cdpr_servo::{Instruction, InstructionDecoder, StatusDecoder};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&chunk, bytes)) = data.split_first() else { return };
    let chunk = usize::from(chunk % 32) + 1;
    let mut s = StatusDecoder::new();
    let mut i = InstructionDecoder::new();
    let mut buf = [0u8; 300];
    for part in bytes.chunks(chunk) {
        let (mut a, mut b) = (part, part);
        while !a.is_empty() || !b.is_empty() {
            let n = s.push(a);
            a = &a[n..];
            while let Some(r) = s.poll() {
                if let Ok(p) = r {
                    let m = encode_status(&mut buf, p.id, p.error, p.params).expect("re-encodes");
                    assert!(bytes.windows(m).any(|w| w == &buf[..m]));
                }
            }
            let n = i.push(b);
            b = &b[n..];
            while let Some(r) = i.poll() {
                if let Ok(p) = r {
                    let _ = Instruction::parse(&p);
                    let m = encode_frame(&mut buf, p.id, p.instruction, p.params.iter().copied()).expect("re-encodes");
                    assert!(bytes.windows(m).any(|w| w == &buf[..m]));
                }
            }
        }
    }
});
