//! Verlet neighbour lists with a skin for the trial move's overlap test, rebuilt locally.
//!
//! Each particle `i` has a reference position `ref_i` and a list of every `j` with
//! `|ref_i − ref_j| < REACH` (minimum image; the lists are exact and symmetric). While every particle
//! stays within `SKIN` of its reference, a sphere that `i` would overlap at a trial position `q` with
//! `|q − ref_i| ≤ SKIN` is on `i`'s list, since `|ref_i − ref_j| ≤ SKIN + 1 + SKIN < REACH`.
//!
//! The list holds, beside each partner's index, a copy of the partner's current position: in fixed
//! point (2⁻²³ d units, modulo 2³²), as the periodic image nearest `ref_i`. So a trial reads one
//! contiguous block (no position looked up through an index, no periodic shift per candidate), and
//! the scan tests four candidates at a time with exact integer differences squared in `f32`,
//! without a branch. An accepted move writes the mover's new position into the copies its partners
//! hold (found through `back`, the mover's slot in each partner's list; only stores).
//!
//! The scan decides alone only outside a band of 10⁻⁵ d² around contact, far above its rounding; a
//! listed sphere within the band sends the trial to the exact test, each candidate tested exactly
//! as the cell search tests it ([`SlotCells::blocks`]), so the answer is always the cell search's
//! (≈ 150 trials in 10⁶ go there). A trial beyond the skin is blocked by a listed blocker, and
//! otherwise goes to the cell search; if it is accepted the mover takes its new position as
//! reference and its list is rebuilt from the cells (O(1)); no global rebuild happens while the
//! lists stay valid. Moves outside trial moves (pour, taps, imports) invalidate the lists; the next
//! trial at a small enough δ rebuilds them in O(N).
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

/// What a list scan says about a trial position (see [`VerletLists::scan`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Scan {
    /// A listed sphere overlaps it, beyond any rounding doubt.
    Blocked,
    /// A listed sphere is within rounding of contact: only the exact test can tell.
    Unsure,
    /// No listed sphere overlaps it, beyond any rounding doubt.
    Clear,
}

/// Fixed-point units per d of the list copies: 2²³, so that a difference below 2 d is an `i32`
/// that `f32` holds exactly.
const UNIT: f64 = 8_388_608.0;

/// Half-width of the band around contact (in d²) where the scan defers to the exact test. A copy
/// is its coordinate rounded to a unit (a periodic shift one rounded box side), so a difference is
/// within 1.5 units ≈ 1.8 × 10⁻⁷ d of the exact one (and exact in `f32`, being below 2²⁴ units);
/// with the rounding of the `f32` squares and sums, r² near contact is within ≈ 10⁻⁶ of the exact
/// one, and 10⁻⁵ is ten times that.
const BAND: f64 = 1e-5;

/// r² (in units²) below which the scan's verdict is a sure hit, and above which a sure miss.
const SURE_HIT: f32 = ((1.0 - BAND) * UNIT * UNIT) as f32;
const SURE_MISS: f32 = ((1.0 + BAND) * UNIT * UNIT) as f32;

/// A coordinate in units, rounded to nearest, modulo 2³² (differences of nearby points are
/// exact `i32`s). Adding 1.5 · 2⁵² puts the rounded integer in the low mantissa bits: no
/// saturating conversion, and exact for |x| < 2²⁸ d.
#[inline(always)]
fn fixed(x: f64) -> u32 {
    (x * UNIT + 6_755_399_441_055_744.0).to_bits() as u32
}

/// −1, 0 or 1: the periodic shift (in box lengths) that brings `x` nearest to `r`, without a
/// branch (whether a neighbour is across a periodic face is a coin toss).
#[inline(always)]
fn shift(x: f64, r: f64, l: f64) -> i32 {
    let d = x - r;
    i32::from(d < -0.5 * l) - i32::from(d > 0.5 * l)
}

/// One group of four slots of [`VerletLists::scan`]: marks in `hit` and `near` the slots closer
/// to `q` than the band's lower and upper edge. A function of its own, always inlined: as a
/// closure called twice, a build with LTO and one codegen unit kept it out of line and scalar.
#[inline(always)]
fn group(g: &[u32], q: &[u32; 3], hit: &mut [u32; 4], near: &mut [u32; 4]) {
    for l in 0..4 {
        let dx = g[l].wrapping_sub(q[0]) as i32 as f32;
        let dy = g[4 + l].wrapping_sub(q[1]) as i32 as f32;
        let dz = g[8 + l].wrapping_sub(q[2]) as i32 as f32;
        let r2 = dx * dx + dy * dy + dz * dz;
        hit[l] |= u32::from(r2 < SURE_HIT);
        near[l] |= u32::from(r2 < SURE_MISS);
    }
}

