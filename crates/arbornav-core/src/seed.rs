//! Seed derivation, written once: every reproducible stream of arbornav (an episode's seed from the
//! benchmark's, a request's from the episode's, the perception noise of one object at one step) is derived
//! with these two well-known mixers, so that "same seed, same results" rests on one piece of code.

/// The golden-ratio increment of SplitMix64.
pub const GOLDEN_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// The finaliser of SplitMix64 (Steele, Lea and Flood, 2014): a bijection of `u64` that spreads every
/// input bit over every output bit.
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// One step of SplitMix64 from state `x`: [`mix64`] of `x + GOLDEN_GAMMA`.
pub fn splitmix64(x: u64) -> u64 {
    mix64(x.wrapping_add(GOLDEN_GAMMA))
}

/// The 64-bit FNV-1a hash of `bytes`: a name or key turned into a seed component, the same on every
/// platform and run (unlike `std`'s randomly keyed hasher).
pub fn fnv1a64(bytes: impl IntoIterator<Item = u8>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        // SplitMix64 from state 0 (the reference implementation's first output).
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
        // FNV-1a of the empty input is the offset basis; of "a", the published test vector.
        assert_eq!(fnv1a64([]), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(*b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
