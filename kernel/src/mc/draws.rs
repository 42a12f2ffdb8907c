//! The random numbers of trial moves, drawn a batch ahead of the moves themselves.
//!
//! A trial's draws never depend on the state, only on the stream and on (N, δ, g, β*), which are
//! fixed between the events of a settle. So a batch of trials can be drawn first: the trials the
//! draws alone reject are dropped without a branch, and the particles of the others are fetched
//! into cache before they are moved (on a big bed that hides part of the memory latency of
//! picking a random particle per trial).
//!
//! Per trial, always the same number of words, and no branch on their values (a trial's fate is
//! a coin toss that no predictor can learn; see `Mc::run_trials` for how the rejected ones are
//! skipped without a branch either):
//! 1. one 64-bit word: its low 32 bits pick the particle (Lemire's exact multiply-and-reject; a
//!    rejected word, 1 in 2³²/N at most, is replaced whole), its high 32 bits give the vertical step;
//! 2. at finite β* only: one uniform (53 bits) for the Metropolis test of an uphill step (drawn
//!    for every trial; a downhill one ignores it);
//! 3. one 64-bit word for the two lateral steps (32 bits each).
//!
//! At β* = ∞ an uphill step is rejected. A step is `δ (1 − 2ξ)` with ξ = k / 2³² uniform on 32
//! bits, in (−δ, δ].

use crate::rng::Rng;

/// Trials drawn per batch (`Mc::run_trials` draws a batch, then runs its survivors).
pub(crate) const BATCH: usize = 32;

/// From this many particles on, batches are pipelined with cache hints (below it the bed is in
/// cache anyway).
pub(crate) const WARM_FROM: usize = 1 << 13;

/// One trial's draws.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Draw {
    /// The particle to move.
    pub particle: u32,
    /// Whether the draws alone reject the trial (an uphill step refused by the Metropolis test).
    pub rejected: bool,
    /// The trial displacement (x, y, z) in d.
    pub step: [f64; 3],
}

impl Draw {
    /// A placeholder for an empty slot.
    pub(crate) const NONE: Draw = Draw {
        particle: 0,
        rejected: true,
        step: [0.0; 3],
    };
}

/// What a trial's draws depend on: fixed between the events of a settle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Drawer {
    /// Particles to pick from (≥ 1).
    pub n: u32,
    /// Maximum step δ.
    pub delta: f64,
    /// Gravity g (energy of a step is g Δy).
    pub gravity: f64,
    /// β* (may be +∞).
    pub beta: f64,
}

/// `a (1 − 2ξ)` for ξ = `bits` / 2³².
#[inline(always)]
fn step(a: f64, bits: u32) -> f64 {
    a * (1.0 - 2.0 * (f64::from(bits) * (1.0 / 4_294_967_296.0)))
}

impl Drawer {
    /// Takes the draws of one trial from `rng`.
    #[inline(always)]
    pub(crate) fn draw(&self, rng: &mut Rng) -> Draw {
        let n = self.n;
        let (particle, dy) = loop {
            let word = rng.next_u64();
            let m = u64::from(word as u32) * u64::from(n);
            let low = m as u32;
            // Reject the few words that would make some particles more likely than others.
            if low >= n || low >= n.wrapping_neg() % n {
                break ((m >> 32) as u32, step(self.delta, (word >> 32) as u32));
            }
        };
        let energy = self.gravity * dy;
        let rejected = if self.beta == f64::INFINITY {
            energy > 0.0
        } else {
            // Both sides evaluated: the uphill/downhill branch would be a coin toss.
            let u = rng.uniform();
            (energy > 0.0) & uphill_rejected(u, self.beta * energy)
        };
        let word = rng.next_u64();
        Draw {
            particle,
            rejected,
            step: [
                step(self.delta, word as u32),
                dy,
                step(self.delta, (word >> 32) as u32),
            ],
        }
    }
}