/// An entry of `back`: the slot of the owner in the partner's list (bits 0–5), and the image of
/// the owner that the partner's copy holds, as periodic shifts + 1 along x (bits 6–7) and z
/// (bits 8–9).
struct Back;

// A slot must fit in the 6 bits of a `Back` entry.
const _: () = assert!(LIST <= 64);

impl Back {
    #[inline(always)]
    fn slot(e: u32) -> usize {
        (e & 63) as usize
    }

    #[inline(always)]
    fn with_slot(e: u32, slot: usize) -> u32 {
        (e & !63) | slot as u32
    }

    #[inline(always)]
    fn image(sx: i32, sz: i32) -> u32 {
        (((sx + 1) as u32) << 6) | (((sz + 1) as u32) << 8)
    }

    #[inline(always)]
    fn x(e: u32) -> usize {
        ((e >> 6) & 3) as usize
    }

    #[inline(always)]
    fn z(e: u32) -> usize {
        ((e >> 8) & 3) as usize
    }
}

/// Neighbour lists over borrowed storage: `refs` (N records of a reference and a length), and per particle
/// `LIST` slots of: partner index, the slot of this particle in the partner's list (`back`), and
/// a copy of the partner's current position in fixed point, as the image nearest this particle's
/// reference (`rel`, see [`at`] for the layout). Slots from a list's length up to the next
/// multiple of 4, and at least up to [`MIN_SLOTS`], are padding, far above the list's owner.
#[derive(Debug)]
pub(crate) struct VerletLists<'a> {
    /// Per particle its reference (x, y, z) and its list's length (see [`VerletLists::len`]): one
    /// 32-byte record, so one line for both.
    refs: &'a mut [[f64; 4]],
    /// Partners, back entries and copies of every list (see [`VerletLists::rel`] for the layout).
    w: &'a mut [u32],
    /// Particles.
    n: usize,
    /// Box sides in units, rounded.
    sides: [u32; 2],
    valid: bool,
}

/// Slots every scan reads (the rest of them padding): most lists are shorter, and a scan of fixed
/// length ends without a mispredicted branch.
/// (8 in the unit tests, whose beds have lists of up to ~12: so they exercise the cold slots too;
/// no result depends on it.)
const MIN_SLOTS: usize = if cfg!(test) { 8 } else { 16 };

/// Words of a particle's hot block: the copies (x, y, z), partners and back entries of its
/// first [`MIN_SLOTS`] slots, side by side, so a trial reads one contiguous run of lines.
const HOT: usize = 5 * MIN_SLOTS;

/// Bytes of a cache line, and words of `w` per line.
const LINE_BYTES: usize = 64;
const LINE_WORDS: usize = LINE_BYTES / 4;

// A hot block is a whole number of lines, so that aligning the first aligns them all (not in the
// unit tests' shorter blocks).
const _: () = assert!(cfg!(test) || (4 * HOT).is_multiple_of(LINE_BYTES));

/// Words of a particle's cold block: the same for its other slots (rarely used).
const COLD: usize = 5 * (LIST - MIN_SLOTS);

impl<'a> VerletLists<'a> {
    /// Words of storage for `n` particles: the blocks, and up to [`LINE_WORDS`] − 1 words
    /// skipped to start them on a cache line.
    pub(crate) fn words(n: usize) -> usize {
        (HOT + COLD) * n + LINE_WORDS - 1
    }

    /// Floats of storage for `n` particles: a reference and a length each, and up to 3 floats
    /// skipped to start the records on 32 bytes (so none straddles two lines).
    pub(crate) fn floats(n: usize) -> usize {
        4 * n + 3
    }

