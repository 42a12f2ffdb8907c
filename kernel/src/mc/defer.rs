//! Accepted moves whose bookkeeping waits a few trials (big beds only).
//!
//! On a bed far larger than the caches, an accepted move within the skin writes about 14 lines
//! that no cache holds: its cell slot and its copy in each partner's list (see `verlet`). Written
//! at once, those stores wait for their lines in the store queue and stall the trials after them.
//! So the move's position is written at once (every later trial reads it), its lines are
//! requested for writing, and the rest of its bookkeeping (`Mc::commit`) runs [`WAIT`] trials
//! later, when the lines are in cache.
//!
//! Nothing may read what a waiting move has not written yet, so the moves wait only while the
//! trials in between cannot see the difference:
//! - a trial of a particle near a waiting move (one that may be in its list, whose copy of the
//!   mover is not yet written) first runs every waiting move: each move marks the columns (in x
//!   and z) around it, and a column is wider than list partners can be apart;
//! - everything that reads the cells' slots or changes more than the mover's own entries (the
//!   cell search of a trial beyond the skin, a move to another cell or beyond the skin, the end
//!   of `Mc::advance`'s trials) runs them all first.
//!
//! The moves run in the order they were accepted, so the state is bit for bit the one that
//! running each at once gives.

use super::verlet;
use crate::World;

/// Moves that can wait at once (more are run on arrival of the next).
const MOVES: usize = 16;

/// Trials a move waits before it is run.
const WAIT: u32 = 16;

/// Counters of marked columns: a column counts at its index modulo this (two columns on one
/// counter only make a trial run the waiting moves when it need not).
const MARKS: usize = 2048;

/// Least width of a column: list partners' positions are less than this apart (a list holds the
/// particles whose references are within `REACH` of the owner's, and every position is within
/// `SKIN` of its reference), with a margin far above rounding.
const WIDTH: f64 = verlet::REACH + 2.0 * verlet::SKIN + 1e-6;

/// An accepted move within the skin and within its cell: particle `i` from `p` to `q` (in
/// `cell`), accepted at trial `at`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Move {
    pub i: u32,
    pub cell: u32,
    pub at: u32,
    pub p: [f64; 3],
    pub q: [f64; 3],
}

impl Move {
    const NONE: Move = Move {
        i: 0,
        cell: 0,
        at: 0,
        p: [0.0; 3],
        q: [0.0; 3],
    };
}

/// The waiting moves (a ring, oldest first) and the columns they mark.
#[derive(Debug)]
pub(crate) struct Deferred {
    on: bool,
    moves: [Move; MOVES],
    head: usize,
    len: usize,
    /// Moves (from the oldest) whose stores have been requested.
    mid: usize,
    marks: [u8; MARKS],
    /// Columns along x and z.
    cols: [u32; 2],
    /// Columns per unit length along x and z.
    scale: [f64; 2],
    /// Trials run so far (the clock of [`WAIT`]).
    pub now: u32,
}

// A counter holds at most 9 marks per waiting move (the 3 × 3 columns around each).
const _: () = assert!(9 * MOVES <= u8::MAX as usize);

impl Deferred {
    /// No move waits unless `on` and the box has at least 3 columns each way (so that the 3 × 3
    /// around a column are distinct).
    pub(crate) fn new(world: &World, on: bool) -> Self {
        let cols = [
            libm::floor(world.lx / WIDTH) as u32,
            libm::floor(world.lz / WIDTH) as u32,
        ];
        Deferred {
            on: on && cols[0] >= 3 && cols[1] >= 3,
            moves: [Move::NONE; MOVES],
            head: 0,
            len: 0,
            mid: 0,
            marks: [0; MARKS],
            cols,
            scale: [f64::from(cols[0]) / world.lx, f64::from(cols[1]) / world.lz],
            now: 0,
        }
    }

    /// Whether accepted moves may wait.
    #[inline(always)]
    pub(crate) fn on(&self) -> bool {
        self.on
    }

    /// Whether any move waits.
    #[inline(always)]
    pub(crate) fn any(&self) -> bool {
        self.len != 0
    }

    #[inline(always)]
    fn column(&self, p: &[f64; 3]) -> [u32; 2] {
        [
            ((p[0] * self.scale[0]) as u32).min(self.cols[0] - 1),
            ((p[2] * self.scale[1]) as u32).min(self.cols[1] - 1),
        ]
    }

    #[inline(always)]
    fn key(&self, cx: u32, cz: u32) -> usize {
        (cx as usize * self.cols[1] as usize + cz as usize) % MARKS
    }

    /// Whether a particle at `p` is in a column a waiting move marks.
    #[inline(always)]
    pub(crate) fn marked(&self, p: &[f64; 3]) -> bool {
        let [cx, cz] = self.column(p);
        self.marks[self.key(cx, cz)] != 0
    }

