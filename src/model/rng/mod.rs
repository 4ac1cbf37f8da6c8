//! The random generator of the gyro records: Xoshiro256++ (Blackman & Vigna 2018), bit for bit
//! `rand_xoshiro::Xoshiro256PlusPlus` (same seeding, same words; tested), with its state open to
//! [`normals`], which steps the generators of several records in vector lanes and draws their
//! standard normals there.
//!
//! Why a generator of our own: the lane generator must read and write the state of each record's
//! generator, which `rand_xoshiro` keeps private. [`Xoshiro256pp`] implements `rand`'s `Rng`, so
//! `rand_distr` samples from it exactly as from `rand_xoshiro`'s: the streams of
//! [`crate::model::streams`] and every table are unchanged.

pub mod normals;
mod ziggurat;

use std::convert::Infallible;

use rand::TryRng;

/// The Xoshiro256++ generator.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Xoshiro256pp {
    s: [u64; 4],
}

impl Xoshiro256pp {
    /// The generator of a 32-byte seed read as four little-endian words, as `rand_xoshiro`'s
    /// `from_seed`: an all-zero seed (a fixed point of the generator) is replaced, as there, by
    /// the seed of `seed_from_u64(0)` (four SplitMix64 outputs from 0).
    pub fn from_seed(seed: [u8; 32]) -> Self {
        let mut s = [0u64; 4];
        for (w, chunk) in s.iter_mut().zip(seed.chunks_exact(8)) {
            *w = u64::from_le_bytes(chunk.try_into().expect("8 bytes"));
        }
        if s == [0; 4] {
            let mut state = 0u64;
            for w in &mut s {
                state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                *w = z ^ (z >> 31);
            }
        }
        Self { s }
    }

    /// The generator in state `s` (the words of [`Self::state`]).
    pub(crate) fn from_state(s: [u64; 4]) -> Self {
        Self { s }
    }

    /// The four state words.
    pub(crate) fn state(&self) -> [u64; 4] {
        self.s
    }

    /// The next 64-bit output.
    #[inline(always)]
    pub fn next_word(&mut self) -> u64 {
        let [s0, s1, s2, s3] = self.s;
        let result = s0.wrapping_add(s3).rotate_left(23).wrapping_add(s0);
        let t = s1 << 17;
        let s2 = s2 ^ s0;
        let s3 = s3 ^ s1;
        let s1 = s1 ^ s2;
        let s0 = s0 ^ s3;
        let s2 = s2 ^ t;
        let s3 = s3.rotate_left(45);
        self.s = [s0, s1, s2, s3];
        result
    }
}

impl TryRng for Xoshiro256pp {
    type Error = Infallible;

    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        // The upper bits, as rand_xoshiro (the lowest bits have linear dependencies).
        Ok((self.next_word() >> 32) as u32)
    }

    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.next_word())
    }

    #[inline]
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        rand::rand_core::utils::fill_bytes_via_next_word(dst, || self.try_next_u64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, RngExt, SeedableRng};
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn equals_rand_xoshiro_word_for_word() {
        let mut seeds = vec![[0u8; 32], [0xff; 32]];
        seeds.extend((0..8u8).map(|k| std::array::from_fn(|i| (i as u8).wrapping_mul(37) ^ k)));
        for seed in seeds {
            let (mut ours, mut theirs) = (
                Xoshiro256pp::from_seed(seed),
                Xoshiro256PlusPlus::from_seed(seed),
            );
            for i in 0..10_000 {
                assert_eq!(ours.next_u64(), theirs.next_u64(), "{seed:?}, word {i}");
            }
            assert_eq!(ours.next_u32(), theirs.next_u32());
            let (mut a, mut b) = ([0u8; 13], [0u8; 13]);
            ours.fill_bytes(&mut a);
            theirs.fill_bytes(&mut b);
            assert_eq!(a, b);
            // What the records draw: normals and uniforms.
            for _ in 0..1000 {
                let (x, y): (f64, f64) = (
                    StandardNormal.sample(&mut ours),
                    StandardNormal.sample(&mut theirs),
                );
                assert_eq!(x.to_bits(), y.to_bits());
                assert_eq!(
                    ours.random::<f64>().to_bits(),
                    theirs.random::<f64>().to_bits()
                );
            }
        }
    }

    #[test]
    fn state_round_trips() {
        let mut g = Xoshiro256pp::from_seed([3; 32]);
        g.next_word();
        let mut h = Xoshiro256pp::from_state(g.state());
        assert_eq!(g.next_word(), h.next_word());
    }
}