    /// Lists for `n` particles over `floats` and `words` (of [`VerletLists::floats`] and
    /// [`VerletLists::words`]), in `world`.
    pub(crate) fn new(
        world: &World,
        n: usize,
        floats: &'a mut [f64],
        words: &'a mut [u32],
    ) -> Self {
        let skip = (floats.as_ptr().addr().wrapping_neg() % 32) / 8;
        let refs = floats[skip..skip + 4 * n].as_chunks_mut::<4>().0;
        let w = words;
        // Hot blocks are 5 lines long: starting them on a line boundary makes a scan's copies
        // 3 lines, not 4, and a whole block 5, not 6. The skip depends on where the host's buffer
        // lies, never a result.
        let skip = (w.as_ptr().addr().wrapping_neg() % LINE_BYTES) / 4;
        let w = &mut w[skip..skip + (HOT + COLD) * n];
        VerletLists {
            refs,
            w,
            n,
            sides: [
                libm::round(world.lx * UNIT) as i64 as u32,
                libm::round(world.lz * UNIT) as i64 as u32,
            ],
            valid: false,
        }
    }

    /// `i`'s reference.
    #[inline(always)]
    fn reference(&self, i: usize) -> [f64; 3] {
        let r = &self.refs[i];
        [r[0], r[1], r[2]]
    }

    /// The length of `i`'s list: the bits of the record's fourth float (a bit pattern, never used
    /// in arithmetic; a float conversion would cost a saturating conversion per read).
    #[inline(always)]
    pub(crate) fn len(&self, i: usize) -> usize {
        self.refs[i][3].to_bits() as usize
    }

    #[inline(always)]
    fn set_len(&mut self, i: usize, k: usize) {
        self.refs[i][3] = f64::from_bits(k as u64);
    }

    /// Where slot `k` of particle `i` lives: the start of its block (the particle's hot block for
    /// the first MIN_SLOTS slots, its cold block after all hot ones for the rest), the slots that
    /// block holds, and the slot's place in it. A block is the copies (x, y, z) of its slots, then
    /// their partners, then their back entries.
    #[inline(always)]
    fn place(&self, i: usize, k: usize) -> (usize, usize, usize) {
        if k < MIN_SLOTS {
            (i * HOT, MIN_SLOTS, k)
        } else {
            (self.n * HOT + i * COLD, LIST - MIN_SLOTS, k - MIN_SLOTS)
        }
    }

    /// Index of the x copy of slot `k` of particle `i` (y and z follow at +4 and +8): slots come
    /// in groups of four, each group's x, y and z words side by side.
    #[inline(always)]
    fn rel(&self, i: usize, k: usize) -> usize {
        let (block, _, k) = self.place(i, k);
        block + 3 * k - 2 * (k % 4)
    }

    /// Index of the partner in slot `k` of `i`'s list.
    #[inline(always)]
    fn id(&self, i: usize, k: usize) -> usize {
        let (block, slots, k) = self.place(i, k);
        block + 3 * slots + k
    }

    /// Index of the [`Back`] entry of slot `k` of `i`'s list.
    #[inline(always)]
    fn bk(&self, i: usize, k: usize) -> usize {
        let (block, slots, k) = self.place(i, k);
        block + 4 * slots + k
    }

    /// `p` in units as the image shifted by (`sx`, `sz`) box sides.
    #[inline(always)]
    fn units(&self, p: &[f64; 3], sx: i32, sz: i32) -> [u32; 3] {
        [
            fixed(p[0]).wrapping_add((sx as u32).wrapping_mul(self.sides[0])),
            fixed(p[1]),
            fixed(p[2]).wrapping_add((sz as u32).wrapping_mul(self.sides[1])),
        ]
    }

