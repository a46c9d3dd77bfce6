//! The one hash of job fingerprints: FNV-1a, for planned jobs (their values, `JobSpec::
//! fingerprint`) and replayed files (their bytes, `stream::replay::replay_fingerprint`).

/// FNV-1a, chosen because it is stable across processes, builds and Rust versions.
pub(crate) struct Fnv1a(u64);

impl Fnv1a {
    /// The hash of nothing (FNV-1a's 64-bit offset basis).
    pub(crate) fn new() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
    /// Hashes `bytes` in order.
    pub(crate) fn bytes(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    /// Hashes each float's bits, little-endian.
    pub(crate) fn floats(&mut self, v: &[f64]) {
        for x in v {
            self.bytes(&x.to_bits().to_le_bytes());
        }
    }
    /// Hashes each integer, little-endian.
    pub(crate) fn ints(&mut self, v: &[u64]) {
        for x in v {
            self.bytes(&x.to_le_bytes());
        }
    }
    /// The hash so far.
    pub(crate) fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_is_64_bit_fnv_1a() {
        // The published test vectors of FNV-1a 64.
        assert_eq!(Fnv1a::new().finish(), 0xcbf2_9ce4_8422_2325);
        let mut h = Fnv1a::new();
        h.bytes(b"a");
        assert_eq!(h.finish(), 0xaf63_dc4c_8601_ec8c);
        let mut h = Fnv1a::new();
        h.bytes(b"foobar");
        assert_eq!(h.finish(), 0x8594_4171_f739_67e8);
    }
}