/// The Metropolis rejection `u ≥ exp(−x)` for an uphill move (x = β* ΔE > 0), with the same answer
/// but `exp` evaluated only when `u` falls within rounding of the bracket
/// `1 − x < exp(−x) ≤ 1 − x + x²/2`, which is narrow at the small x of a trial move.
#[inline(always)]
pub(crate) fn uphill_rejected(u: f64, x: f64) -> bool {
    // Both bounds are computed to ~10⁻¹⁶ and libm's exp is within 1 ulp: a 10⁻¹² margin is safe.
    const MARGIN: f64 = 1e-12;
    let lower = 1.0 - x;
    let upper = lower + 0.5 * x * x;
    let sure_accept = u < lower - MARGIN;
    let sure_reject = u > upper + MARGIN;
    // The bracket holds only for x < ½ here; the rare uncertain case takes the exact test.
    if (x < 0.5) & (sure_accept | sure_reject) {
        sure_reject
    } else {
        u >= libm::exp(-x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drawer(beta: f64) -> Drawer {
        Drawer {
            n: 7,
            delta: 0.5,
            gravity: 1.0,
            beta,
        }
    }

    #[test]
    fn picks_cover_the_particles_evenly() {
        let (d, mut rng) = (drawer(f64::MIN_POSITIVE), Rng::new(3, 0));
        let mut seen = [0u32; 7];
        for _ in 0..7000 {
            let t = d.draw(&mut rng);
            assert!(!t.rejected || t.step[1] > 0.0);
            seen[t.particle as usize] += 1;
        }
        // β* ≈ 0 accepts every uphill step: each count is Binomial(7000, 1/7), sd 29; 6 sd.
        assert!(seen.iter().all(|&c| (826..1174).contains(&c)), "{seen:?}");
    }

    #[test]
    fn steps_are_uniform_in_the_cube() {
        let (d, mut rng) = (drawer(f64::MIN_POSITIVE), Rng::new(5, 0));
        let (mut sum, mut sq) = ([0.0; 3], [0.0; 3]);
        let n = 100_000;
        for _ in 0..n {
            let s = d.draw(&mut rng).step;
            for k in 0..3 {
                assert!(s[k] > -0.5 && s[k] <= 0.5);
                sum[k] += s[k];
                sq[k] += s[k] * s[k];
            }
        }
        for k in 0..3 {
            // Mean 0 (sd δ/√(3n) = 9.1e-4) and variance δ²/3 = 1/12 (sd of the estimate
            // δ² √(4/45n) = 2.4e-4): 5 sd each.
            assert!((sum[k] / n as f64).abs() < 4.6e-3, "{k}");
            assert!((sq[k] / n as f64 - 1.0 / 12.0).abs() < 1.2e-3, "{k}");
        }
    }

    #[test]
    fn infinite_beta_rejects_exactly_the_uphill_steps() {
        let (d, mut rng) = (drawer(f64::INFINITY), Rng::new(8, 0));
        let mut rejected = 0;
        for _ in 0..10_000 {
            let t = d.draw(&mut rng);
            assert_eq!(t.rejected, t.step[1] > 0.0);
            rejected += u32::from(t.rejected);
        }
        // Binomial(10⁴, ½): sd 50; 6 sd.
        assert!((4700..5300).contains(&rejected), "{rejected}");
    }

    #[test]
    fn finite_beta_accepts_uphill_with_the_boltzmann_weight() {
        // δ = 0.5, β* g = 2: an uphill Δy uniform on (0, ½] is accepted with mean
        // ∫₀^½ e^(−2y) dy / ½ = 1 − e^(−1) = 0.632.
        let (d, mut rng) = (drawer(2.0), Rng::new(9, 0));
        let (mut up, mut kept) = (0u32, 0u32);
        for _ in 0..100_000 {
            let t = d.draw(&mut rng);
            if t.step[1] > 0.0 {
                up += 1;
                kept += u32::from(!t.rejected);
            }
        }
        let p = f64::from(kept) / f64::from(up);
        // sd √(p(1−p)/5·10⁴) = 2.2e-3; 5 sd.
        assert!((p - (1.0 - (-1.0f64).exp())).abs() < 0.011, "{p}");
    }

    #[test]
    fn metropolis_bracket_agrees_with_exp() {
        let mut rng = Rng::new(11, 0);
        for _ in 0..200_000 {
            let x = rng.uniform() * 0.6;
            let u = rng.uniform();
            assert_eq!(uphill_rejected(u, x), u >= libm::exp(-x), "u {u} x {x}");
        }
    }
}