    /// The partners within REACH of `r` (a reference for particle `i`) among the references, or
    /// `None` if there are more than a list holds.
    fn within_reach(
        &self,
        world: &World,
        cells: &SlotCells<'_>,
        i: usize,
        r: &[f64; 3],
    ) -> Option<([u32; LIST], usize)> {
        let (mut found, mut count, mut full) = ([0u32; LIST], 0, false);
        cells.for_each_within(r, SEARCH, |j| {
            if j != i && world.distance2(r, &self.reference(j)) < REACH * REACH {
                if count == LIST {
                    full = true;
                } else {
                    found[count] = j as u32;
                    count += 1;
                }
            }
        });
        (!full).then_some((found, count))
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
        for (r, p) in self.refs.iter_mut().zip(positions) {
            *r = [p[0], p[1], p[2], 0.0];
        }
        for i in 0..positions.len() {
            let Some((found, k)) = self.within_reach(world, cells, i, &self.reference(i)) else {
                return;
            };
            for (slot, &j) in found[..k].iter().enumerate() {
                let at = self.id(i, slot);
                self.w[at] = j;
            }
            self.set_len(i, k);
        }
        // The lists are symmetric: find each particle in its partners' lists, then the copies
        // (each one's image goes into the partner's entry, which the partner's moves use).
        for i in 0..positions.len() {
            for k in 0..self.len(i) {
                let j = self.w[self.id(i, k)] as usize;
                let Some(b) = (0..self.len(j)).find(|&b| self.w[self.id(j, b)] as usize == i)
                else {
                    return;
                };
                let at = self.bk(i, k);
                self.w[at] = b as u32;
            }
        }
        for i in 0..positions.len() {
            for k in 0..self.len(i) {
                let j = self.w[self.id(i, k)] as usize;
                let b = Back::slot(self.w[self.bk(i, k)]);
                let image = self.copy(world, i, k, &positions[j]);
                let at = self.bk(j, b);
                self.w[at] |= image;
            }
            self.pad_from(i, self.len(i));
        }
        self.valid = true;
    }

    /// Writes `p` (the position of the partner in slot `k` of `i`'s list) into the slot's copy.
    /// Returns the image it took, as [`Back`] bits for the partner's entry of `i`.
    #[inline(always)]
    fn copy(&mut self, world: &World, i: usize, k: usize, p: &[f64; 3]) -> u32 {
        let r = &self.refs[i];
        let (sx, sz) = (shift(p[0], r[0], world.lx), shift(p[2], r[2], world.lz));
        let (a, c) = (self.rel(i, k), self.units(p, sx, sz));
        self.w[a] = c[0];
        self.w[a + 4] = c[1];
        self.w[a + 8] = c[2];
        Back::image(sx, sz)
    }

    /// Pads slots `from ..` up to the next multiple of 4 of `i`'s list, and at least up to
    /// [`MIN_SLOTS`].
    #[inline]
    fn pad_from(&mut self, i: usize, from: usize) {
        for k in from..from.next_multiple_of(4).max(MIN_SLOTS) {
            self.pad(i, k);
        }
    }

    /// Makes slot `k` of `i`'s list a pad: 2⁸ d above `i`'s reference, so far from any trial of
    /// `i` (its x and z are irrelevant then).
    #[inline]
    fn pad(&mut self, i: usize, k: usize) {
        let a = self.rel(i, k);
        self.w[a] = 0;
        self.w[a + 4] = fixed(self.refs[i][1]).wrapping_add(1 << 31);
        self.w[a + 8] = 0;
    }

    /// `q` (a trial position of `i`) in units as the image nearest `i`'s reference, and whether
    /// it is within the skin of it.
    #[inline]
    pub(crate) fn frame(&self, world: &World, i: usize, q: &[f64; 3]) -> ([u32; 3], bool) {
        let r = &self.refs[i];
        let (sx, sz) = (shift(q[0], r[0], world.lx), shift(q[2], r[2], world.lz));
        let d = [
            q[0] - r[0] + f64::from(sx) * world.lx,
            q[1] - r[1],
            q[2] - r[2] + f64::from(sz) * world.lz,
        ];
        let inside = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= SKIN * SKIN;
        (self.units(q, sx, sz), inside)
    }

    /// Whether a sphere at `q` (in units, from [`VerletLists::frame`]) meets one of `i`'s listed
    /// spheres: differences of the fixed-point copies, exact, squared in `f32`, four slots at a
    /// time and with no branch on the candidates. A verdict is sure only outside the [`BAND`]
    /// around contact.
    #[inline]
    pub(crate) fn scan(&self, i: usize, q: &[u32; 3]) -> Scan {
        let groups = self.len(i).div_ceil(4).max(MIN_SLOTS / 4);
        let (mut hit, mut near) = ([0u32; 4], [0u32; 4]);
        // The first MIN_SLOTS slots always (a loop of fixed length), then any further groups.
        let head = &self.w[i * HOT..i * HOT + 3 * MIN_SLOTS];
        let cold = self.n * HOT + i * COLD;
        let tail = &self.w[cold..cold + (groups - MIN_SLOTS / 4) * 12];
        for g in head.chunks_exact(12) {
            group(g, q, &mut hit, &mut near);
        }
        for g in tail.chunks_exact(12) {
            group(g, q, &mut hit, &mut near);
        }
        if (hit[0] | hit[1] | hit[2] | hit[3]) != 0 {
            Scan::Blocked
        } else if (near[0] | near[1] | near[2] | near[3]) != 0 {
            Scan::Unsure
        } else {
            Scan::Clear
        }
    }

