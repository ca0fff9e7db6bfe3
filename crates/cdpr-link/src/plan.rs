//! The plan as it is streamed: samples at one period, sent in chunks of up to [`SampleChunk::CAPACITY`]
//! that the firmware appends to its ring buffer.

use core::fmt;

use cdpr_core_f32::nalgebra::{ArrayStorage, SVector};
use serde::de::{self, SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// One sample of a planar plan, the core's (`cdpr_core::session::PlanSample<3>`, in f32): pose (x, y in
/// m, phi in rad) and its first and second time derivatives, 36 bytes on the wire.
pub type PlanSample = cdpr_core_f32::session::PlanSample<3>;

/// A sample at rest at the origin: what an unused slot of a chunk holds.
const EMPTY: PlanSample = {
    const ZERO: SVector<f32, 3> = SVector::from_array_storage(ArrayStorage([[0.0; 3]; 1]));
    PlanSample { pose: ZERO, velocity: ZERO, acceleration: ZERO }
};

/// One to [`SampleChunk::CAPACITY`] consecutive plan samples. On the wire a count followed by the
/// samples; a count of 0 or above the capacity does not decode.
#[derive(Clone, Copy, PartialEq)]
pub struct SampleChunk {
    len: u8,
    samples: [PlanSample; SampleChunk::CAPACITY],
}

impl SampleChunk {
    /// Samples per chunk: three samples of 36 bytes make a `Samples` frame of at most 119 bytes on the
    /// wire, within a 128-byte receive ring on the smallest board with room for a heartbeat.
    pub const CAPACITY: usize = 3;

    /// A chunk of `samples`, or `None` if there are none or more than [`Self::CAPACITY`].
    pub fn new(samples: &[PlanSample]) -> Option<SampleChunk> {
        if samples.is_empty() || samples.len() > Self::CAPACITY {
            return None;
        }
        let mut out = [EMPTY; Self::CAPACITY];
        out[..samples.len()].copy_from_slice(samples);
        Some(SampleChunk { len: samples.len() as u8, samples: out })
    }

    /// The samples, in plan order.
    pub fn as_slice(&self) -> &[PlanSample] {
        &self.samples[..usize::from(self.len)]
    }

    /// Number of samples (1 to [`Self::CAPACITY`]).
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// Always false: a chunk holds at least one sample.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl fmt::Debug for SampleChunk {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.as_slice()).finish()
    }
}

impl Serialize for SampleChunk {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut seq = serializer.serialize_seq(Some(self.len()))?;
        for s in self.as_slice() {
            seq.serialize_element(s)?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for SampleChunk {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_seq(ChunkVisitor)
    }
}

struct ChunkVisitor;

impl<'de> Visitor<'de> for ChunkVisitor {
    type Value = SampleChunk;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "1 to {} plan samples", SampleChunk::CAPACITY)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<SampleChunk, A::Error> {
        // postcard states the count up front: refuse a bad one before reading any sample.
        if let Some(n) = seq.size_hint() {
            if n == 0 || n > SampleChunk::CAPACITY {
                return Err(de::Error::invalid_length(n, &self));
            }
        }
        let mut samples = [EMPTY; SampleChunk::CAPACITY];
        let mut len = 0usize;
        while let Some(s) = seq.next_element::<PlanSample>()? {
            if len == SampleChunk::CAPACITY {
                return Err(de::Error::invalid_length(len + 1, &self));
            }
            samples[len] = s;
            len += 1;
        }
        if len == 0 {
            return Err(de::Error::invalid_length(0, &self));
        }
        Ok(SampleChunk { len: len as u8, samples })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use cdpr_core_f32::nalgebra::Vector3;

    fn sample(k: f32) -> PlanSample {
        PlanSample {
            pose: Vector3::new(k, -k, 0.5 * k),
            velocity: Vector3::new(1.0, 2.0, 3.0),
            acceleration: Vector3::new(-1.0, -2.0, k),
        }
    }

    #[test]
    fn chunks_hold_one_to_three_samples() {
        assert!(SampleChunk::new(&[]).is_none());
        assert!(SampleChunk::new(&[sample(1.0); 4]).is_none());
        let c = SampleChunk::new(&[sample(1.0), sample(2.0)]).unwrap();
        assert_eq!(c.as_slice(), &[sample(1.0), sample(2.0)]);
        assert_eq!(c.len(), 2);
        assert!(!c.is_empty());
    }

    #[test]
    fn a_chunk_is_a_count_and_the_samples_on_the_wire() {
        let c = SampleChunk::new(&[sample(1.0)]).unwrap();
        let mut buf = [0u8; 64];
        let bytes = postcard::to_slice(&c, &mut buf).unwrap();
        assert_eq!(bytes.len(), 1 + 36);
        assert_eq!(bytes[0], 1);
        assert_eq!(&bytes[1..5], &1.0f32.to_le_bytes());
        let back: SampleChunk = postcard::from_bytes(bytes).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn counts_outside_one_to_three_do_not_decode() {
        // A count of 4 with four samples' worth of bytes, and a count of 0: both refused (a firmware
        // that took them would overrun its chunk or append nothing while acknowledging).
        let mut bytes = [0u8; 1 + 4 * 36];
        bytes[0] = 4;
        assert!(postcard::from_bytes::<SampleChunk>(&bytes).is_err());
        assert!(postcard::from_bytes::<SampleChunk>(&[0u8]).is_err());
    }
}
