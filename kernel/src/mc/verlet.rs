//! Verlet neighbour lists with a skin for the trial move's overlap test, rebuilt locally.
//!
//! Each particle `i` has a reference position `ref_i` and a list of every `j` with
//! `|ref_i − ref_j| < REACH` (minimum image; the lists are exact and symmetric). While every particle
//! stays within `SKIN` of its reference, a sphere that `i` would overlap at a trial position `q` with
//! `|q − ref_i| ≤ SKIN` is on `i`'s list, since `|ref_i − ref_j| ≤ SKIN + 1 + SKIN < REACH`. So the
//! test reads ~10 candidates instead of the ~30 in 27 cells, and gives the same yes/no answer as the
//! cell search (each candidate is tested exactly as the cell search tests it, see
//! [`SlotCells::blocks`]). A trial beyond the skin uses the cell search; if it is accepted the mover
//! takes its new position as reference and its list is rebuilt from the cells (O(1)); no global
//! rebuild happens while the lists stay valid. Moves outside trial moves (pour, taps, imports)
//! invalidate the lists; the next trial at a small enough δ rebuilds them in O(N).
//!
//! The lists are used only when the grid has at least 5 cells a side (so the ±2-cell search
//! around a point visits distinct cells) and δ is small against the skin.

use super::cells::SlotCells;
use crate::hint;
use crate::World;

/// How far (in d) a particle may move from its reference before its list is rebuilt.
pub(crate) const SKIN: f64 = 0.1;

/// List radius: `1 + 2 SKIN` and a margin far above rounding errors.
const REACH: f64 = 1.0 + 2.0 * SKIN + 1e-9;

/// Reach of the cell search for a list: a particle's reference is within SKIN of its position.
const SEARCH: f64 = REACH + SKIN + 1e-6;

/// Slots per list. Trial moves keep spheres at least 1 apart, so references stay at least
/// `s = 1 − 2 SKIN − 10⁻⁹` apart; disjoint balls of radius s/2 around the references within REACH of
/// `ref_i` (and `ref_i`'s own) fit in a ball of radius REACH + s/2, so a list holds fewer than
/// `(1 + 2 REACH / s)³` of them.
pub(crate) const LIST: usize = {
    let k = 1.0 + 2.0 * REACH / (1.0 - 2.0 * SKIN - 1e-9);
    (k * k * k) as usize
};

/// The lists are built only once δ ≤ this: at larger δ most trials would leave the skin and most
/// accepted ones relist. (Measured on a γ = 0.25 tap, which starts at δ = 0.1: building at δ ≤ SKIN
/// costs 2.5 % fewer instructions than at δ ≤ SKIN / 2.)
pub(crate) const MAX_DELTA: f64 = SKIN;

/// Neighbour lists over borrowed storage: `refs` (N vectors), `len` (N words), `ids` (LIST · N).
#[derive(Debug)]
pub(crate) struct VerletLists<'a> {
    refs: &'a mut [[f64; 3]],
    len: &'a mut [u32],
    ids: &'a mut [u32],
    valid: bool,
}

impl<'a> VerletLists<'a> {
    /// Words of storage for `n` particles (besides `n` vectors of references).
    pub(crate) fn words(n: usize) -> usize {
        n + LIST * n
    }

    pub(crate) fn new(refs: &'a mut [[f64; 3]], len: &'a mut [u32], ids: &'a mut [u32]) -> Self {
        VerletLists {
            refs,
            len,
            ids,
            valid: false,
        }
    }

    /// Whether the lists hold for the current positions.
    #[inline]
    pub(crate) fn valid(&self) -> bool {
        self.valid
    }

    /// Forgets the lists (positions changed outside trial moves).
    pub(crate) fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Builds every list from `positions` (which `cells` holds). Leaves the lists invalid if the
    /// grid is too small for them.
    pub(crate) fn build(&mut self, world: &World, cells: &SlotCells<'_>, positions: &[[f64; 3]]) {
        self.valid = false;
        if !cells.wide_enough() {
            return;
        }
        self.refs.copy_from_slice(positions);
        for i in 0..positions.len() {
            let r = self.refs[i];
            let mut k = 0;
            let mut full = false;
            let (refs, ids) = (&*self.refs, &mut self.ids[i * LIST..(i + 1) * LIST]);
            cells.for_each_within(&r, SEARCH, |j| {
                if j != i && world.distance2(&r, &refs[j]) < REACH * REACH {
                    if k == LIST {
                        full = true;
                    } else {
                        ids[k] = j as u32;
                        k += 1;
                    }
                }
            });
            if full {
                return;
            }
            self.len[i] = k as u32;
        }
        self.valid = true;
    }

    /// Whether `q` (the trial position of `i`) is within the skin of `i`'s reference. The plain
    /// difference is never shorter than the minimum image: near a periodic face this may say no
    /// where the skin holds, which only sends the trial to the cell search.
    #[inline]
    pub(crate) fn inside(&self, i: usize, q: &[f64; 3]) -> bool {
        let r = &self.refs[i];
        let (dx, dy, dz) = (q[0] - r[0], q[1] - r[1], q[2] - r[2]);
        dx * dx + dy * dy + dz * dz <= SKIN * SKIN
    }

    /// Requests `i`'s reference, length and list into cache.
    #[inline(always)]
    pub(crate) fn prefetch(&self, i: usize) {
        hint::prefetch(self.refs, i);
        hint::prefetch(self.len, i);
        hint::prefetch(self.ids, i * LIST);
    }

    /// The list of `i`, in no particular order (the caller may reorder it).
    #[inline]
    pub(crate) fn list_mut(&mut self, i: usize) -> &mut [u32] {
        &mut self.ids[i * LIST..i * LIST + self.len[i] as usize]
    }

    /// After an accepted move of `i` to `q` (already in `cells`): if `q` left the skin, makes it
    /// `i`'s reference and rebuilds `i`'s list and its entries in the others' lists.
    #[inline]
    pub(crate) fn moved(&mut self, world: &World, cells: &SlotCells<'_>, i: usize, q: [f64; 3]) {
        if self.inside(i, &q) {
            return;
        }
        self.relist(world, cells, i, q);
    }

    fn relist(&mut self, world: &World, cells: &SlotCells<'_>, i: usize, q: [f64; 3]) {
        for k in 0..self.len[i] as usize {
            let j = self.ids[i * LIST + k] as usize;
            let list = &mut self.ids[j * LIST..j * LIST + self.len[j] as usize];
            if let Some(at) = list.iter().position(|&m| m as usize == i) {
                let last = list.len() - 1;
                list.swap(at, last);
                self.len[j] -= 1;
            }
        }
        self.refs[i] = q;
        self.len[i] = 0;
        let mut full = false;
        let (refs, len, ids) = (&*self.refs, &mut *self.len, &mut *self.ids);
        cells.for_each_within(&q, SEARCH, |j| {
            if j != i && world.distance2(&q, &refs[j]) < REACH * REACH {
                let (a, b) = (len[i] as usize, len[j] as usize);
                if a == LIST || b == LIST {
                    full = true;
                    return;
                }
                ids[i * LIST + a] = j as u32;
                ids[j * LIST + b] = i as u32;
                len[i] += 1;
                len[j] += 1;
            }
        });
        if full {
            self.valid = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn list_capacity_covers_the_packing_bound() {
        let s = 1.0 - 2.0 * SKIN - 1e-9;
        let bound = libm::pow(1.0 + 2.0 * REACH / s, 3.0) - 1.0;
        assert!(bound - 1.0 < LIST as f64, "bound {bound} vs {LIST}");
    }
}