    /// Requests `i`'s reference, length and hot block (copies, partners, back entries: what a
    /// scan and an accepted move within the skin read) into cache.
    #[inline(always)]
    pub(crate) fn prefetch(&self, i: usize) {
        hint::prefetch(self.refs, i);
        for line in 0..HOT / LINE_WORDS {
            hint::prefetch(self.w, i * HOT + LINE_WORDS * line);
        }
    }

    /// The partners of `i`, in no particular order.
    #[inline]
    pub(crate) fn partners(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        (0..self.len(i)).map(move |k| self.w[self.id(i, k)] as usize)
    }

    /// After an accepted move of `i` from `p` to `q` (already in `positions` and `cells`): within
    /// the skin (`inside`), `i`'s copies in its partners' lists become `q` in units, each as the
    /// image its entry names; beyond it, `q` becomes `i`'s reference and its list is rebuilt,
    /// with its entries in the others' lists.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(crate) fn moved(
        &mut self,
        world: &World,
        cells: &SlotCells<'_>,
        positions: &[[f64; 3]],
        i: usize,
        p: &[f64; 3],
        q: [f64; 3],
        inside: bool,
    ) {
        if !inside {
            self.relist(world, cells, positions, i, q);
            return;
        }
        // Each copy of i is its new position in fixed point, shifted to the image its partner
        // sees (kept in the entry): only stores, nothing of the partner's is read. A move across
        // a periodic face keeps every image where it was: the images' shifts change by the wrap.
        let (wx, wz) = (shift(q[0], p[0], world.lx), shift(q[2], p[2], world.lz));
        let (x, z) = (fixed(q[0]), fixed(q[2]));
        let [sx, sz] = self.sides;
        let xs = [x.wrapping_sub(sx), x, x.wrapping_add(sx), x];
        let zs = [z.wrapping_sub(sz), z, z.wrapping_add(sz), z];
        let y = fixed(q[1]);
        let wrap = Back::image(wx, wz).wrapping_sub(Back::image(0, 0));
        let len = self.len(i);
        if wrap != 0 {
            for k in 0..len {
                let at = self.bk(i, k);
                self.w[at] = self.w[at].wrapping_add(wrap);
            }
        }
        // The hot slots as one run of entries, then any cold ones.
        let (hot, base) = (len.min(MIN_SLOTS), self.id(i, 0));
        for k in 0..hot {
            let (j, e) = (self.w[base + k], self.w[base + MIN_SLOTS + k]);
            self.store(j as usize, e, &xs, y, &zs);
        }
        for k in hot..len {
            let (j, e) = (self.w[self.id(i, k)], self.w[self.bk(i, k)]);
            self.store(j as usize, e, &xs, y, &zs);
        }
    }

    /// Writes the mover's new position into slot `Back::slot(e)` of `j`'s list, as the image `e`
    /// names (`xs`, `zs`: the x and z of the position shifted by −1, 0, +1 box sides).
    #[inline(always)]
    fn store(&mut self, j: usize, e: u32, xs: &[u32; 4], y: u32, zs: &[u32; 4]) {
        let a = self.rel(j, Back::slot(e));
        let c = &mut self.w[a..a + 9];
        c[0] = xs[Back::x(e)];
        c[4] = y;
        c[8] = zs[Back::z(e)];
    }

    fn relist(
        &mut self,
        world: &World,
        cells: &SlotCells<'_>,
        positions: &[[f64; 3]],
        i: usize,
        q: [f64; 3],
    ) {
        // Take i out of every partner's list: its slot gets the list's last entry.
        for k in 0..self.len(i) {
            let j = self.w[self.id(i, k)] as usize;
            let b = Back::slot(self.w[self.bk(i, k)]);
            let last = self.len(j) - 1;
            if b != last {
                let (m, c) = (self.w[self.id(j, last)], self.w[self.bk(j, last)]);
                let (at_id, at_bk) = (self.id(j, b), self.bk(j, b));
                self.w[at_id] = m;
                self.w[at_bk] = c;
                let theirs = self.bk(m as usize, Back::slot(c));
                self.w[theirs] = Back::with_slot(self.w[theirs], b);
                let (from, to) = (self.rel(j, last), self.rel(j, b));
                for axis in 0..3 {
                    self.w[to + 4 * axis] = self.w[from + 4 * axis];
                }
            }
            self.pad(j, last);
            self.set_len(j, last);
        }
        self.refs[i] = [q[0], q[1], q[2], 0.0];
        // Every new partner needs a free slot too.
        let room = |(found, count): &([u32; LIST], usize)| {
            found[..*count].iter().all(|&j| self.len(j as usize) < LIST)
        };
        let Some((found, count)) = self.within_reach(world, cells, i, &q).filter(room) else {
            self.valid = false;
            return;
        };
        for (a, &j) in found[..count].iter().enumerate() {
            let j = j as usize;
            let b = self.len(j);
            let (at_i, at_j) = (self.id(i, a), self.id(j, b));
            self.w[at_i] = j as u32;
            self.w[at_j] = i as u32;
            self.set_len(j, b + 1);
            if b.is_multiple_of(4) && b >= MIN_SLOTS {
                self.pad_from(j, b + 1);
            }
            let seen_by_j = self.copy(world, j, b, &q);
            let seen_by_i = self.copy(world, i, a, &positions[j]);
            let (at_i, at_j) = (self.bk(i, a), self.bk(j, b));
            self.w[at_i] = b as u32 | seen_by_j;
            self.w[at_j] = a as u32 | seen_by_i;
        }
        self.set_len(i, count);
        self.pad_from(i, count);
    }
}

