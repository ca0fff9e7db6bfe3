//! Property tests of the codec: round trips through noise, and a decoder that never panics and never
//! yields a frame whose checksum is wrong.

use cdpr_servo::checksum::checksum;
use cdpr_servo::encoding::{sm_decode, sm_encode};
use cdpr_servo::packet::{MAX_PARAMS, encode_frame, encode_status};
use cdpr_servo::{Feedback, InstructionDecoder, ServoId, StatusDecoder, StatusFlags};
use proptest::prelude::*;

/// Feeds `bytes` in chunks of `chunk` and collects every valid status frame as (id, error, params).
fn decode_all_status(bytes: &[u8], chunk: usize) -> Vec<(u8, u8, Vec<u8>)> {
    let mut d = StatusDecoder::new();
    let mut out = Vec::new();
    for part in bytes.chunks(chunk.max(1)) {
        let mut rest = part;
        loop {
            let n = d.push(rest);
            rest = &rest[n..];
            while let Some(r) = d.poll() {
                if let Ok(p) = r {
                    out.push((p.id.get(), p.error.bits(), p.params.to_vec()));
                }
            }
            if rest.is_empty() {
                break;
            }
        }
    }
    // End of input: look behind false headers, as the bus does at its deadline.
    while d.abandon_partial() {
        while let Some(r) = d.poll() {
            if let Ok(p) = r {
                out.push((p.id.get(), p.error.bits(), p.params.to_vec()));
            }
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn status_round_trip_after_noise(
        // A false header whose LEN (0x40: 64 more bytes) promises more than ever follows (≤ 30 noise
        // + ≤ 31 frame bytes), or a stray FF; then noise without FF. Any header that could complete
        // would pass its checksum by chance 1 in 256 and legitimately swallow our frame.
        prefix in prop_oneof![Just(vec![]), Just(vec![0xFF, 0xFF, 0x00, 0x40]), Just(vec![0xFF])],
        noise in proptest::collection::vec(0u8..0xFF, 0..30),
        id in 0u8..=0xFD,
        error in 0u8..=0x7F,
        data in proptest::collection::vec(any::<u8>(), 0..26),
        chunk in 1usize..32,
    ) {
        let mut buf = [0u8; 300];
        let n = encode_status(&mut buf, ServoId::new(id).unwrap(), StatusFlags::from_bits(error), &data).unwrap();
        let mut stream = noise.clone();
        stream.extend_from_slice(&buf[..n]);
        stream.splice(0..0, prefix);
        let frames = decode_all_status(&stream, chunk);
        // Without FF in the noise, ours is the only frame that can come out.
        prop_assert_eq!(frames, vec![(id, error, data.clone())]);
    }

    #[test]
    fn instruction_round_trip(id in 0u8..=0xFE, code in any::<u8>(), params in proptest::collection::vec(any::<u8>(), 0..MAX_PARAMS)) {
        let mut buf = [0u8; 300];
        let n = encode_frame(&mut buf, ServoId::new(id).unwrap(), code, params.iter().copied()).unwrap();
        prop_assert_eq!(n, params.len() + 6);
        let mut d = InstructionDecoder::new();
        prop_assert_eq!(d.push(&buf[..n]), n);
        let p = d.poll().unwrap().unwrap();
        prop_assert_eq!((p.id.get(), p.instruction, p.params), (id, code, &params[..]));
    }

    #[test]
    fn decoders_never_panic_and_never_accept_a_bad_checksum(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let mut s = StatusDecoder::new();
        let mut i = InstructionDecoder::new();
        let mut rest = &bytes[..];
        let mut rest2 = &bytes[..];
        while !rest.is_empty() || !rest2.is_empty() {
            let n = s.push(rest);
            rest = &rest[n..];
            while let Some(r) = s.poll() {
                if let Ok(p) = r {
                    let mut body = vec![p.id.get(), (p.params.len() + 2) as u8, p.error.bits()];
                    body.extend_from_slice(p.params);
                    // Re-encode and compare: the frame must be a byte-exact, checksum-valid substring.
                    let mut buf = [0u8; 300];
                    let m = encode_status(&mut buf, p.id, p.error, p.params).unwrap();
                    prop_assert_eq!(buf[m - 1], checksum(&body));
                    prop_assert!(bytes.windows(m).any(|w| w == &buf[..m]));
                    prop_assert!(p.error.bits() <= 0x7F && p.id.get() <= 0xFD);
                }
            }
            let n = i.push(rest2);
            rest2 = &rest2[n..];
            while let Some(r) = i.poll() {
                if let Ok(p) = r {
                    let mut buf = [0u8; 300];
                    let m = encode_frame(&mut buf, p.id, p.instruction, p.params.iter().copied()).unwrap();
                    prop_assert!(bytes.windows(m).any(|w| w == &buf[..m]));
                }
            }
        }
    }

    #[test]
    fn a_flipped_bit_is_never_accepted_as_the_original(id in 0u8..=0xFD, data in proptest::collection::vec(any::<u8>(), 0..20), bit in 0usize..8, pos_seed in any::<usize>()) {
        let mut buf = [0u8; 64];
        let n = encode_status(&mut buf, ServoId::new(id).unwrap(), StatusFlags::NONE, &data).unwrap();
        let pos = 2 + pos_seed % (n - 2); // corrupt anything after the header
        let mut bad = buf[..n].to_vec();
        bad[pos] ^= 1 << bit;
        let frames = decode_all_status(&bad, 7);
        // A single flipped bit changes the byte sum, so the original frame cannot come out.
        prop_assert!(!frames.contains(&(id, 0, data.clone())));
    }

    #[test]
    fn sign_magnitude_round_trip(v in -32767i32..=32767, b in prop_oneof![Just(10u8), Just(11), Just(15)]) {
        let limit = (1i32 << b) - 1;
        let v = v.clamp(-limit, limit);
        let raw = sm_encode(v, b).unwrap();
        prop_assert_eq!(sm_decode(raw, b), v);
        prop_assert_eq!(raw & (1 << b) != 0, v < 0);
    }

    #[test]
    fn feedback_round_trip(pos in -32767i32..=32767, speed in -32767i32..=32767, load in -1000i32..=1000, v in any::<u8>(), t in any::<u8>(), cur in -32767i32..=32767, st in 0u8..0x80) {
        let fb = Feedback { position: pos, speed, load, voltage: v, temperature: t, async_write_pending: false, status: StatusFlags::from_bits(st), moving: true, goal_position: -pos, current: cur };
        prop_assert_eq!(Feedback::decode(&fb.encode()), Some(fb));
    }
}
