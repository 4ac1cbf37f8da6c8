//! Standard normals for several records at once: the Xoshiro256++ generators of `V::N` records,
//! one per lane, stepped together in vector lanes, and the fast path of `rand_distr`'s ziggurat
//! (`StandardNormal`) computed there.
//!
//! Lane `l` draws exactly what `StandardNormal.sample(&mut g_l)` draws on its own generator
//! `g_l`, in the same order, and leaves `g_l` where the scalar draws would: the streams, and so
//! every table, are the same at every width (tested against `rand_distr`).
//!
//! The fast path, as in `rand_distr` 0.6: `bits = next_u64()`, `i = bits & 0xff`,
//! `u = f64::from_bits((bits >> 12) | 0x4000_0000_0000_0000) - 3.0` (uniform in [-1, 1)),
//! `x = u * x_i`, accepted when `|x| < x_{i+1}` (about 99 % of draws). A lane that rejects
//! continues on the scalar generator, from where the first word left it, with `rand_distr`'s own
//! slow path written out in `slow_path` (the wedge test with one more uniform, the tail for
//! box 0; then a fresh `StandardNormal` draw), so a lane never departs from the scalar draws.

use rand::RngExt;
use rand::distr::Open01;
use rand_distr::{Distribution, StandardNormal};

use super::Xoshiro256pp;
use super::ziggurat::{ZIG_NORM_F, ZIG_NORM_R, ZIG_NORM_X};
use crate::model::lanes::{Bits, Lanes, MAX_LANES};

/// The exponent bits of 2.0: `(bits >> 12) | TWO` is uniform in [2, 4).
const TWO: u64 = 0x4000_0000_0000_0000;

/// The generators of `V::N` records in lanes: `s[k]` holds word `k` of every lane's state.
#[derive(Debug, Clone, Copy)]
pub struct NormalLanes<V: Lanes> {
    s: [V::Bits; 4],
}

impl<V: Lanes> NormalLanes<V> {
    /// The generators of lanes `0..V::N`, lane `l` in the state of `generator(l)`.
    #[inline(always)]
    pub fn new<'g>(mut generator: impl FnMut(usize) -> &'g Xoshiro256pp) -> Self {
        let states: [[u64; 4]; MAX_LANES] = std::array::from_fn(|l| {
            if l < V::N {
                generator(l).state()
            } else {
                [0; 4]
            }
        });
        Self {
            s: std::array::from_fn(|k| V::Bits::from_fn(|l| states[l][k])),
        }
    }

    /// Lane `l`'s generator, where its draws have left it.
    #[inline(always)]
    pub fn generator(&self, l: usize) -> Xoshiro256pp {
        let words = self.s.map(|w| w.to_array());
        Xoshiro256pp::from_state(std::array::from_fn(|k| words[k].as_ref()[l]))
    }

    /// The next word of every lane's generator (Xoshiro256++, as [`Xoshiro256pp::next_word`]).
    #[inline(always)]
    fn next_words(&mut self) -> V::Bits {
        let [s0, s1, s2, s3] = self.s;
        let result = s0.wrapping_add(s3).rotl::<23>().wrapping_add(s0);
        let t = s1.shl::<17>();
        let s2 = s2.xor(s0);
        let s3 = s3.xor(s1);
        let s1 = s1.xor(s2);
        let s0 = s0.xor(s3);
        let s2 = s2.xor(t);
        let s3 = s3.rotl::<45>();
        self.s = [s0, s1, s2, s3];
        result
    }

    /// The next standard normal of every lane.
    #[inline(always)]
    pub fn draw(&mut self) -> V {
        let bits = self.next_words();
        let (x_i, x_next) = V::gather_pair_low8(&ZIG_NORM_X, bits);
        let u = V::from_bits(bits.shr::<12>().or(V::Bits::splat(TWO))) - V::splat(3.0);
        let x = u * x_i;
        let accepted = x.abs().below_mask(x_next);
        if accepted == V::ALL {
            x
        } else {
            self.finish_rejected(bits, u, x, accepted)
        }
    }

    /// The next three standard normals of every lane (one gyro sample's x, y, z, in that order).
    #[inline(always)]
    pub fn next3(&mut self) -> [V; 3] {
        let x = self.draw();
        let y = self.draw();
        let z = self.draw();
        [x, y, z]
    }

    /// `x` with the draws of the lanes the fast path rejected finished on the scalar generator.
    ///
    /// Usually one lane of eight: its words are read from the stored lanes and its results put
    /// back lane by lane ([`Lanes::with_lane`]), so that the vectors are not reloaded from
    /// memory that single-lane stores have just changed (a reload waits for those stores).
    /// Inlined, so that it keeps the kernel's instruction set; the slow path itself is not.
    #[inline(always)]
    fn finish_rejected(&mut self, bits: V::Bits, u: V, mut x: V, accepted: u32) -> V {
        let words = self.s.map(|w| w.to_array());
        let (bits_a, u_a, x_a) = (bits.to_array(), u.to_array(), x.to_array());
        let mut rejected = !accepted & V::ALL;
        while rejected != 0 {
            let l = rejected.trailing_zeros() as usize;
            rejected &= rejected - 1;
            let mut g = Xoshiro256pp::from_state(std::array::from_fn(|k| words[k].as_ref()[l]));
            let value = slow_path(
                &mut g,
                (bits_a.as_ref()[l] & 0xff) as usize,
                u_a.as_ref()[l],
                x_a.as_ref()[l],
            );
            let state = g.state();
            for (w, s) in self.s.iter_mut().zip(state) {
                *w = w.with_lane(l, s);
            }
            x = x.with_lane(l, value);
        }
        x
    }
}

