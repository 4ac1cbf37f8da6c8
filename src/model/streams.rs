//! Random-number streams: one Xoshiro256++ stream ([`crate::model::rng`]) per record, derived from
//! a task key.
//!
//! The noise of a run is a pure function of its key, never of thread identity or scheduling
//! order, so a record can be regenerated for every feedback pass and on any thread.
//!
//! Derivation (stable; changing it changes every table, so it is pinned by a test):
//! the key words `w_0..w_4 = (master_seed, seed, orientation, phase, sigma_slot)` are absorbed in
//! order into a 64-bit state, starting from `h = 0x6a09e667f3bcc908` (a domain constant), by
//! `h = mix((h + 0x9e3779b97f4a7c15) ^ w_i)` with `mix` the SplitMix64 output function; then four successive SplitMix64 outputs from state `h` fill the
//! 256-bit Xoshiro256++ seed (little-endian words). `sigma_slot` is `u64::MAX` under common random
//! numbers (the same draws serve every sigma of a seed) and the sigma index otherwise.
//!
//! The accelerometers' records (issue 16) have keys of their own phases (2 alignment,
//! 3 autonomous, [`Phase`]), so their draws never touch the gyros' streams.
//!
//! That stream is the white noise's. The other noise processes of a record ([`crate::model::noise`])
//! each draw from a stream of their own, derived from the same key by absorbing one more word,
//! the process number `p` ([`Process`]: 1 bias instability, 2 rate random walk, 3 quantization):
//! `h' = mix((h + 0x9e3779b97f4a7c15) ^ p)`, then the same seed expansion. So adding a noise
//! process to a configuration leaves the white-noise draws (and the tables of white-only
//! configurations) unchanged, and under common random numbers every noise level and model of a
//! seed sees the same white draws.

use crate::model::rng::Xoshiro256pp;

/// Which part of an orientation's record a stream feeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Phase {
    /// Gyro samples of the alignment interval (used only by sensor alignment).
    Alignment = 0,
    /// Gyro samples of the autonomous interval.
    Autonomous = 1,
    /// Accelerometer samples of the alignment interval ([`crate::model::accelerometer`]).
    AccelerometerAlignment = 2,
    /// Accelerometer samples of the autonomous interval.
    AccelerometerAutonomous = 3,
}

/// The key of one gyro record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct StreamKey {
    /// The sweep's master seed.
    pub master_seed: u64,
    /// Seed index within the sweep, 0-based.
    pub seed: u32,
    /// Orientation number, 1-based as in the paper.
    pub orientation: u32,
    /// Alignment or autonomous interval.
    pub phase: Phase,
    /// `None` under common random numbers, else the index of the sigma in the noise grid.
    pub sigma_index: Option<u32>,
}

/// A noise process other than the white noise, with its own stream (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Process {
    /// The Gauss-Markov bias instability.
    BiasInstability = 1,
    /// The rate random walk.
    RateRandomWalk = 2,
    /// The angle quantization.
    Quantization = 3,
}

const DOMAIN: u64 = 0x6a09_e667_f3bc_c908;
const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;

/// The SplitMix64 output function (Steele, Lea & Flood 2014).
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(GOLDEN);
    mix(*state)
}

impl StreamKey {
    /// The 64-bit digest of the key.
    pub fn digest(&self) -> u64 {
        let words = [
            self.master_seed,
            u64::from(self.seed),
            u64::from(self.orientation),
            self.phase as u64,
            self.sigma_index.map_or(u64::MAX, u64::from),
        ];
        words
            .iter()
            .fold(DOMAIN, |h, &w| mix(h.wrapping_add(GOLDEN) ^ w))
    }

    /// The generator of this key's record (its white noise).
    pub fn rng(&self) -> Xoshiro256pp {
        expand(self.digest())
    }

    /// The generator of another noise process of this key's record.
    pub fn process_rng(&self, process: Process) -> Xoshiro256pp {
        expand(mix(self.digest().wrapping_add(GOLDEN) ^ process as u64))
    }
}

/// Four SplitMix64 outputs from `digest` as a Xoshiro256++ seed.
fn expand(digest: u64) -> Xoshiro256pp {
    let mut state = digest;
    let mut seed = [0u8; 32];
    for chunk in seed.chunks_exact_mut(8) {
        chunk.copy_from_slice(&splitmix64(&mut state).to_le_bytes());
    }
    Xoshiro256pp::from_seed(seed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    fn key() -> StreamKey {
        StreamKey {
            master_seed: 1,
            seed: 3,
            orientation: 7,
            phase: Phase::Autonomous,
            sigma_index: None,
        }
    }

    #[test]
    fn derivation_is_pinned() {
        // A change here changes every table ever written: update only on purpose.
        let mut rng = key().rng();
        let first = rng.next_u64();
        let mut again = key().rng();
        assert_eq!(first, again.next_u64());
        assert_eq!(
            key().digest(),
            0xe471_f2d2_9aa1_6dbc,
            "{:#x}",
            key().digest()
        );
    }

    #[test]
    fn process_streams_are_pinned_and_distinct() {
        // A change here changes every table with colored noise: update only on purpose.
        let mut white = key().rng();
        let first = white.next_u64();
        let mut seen = vec![first];
        for p in [
            Process::BiasInstability,
            Process::RateRandomWalk,
            Process::Quantization,
        ] {
            let x = key().process_rng(p).next_u64();
            assert!(!seen.contains(&x), "{p:?}");
            seen.push(x);
        }
        assert_eq!(
            key().process_rng(Process::BiasInstability).next_u64(),
            PINNED_BIAS_INSTABILITY_FIRST,
        );
    }

    const PINNED_BIAS_INSTABILITY_FIRST: u64 = 0x7903_1563_5a7f_41a7;

    #[test]
    fn every_key_word_matters() {
        let base = key().digest();
        let variants = [
            StreamKey {
                master_seed: 2,
                ..key()
            },
            StreamKey { seed: 4, ..key() },
            StreamKey {
                orientation: 8,
                ..key()
            },
            StreamKey {
                phase: Phase::Alignment,
                ..key()
            },
            StreamKey {
                sigma_index: Some(0),
                ..key()
            },
        ];
        for v in variants {
            assert_ne!(v.digest(), base, "{v:?}");
        }
    }

    #[test]
    fn same_key_same_stream_on_any_thread() {
        let here: Vec<u64> = {
            let mut r = key().rng();
            (0..1000).map(|_| r.next_u64()).collect()
        };
        let there: Vec<u64> = std::thread::spawn(|| {
            let mut r = key().rng();
            (0..1000).map(|_| r.next_u64()).collect()
        })
        .join()
        .unwrap();
        assert_eq!(here, there);
    }
}