    /// Adds `by` to the counters of the 3 × 3 columns around `q` (periodic).
    fn mark(&mut self, q: &[f64; 3], by: u8) {
        let [cx, cz] = self.column(q);
        let [nx, nz] = self.cols;
        // The neighbours, periodic (no division).
        let around = |c: u32, n: u32| {
            [
                if c == 0 { n - 1 } else { c - 1 },
                c,
                if c + 1 == n { 0 } else { c + 1 },
            ]
        };
        for x in around(cx, nx) {
            for z in around(cz, nz) {
                let k = self.key(x, z);
                self.marks[k] = self.marks[k].wrapping_add(by);
            }
        }
    }

    /// Queues `m`; returns the oldest move if the queue was full (the caller runs it first).
    #[inline]
    pub(crate) fn push(&mut self, m: Move) -> Option<Move> {
        let out = if self.len == MOVES { self.pop() } else { None };
        self.mark(&m.q, 1);
        self.moves[(self.head + self.len) % MOVES] = m;
        self.len += 1;
        out
    }

    /// The oldest waiting move, if it has waited [`WAIT`] trials: taken off the queue.
    #[inline(always)]
    pub(crate) fn due(&mut self) -> Option<Move> {
        if self.len != 0 && self.now.wrapping_sub(self.moves[self.head].at) >= WAIT {
            self.pop()
        } else {
            None
        }
    }

    /// The oldest waiting move whose stores have not been requested, if it has waited half of
    /// [`WAIT`]: its particle.
    #[inline(always)]
    pub(crate) fn halfway(&mut self) -> Option<u32> {
        let m = &self.moves[(self.head + self.mid) % MOVES];
        if self.mid < self.len && self.now.wrapping_sub(m.at) >= WAIT / 2 {
            self.mid += 1;
            Some(m.i)
        } else {
            None
        }
    }

    /// The oldest waiting move, taken off the queue.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<Move> {
        if self.len == 0 {
            return None;
        }
        let m = self.moves[self.head];
        self.mark(&m.q, u8::MAX);
        self.head = (self.head + 1) % MOVES;
        self.len -= 1;
        self.mid = self.mid.saturating_sub(1);
        Some(m)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;

    use crate::mc::{Mc, McConfig, Tap};
    use crate::Storage;
    use std::vec;
    use std::vec::Vec;

    /// Pours `n` spheres in an `l × l` box and runs `slices` × 20 000 trials at β* = 10, δ = 0.035
    /// (acceptance ≈ 0.15, within the skin), with trials pipelined (so moves wait) or not; returns
    /// the positions' bits, the trials accepted, how many moves waited and the state hash (cells,
    /// lists' bookkeeping, stream and counters too).
    fn run(n: u32, l: f64, warm: bool, slices: u32) -> (Vec<u64>, u64, u64, u64) {
        let config = McConfig {
            particles: n,
            box_x: l,
            box_z: l,
            seed: 11,
            ..McConfig::default()
        };
        let size = Mc::storage_size(&config).unwrap();
        let (mut floats, mut words) = (vec![0.0; size.floats], vec![0u32; size.words]);
        let storage = Storage {
            floats: &mut floats,
            words: &mut words,
        };
        let mut mc = Mc::new(&config, storage).unwrap();
        mc.warm_from = if warm { 0 } else { usize::MAX };
        mc.pour().unwrap();
        mc.config = McConfig {
            beta: 10.0,
            adapt: false,
            delta_tap: 0.035,
            fraction_tolerance: f64::MIN_POSITIVE,
            height_tolerance: f64::MIN_POSITIVE,
            max_trials: u64::MAX,
            ..config
        };
        mc.begin_tap(Tap::Lift { gamma: 1e-12 }).unwrap();
        for _ in 0..slices {
            // Odd budgets, so slices end within batches.
            mc.advance(19_999).unwrap();
            let w = mc.derived.world;
            mc.lists.check(&w, mc.positions);
        }
        let bits = mc.positions.iter().flatten().map(|c| c.to_bits()).collect();
        (bits, mc.accepted, mc.waited, mc.state_hash())
    }

    #[test]
    fn waiting_moves_change_no_bit() {
        // 4 columns a side (most trials run the waiting moves first) and 10.
        for (n, l, slices) in [(300, 6.0, 10), (1600, 14.0, 6)] {
            let (bits, accepted, none, hash) = run(n, l, false, slices);
            let (waited_bits, waited_accepted, waited, waited_hash) = run(n, l, true, slices);
            std::eprintln!("n {n}: accepted {accepted}, waited {waited}");
            assert_eq!(none, 0);
            assert!(waited > accepted / 4, "{waited} of {accepted}");
            assert_eq!(waited_accepted, accepted);
            assert!(bits == waited_bits, "positions differ (n = {n})");
            assert_eq!(hash, waited_hash, "state hashes differ (n = {n})");
        }
    }
}