/// The rest of `rand_distr` 0.6's `StandardNormal` draw (`ziggurat` in its `utils.rs`, with the
/// `pdf` and `zero_case` of `normal.rs`) after its first word was rejected by the fast path:
/// box `i`, uniform `u`, candidate `x`; `g` stands after that word.
#[cold]
#[inline(never)]
fn slow_path(g: &mut Xoshiro256pp, i: usize, u: f64, x: f64) -> f64 {
    if i == 0 {
        // The tail beyond x_1 = R, by hand.
        let mut x = 1.0f64;
        let mut y = 0.0f64;
        while -2.0 * y < x * x {
            let x_: f64 = g.sample(Open01);
            let y_: f64 = g.sample(Open01);
            x = x_.ln() / ZIG_NORM_R;
            y = y_.ln();
        }
        return if u < 0.0 {
            x - ZIG_NORM_R
        } else {
            ZIG_NORM_R - x
        };
    }
    // The wedge test: f_{i+1} + (f_i - f_{i+1}) U < pdf(x).
    if ZIG_NORM_F[i + 1] + (ZIG_NORM_F[i] - ZIG_NORM_F[i + 1]) * g.random::<f64>()
        < (-x * x / 2.0).exp()
    {
        return x;
    }
    // Rejected: the ziggurat starts over with a new word, which is a new draw.
    StandardNormal.sample(g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::lanes::{Kernel, dispatch, dispatch_portable};

    /// `draws` normals of each of sixteen generators, drawn `V::N` lanes at a time; and the
    /// generators' next words afterwards.
    struct Draw {
        seeds: Vec<Xoshiro256pp>,
        draws: usize,
    }

    impl Kernel for &Draw {
        type Output = (Vec<Vec<u64>>, Vec<u64>);
        #[inline(always)]
        fn run<V: Lanes>(self) -> Self::Output {
            let mut out = vec![Vec::new(); self.seeds.len()];
            let mut after = Vec::new();
            for base in (0..self.seeds.len()).step_by(V::N) {
                let mut g = NormalLanes::<V>::new(|l| &self.seeds[base + l]);
                for _ in 0..self.draws / 3 {
                    for z in g.next3() {
                        for l in 0..V::N {
                            out[base + l].push(z.lane(l).to_bits());
                        }
                    }
                }
                after.extend((0..V::N).map(|l| g.generator(l).next_word()));
            }
            (out, after)
        }
    }

    #[test]
    fn lanes_draw_what_rand_distr_draws_at_every_width() {
        let draw = Draw {
            seeds: (0..MAX_LANES as u8)
                .map(|k| {
                    Xoshiro256pp::from_seed(std::array::from_fn(|i| i as u8 ^ k.wrapping_mul(29)))
                })
                .collect(),
            draws: 30_000,
        };
        let mut expected = Vec::new();
        let mut expected_after = Vec::new();
        let (mut slow, mut slower) = (0, 0);
        // Per draw, how many of the sixteen generators took the slow path at it.
        let mut slow_at = vec![0u32; draw.draws];
        for seed in &draw.seeds {
            let mut g = seed.clone();
            let mut xs = Vec::new();
            for _ in 0..draw.draws {
                let before = g.clone();
                let x: f64 = StandardNormal.sample(&mut g);
                // A draw that took more than one word went through the slow path; one that took
                // more than two, through the tail or a rejected wedge.
                let mut one = before;
                one.next_word();
                slow += usize::from(one != g);
                slow_at[xs.len()] += u32::from(one != g);
                one.next_word();
                slower += usize::from(one != g);
                xs.push(x.to_bits());
            }
            expected.push(xs);
            expected_after.push(g.next_word());
        }
        // The slow path (rejected lanes) is exercised many times over, in every lane.
        let generators = draw.seeds.len();
        assert!(slow > generators * draw.draws / 1000, "{slow} slow draws");
        assert!(
            slower > generators * draw.draws / 100_000,
            "{slower} draws of 3 words or more"
        );
        // Several lanes of one vector draw rejected at once (finished one after the other).
        let together = slow_at.iter().filter(|&&n| n >= 2).count();
        assert!(together > 10, "{together} draws with several slow lanes");
        for lanes in [1, 2, 4, 8, 16] {
            assert_eq!(
                dispatch(lanes, &draw),
                (expected.clone(), expected_after.clone()),
                "{lanes} lanes"
            );
            assert_eq!(
                dispatch_portable(lanes, &draw),
                (expected.clone(), expected_after.clone()),
                "{lanes} portable lanes"
            );
        }
    }
}