#[cfg(test)]
impl VerletLists<'_> {
    /// Panics unless the lists are exactly what they claim for `positions`: symmetric, every
    /// pair within REACH of the references listed, each entry's slot in its partner's list and
    /// image right, each copy the partner's position in fixed point as that image, pads in place.
    fn check(&self, world: &World, positions: &[[f64; 3]]) {
        assert!(self.valid);
        let n = positions.len();
        for i in 0..n {
            let len = self.len(i);
            let mut all = [0u32; LIST];
            for (k, j) in all[..len].iter_mut().enumerate() {
                *j = self.w[self.id(i, k)];
            }
            let listed = &all[..len];
            for j in 0..n {
                let near = j != i
                    && world.distance2(&self.reference(i), &self.reference(j)) < REACH * REACH;
                assert_eq!(listed.contains(&(j as u32)), near, "pair {i} {j}");
            }
            for (k, &j) in listed.iter().enumerate() {
                let (j, b) = (j as usize, Back::slot(self.w[self.bk(i, k)]));
                let e = self.w[self.bk(j, b)];
                assert_eq!(self.w[self.id(j, b)], i as u32);
                assert_eq!(Back::slot(e), k, "back of {i} {k}");
                // The copy of j in i's list, and the image j's entry says it is.
                let r = &self.refs[i];
                let p = &positions[j];
                let (sx, sz) = (shift(p[0], r[0], world.lx), shift(p[2], r[2], world.lz));
                assert_eq!(
                    (Back::x(e), Back::z(e)),
                    ((sx + 1) as usize, (sz + 1) as usize)
                );
                let a = self.rel(i, k);
                let want = [
                    fixed(p[0]).wrapping_add((sx as u32).wrapping_mul(self.sides[0])),
                    fixed(p[1]),
                    fixed(p[2]).wrapping_add((sz as u32).wrapping_mul(self.sides[1])),
                ];
                let got = [self.w[a], self.w[a + 4], self.w[a + 8]];
                assert_eq!(got, want, "copy of {j} in {i}'s list");
            }
            for k in len..len.next_multiple_of(4).max(MIN_SLOTS) {
                assert_eq!(
                    self.w[self.rel(i, k) + 4],
                    fixed(self.refs[i][1]).wrapping_add(1 << 31),
                    "pad"
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;
    use crate::mc::{Mc, McConfig, Tap};
    use crate::rng::Rng;
    use crate::Storage;
    use std::vec;

    /// 300 spheres in a 6 d × 6 d box (the lists need 5 cells a side), moved at β* = 10 with a
    /// fixed δ inside the skin, so that trials relist, cross the periodic faces and sit within
    /// rounding of contact.
    fn with_lists(delta: f64, f: impl FnOnce(&mut Mc<'_>)) {
        let config = McConfig {
            particles: 300,
            box_x: 6.0,
            box_z: 6.0,
            seed: 5,
            ..McConfig::default()
        };
        let size = Mc::storage_size(&config).unwrap();
        let (mut floats, mut words) = (vec![0.0; size.floats], vec![0u32; size.words]);
        let storage = Storage {
            floats: &mut floats,
            words: &mut words,
        };
        let mut mc = Mc::new(&config, storage).unwrap();
        mc.pour().unwrap();
        // Then a settle that never ends on its own.
        mc.config = McConfig {
            beta: 10.0,
            adapt: false,
            delta_tap: delta,
            fraction_tolerance: f64::MIN_POSITIVE,
            height_tolerance: f64::MIN_POSITIVE,
            max_trials: u64::MAX,
            ..config
        };
        mc.begin_tap(Tap::Lift { gamma: 1e-12 }).unwrap();
        f(&mut mc);
    }

    #[test]
    fn lists_stay_exact_through_trials() {
        for delta in [0.02, 0.09] {
            with_lists(delta, |mc| {
                let accepted = mc.accepted;
                let mut longest = 0;
                for _ in 0..20 {
                    mc.advance(30_000).unwrap();
                    let w = mc.derived.world;
                    mc.lists.check(&w, mc.positions);
                    longest = longest.max(
                        (0..mc.positions.len())
                            .map(|i| mc.lists.len(i))
                            .max()
                            .unwrap(),
                    );
                }
                // Some lists reach the cold slots.
                assert!(longest > MIN_SLOTS, "{longest}");
                assert!(
                    mc.accepted - accepted > 20_000,
                    "{}",
                    mc.accepted - accepted
                );
            });
        }
    }

    #[test]
    fn scan_agrees_with_the_cell_search() {
        with_lists(0.05, |mc| {
            mc.advance(100_000).unwrap();
            let w = mc.derived.world;
            let mut rng = Rng::new(3, 0);
            let (mut unsure, mut blocked, mut clear) = (0, 0, 0);
            for t in 0..200_000 {
                let i = rng.below(mc.positions.len() as u32) as usize;
                let p = mc.positions[i];
                // Trial points within the skin; every fourth one pushed to a listed partner's
                // contact distance, within 10⁻⁴ d, so the band is exercised.
                let mut q = [
                    World::wrap(p[0] + rng.symmetric(0.05), w.lx),
                    p[1] + rng.symmetric(0.05),
                    World::wrap(p[2] + rng.symmetric(0.05), w.lz),
                ];
                let partners: std::vec::Vec<usize> = mc.lists.partners(i).collect();
                if t % 4 == 0 && !partners.is_empty() {
                    let j = partners[t / 4 % partners.len()];
                    let pj = mc.positions[j];
                    let d = [
                        World::min_image(q[0] - pj[0], w.lx),
                        q[1] - pj[1],
                        World::min_image(q[2] - pj[2], w.lz),
                    ];
                    let r = libm::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                    let k = (1.0 + rng.symmetric(1e-4)) / r;
                    q = [
                        World::wrap(pj[0] + d[0] * k, w.lx),
                        pj[1] + d[1] * k,
                        World::wrap(pj[2] + d[2] * k, w.lz),
                    ];
                }
                if q[1] < 0.5 {
                    continue;
                }
                let (units, inside) = mc.lists.frame(&w, i, &q);
                let truth = mc.cells.overlaps(i, &q);
                match mc.lists.scan(i, &units) {
                    Scan::Blocked => {
                        assert!(truth, "scan blocks a free point");
                        blocked += 1;
                    }
                    Scan::Clear if inside => {
                        assert!(!truth, "scan clears a blocked point");
                        clear += 1;
                    }
                    Scan::Clear => {}
                    Scan::Unsure => unsure += 1,
                }
            }
            // The band is r² within 10⁻⁵ of contact; a quarter of the points are pushed to within
            // 10⁻⁴ d of it.
            assert!(blocked > 20_000 && clear > 20_000, "{blocked} {clear}");
            assert!(unsure > 100 && unsure < 20_000, "{unsure}");
        });
    }

    #[test]
    fn list_capacity_covers_the_packing_bound() {
        let s = 1.0 - 2.0 * SKIN - 1e-9;
        let bound = libm::pow(1.0 + 2.0 * REACH / s, 3.0) - 1.0;
        assert!(bound - 1.0 < LIST as f64, "bound {bound} vs {LIST}");
    }
}
