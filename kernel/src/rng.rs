//! The simulation's only source of randomness: a seeded PCG-64 stream that is part of the state.

use rand_core::Rng as _;
use rand_pcg::Pcg64;

/// A PCG-64 (XSL-RR 128/64) generator. Realization `k` of an ensemble uses stream `k` of one seed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    pcg: Pcg64,
}

impl Rng {
    /// The generator for `seed` and `stream`.
    pub fn new(seed: u64, stream: u64) -> Self {
        // Spread the 64-bit seed over the 128-bit state; PCG's own default fills the high half.
        let state = (u128::from(0xcafe_f00d_d15e_a5e5_u64) << 64) | u128::from(seed);
        Rng {
            pcg: Pcg64::new(state, u128::from(stream)),
        }
    }

    /// The raw (state, stream) pair, for hashing and snapshots.
    pub fn raw(&self) -> (u128, u128) {
        (self.pcg.state(), self.pcg.stream())
    }

    /// Rebuild a generator from [`Rng::raw`].
    pub fn from_raw(state: u128, stream: u128) -> Self {
        Rng {
            pcg: Pcg64::from_state(state, stream),
        }
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.pcg.next_u64()
    }

    /// Uniform in [0, 1), with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// Uniform in (−a, a]: `a (1 − 2ξ)`, the paper's trial displacement.
    #[inline]
    pub fn symmetric(&mut self, a: f64) -> f64 {
        a * (1.0 - 2.0 * self.uniform())
    }

    /// Uniform integer in [0, n), exact (Lemire's multiply-and-reject). `n` must be positive.
    #[inline]
    pub fn below(&mut self, n: u32) -> u32 {
        let n64 = u64::from(n);
        loop {
            let m = u128::from(self.next_u64()) * u128::from(n64);
            let low = m as u64;
            // Reject the few values that would make some outcomes more likely than others.
            if low >= n64 || low >= n64.wrapping_neg() % n64 {
                return (m >> 64) as u32;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_round_trip_continues_the_stream() {
        let mut a = Rng::new(7, 3);
        a.next_u64();
        let (s, t) = a.raw();
        let mut b = Rng::from_raw(s, t);
        assert_eq!(a.next_u64(), b.next_u64());
    }

    #[test]
    fn streams_differ() {
        assert_ne!(Rng::new(1, 0).next_u64(), Rng::new(1, 1).next_u64());
    }

    #[test]
    fn below_stays_in_range_and_covers_it() {
        let mut r = Rng::new(1, 0);
        let mut seen = [0u32; 7];
        for _ in 0..7000 {
            seen[r.below(7) as usize] += 1;
        }
        // Each count is Binomial(7000, 1/7): mean 1000, sd 29; 6 sd either side.
        assert!(seen.iter().all(|&c| (826..1174).contains(&c)), "{seen:?}");
    }

    #[test]
    fn uniform_in_unit_interval() {
        let mut r = Rng::new(9, 0);
        let mut sum = 0.0;
        for _ in 0..100_000 {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            sum += u;
        }
        // Mean of 1e5 U(0,1): sd 0.00091; 5 sd.
        assert!((sum / 1e5 - 0.5).abs() < 0.0046);
    }
}
