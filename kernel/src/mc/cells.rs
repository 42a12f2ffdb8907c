//! The Monte Carlo cell list: fixed slots per cell, holding copies of the positions so that an
//! overlap test reads memory in cell order, and an accepted move updates it in O(1).

use crate::grid::GridDims;
use crate::Error;

/// Cells of side ≥ d with `capacity` slots each; a particle's slot is found through its entry of
/// `at` (cell, slot in the cell: side by side, so an accepted move reads one line for both). Slot order inside a cell never affects a result (overlap tests are yes/no).
#[derive(Debug)]
pub(crate) struct SlotCells<'a> {
    pub dims: GridDims,
    capacity: usize,
    count: &'a mut [u32],
    ids: &'a mut [u32],
    pos: &'a mut [[f64; 3]],
    at: &'a mut [[u32; 2]],
}

impl<'a> SlotCells<'a> {
    pub(crate) fn new(
        dims: GridDims,
        capacity: usize,
        count: &'a mut [u32],
        ids: &'a mut [u32],
        pos: &'a mut [[f64; 3]],
        at: &'a mut [[u32; 2]],
    ) -> Self {
        count.fill(0);
        SlotCells {
            dims,
            capacity,
            count,
            ids,
            pos,
            at,
        }
    }

    /// Requests the line that says where particle `i`'s slot is (read by an accepted move).
    #[inline(always)]
    pub(crate) fn prefetch_index(&self, i: usize) {
        crate::hint::prefetch(self.at, i);
    }

    /// Requests the line of particle `i`'s slot (written by an accepted move); reads `i`'s
    /// [`SlotCells::prefetch_index`] line, so best once it is in cache.
    #[inline(always)]
    pub(crate) fn prefetch_slot(&self, i: usize) {
        if let Some(&[c, s]) = self.at.get(i) {
            crate::hint::prefetch(self.pos, c as usize * self.capacity + s as usize);
        }
    }

    pub(crate) fn clear(&mut self) {
        self.count.fill(0);
    }

    /// Whether the cell that would hold `p` has room for one more particle (not counting `i` if
    /// it is already there).
    #[inline]
    pub(crate) fn has_room(&self, i: usize, p: &[f64; 3]) -> bool {
        let c = self.dims.cell_of(p);
        c == self.at[i][0] as usize || (self.count[c] as usize) < self.capacity
    }

    /// Puts particle `i` (not yet in any cell) at `p`.
    pub(crate) fn insert(&mut self, i: usize, p: [f64; 3]) -> Result<(), Error> {
        let c = self.dims.cell_of(&p);
        let s = self.count[c] as usize;
        if s >= self.capacity {
            return Err(Error::Capacity);
        }
        let k = c * self.capacity + s;
        self.ids[k] = i as u32;
        self.pos[k] = p;
        self.count[c] += 1;
        self.at[i] = [c as u32, s as u32];
        Ok(())
    }

    /// The cell that would hold `p`, if it has room for particle `i` (see [`SlotCells::has_room`]).
    #[inline]
    pub(crate) fn room(&self, i: usize, p: &[f64; 3]) -> Option<usize> {
        let c = self.dims.cell_of(p);
        (c == self.at[i][0] as usize || (self.count[c] as usize) < self.capacity).then_some(c)
    }

    /// Moves particle `i` to `p`; the caller has checked [`SlotCells::has_room`].
    #[inline]
    pub(crate) fn relocate(&mut self, i: usize, p: [f64; 3]) {
        self.relocate_into(i, p, self.dims.cell_of(&p));
    }

    /// Moves particle `i` to `p` in cell `c`, which [`SlotCells::room`] returned for them.
    #[inline]
    pub(crate) fn relocate_into(&mut self, i: usize, p: [f64; 3], c: usize) {
        let old = self.at[i][0] as usize;
        if c == old {
            self.pos[old * self.capacity + self.at[i][1] as usize] = p;
            return;
        }
        // Fill the hole with the old cell's last slot.
        let hole = self.at[i][1] as usize;
        let last = self.count[old] as usize - 1;
        let (kh, kl) = (old * self.capacity + hole, old * self.capacity + last);
        let moved = self.ids[kl];
        self.ids[kh] = moved;
        self.pos[kh] = self.pos[kl];
        self.at[moved as usize][1] = hole as u32;
        self.count[old] -= 1;
        let s = self.count[c] as usize;
        debug_assert!(s < self.capacity, "relocate into a full cell");
        let k = c * self.capacity + s;
        self.ids[k] = i as u32;
        self.pos[k] = p;
        self.count[c] += 1;
        self.at[i] = [c as u32, s as u32];
    }

    /// Whether the grid has at least 5 cells along x and z: then the ±2 cells around a point are
    /// distinct and [`SlotCells::blocks`] can decide.
    #[inline]
    pub(crate) fn wide_enough(&self) -> bool {
        self.dims.nx >= 5 && self.dims.nz >= 5
    }

    /// Calls `f(j)` for every particle in the cells that come within `reach` (at most 2 d) of `p`,
    /// so for at least every particle within `reach` of `p`. Needs [`wide_enough`].
    ///
    /// [`wide_enough`]: SlotCells::wide_enough
    pub(crate) fn for_each_within(&self, p: &[f64; 3], reach: f64, mut f: impl FnMut(usize)) {
        let d = &self.dims;
        let (ix, iy, iz) = d.coords(p);
        // Gaps from p to the cells at offsets −2..=2 along an axis (0 for its own cell). Rounding
        // of these is ~10⁻¹⁵ d; callers pass a reach with a margin far above that.
        let gaps = |x: f64, i: u32, s: f64| {
            let lo = x - f64::from(i) * s;
            let hi = f64::from(i + 1) * s - x;
            [lo + s, lo, 0.0, hi, hi + s].map(|g: f64| g.max(0.0) * g.max(0.0))
        };
        let (gx, gy, gz) = (
            gaps(p[0], ix, d.sx),
            gaps(p[1], iy, d.sy),
            gaps(p[2], iz, d.sz),
        );
        let reach2 = reach * reach;
        let wrap = |i: u32, k: u32, n: u32| (i + n + k - 2) % n;
        for ky in 0..5u32 {
            let jy = iy + ky;
            if jy < 2 || jy - 2 >= d.ny || gy[ky as usize] >= reach2 {
                continue;
            }
            for kz in 0..5u32 {
                let gyz = gy[ky as usize] + gz[kz as usize];
                if gyz >= reach2 {
                    continue;
                }
                let jz = wrap(iz, kz, d.nz);
                for kx in 0..5u32 {
                    if gyz + gx[kx as usize] >= reach2 {
                        continue;
                    }
                    let c = d.index(wrap(ix, kx, d.nx), jy - 2, jz);
                    let base = c * self.capacity;
                    for &j in &self.ids[base..base + self.count[c] as usize] {
                        f(j as usize);
                    }
                }
            }
        }
    }

    /// Whether a sphere at `p` would overlap any particle other than `skip` (distance < d, with
    /// d = 1).
    #[inline]
    pub(crate) fn overlaps(&self, skip: usize, p: &[f64; 3]) -> bool {
        self.overlapper(skip, p).is_some()
    }

    /// A particle other than `skip` that a sphere at `p` would overlap, if any: the first one found
    /// by [`SlotCells::overlaps`]' search, so `overlapper(..).is_some() == overlaps(..)`.
    #[inline]
    pub(crate) fn overlapper(&self, skip: usize, p: &[f64; 3]) -> Option<usize> {
        let mut hit = None;
        self.dims.for_each_neighbour(p, |n| {
            let base = n.cell * self.capacity;
            let end = base + self.count[n.cell] as usize;
            let (ids, pos) = (&self.ids[base..end], &self.pos[base..end]);
            for (&j, q) in ids.iter().zip(pos) {
                let dx = q[0] + n.shift_x - p[0];
                let dy = q[1] - p[1];
                let dz = q[2] + n.shift_z - p[2];
                if dx * dx + dy * dy + dz * dz < 1.0 && j as usize != skip {
                    hit = Some(j as usize);
                    return true;
                }
            }
            false
        });
        hit
    }

    /// Whether any sphere at `positions[j]`, `j` in `list` (none of them the mover), blocks a sphere
    /// at `p` in the sense of [`SlotCells::blocks`]. Needs [`SlotCells::wide_enough`]. Rare: for
    /// the trials the lists' single-precision scan cannot decide.
    #[cold]
    pub(crate) fn any_blocks(
        &self,
        positions: &[[f64; 3]],
        mut list: impl Iterator<Item = usize>,
        p: &[f64; 3],
    ) -> bool {
        list.any(|j| self.blocks(&positions[j], p))
    }

    /// Whether the sphere at `q` (particle `j`, not the one moving) blocks a sphere at `p` in the
    /// sense of [`SlotCells::overlaps`]: `q` lies in one of the 27 cells around `p` and the
    /// distance, computed with that cell's shift exactly as the cell search computes it, is < 1.
    /// A `true` here therefore implies `overlaps(..)`; a `false` says nothing. Needs
    /// [`SlotCells::wide_enough`]: with at least 5 cells a side, the minimum-image shift of a point
    /// in a neighbour cell is the cell's own shift with a margin of half a cell.
    #[inline]
    pub(crate) fn blocks(&self, q: &[f64; 3], p: &[f64; 3]) -> bool {
        let (lx, lz) = (self.dims.lx(), self.dims.lz());
        let shift = |d: f64, l: f64| {
            if d > 0.5 * l {
                -l
            } else if d < -0.5 * l {
                l
            } else {
                0.0
            }
        };
        let sx = shift(q[0] - p[0], lx);
        let sz = shift(q[2] - p[2], lz);
        let dx = q[0] + sx - p[0];
        let dy = q[1] - p[1];
        let dz = q[2] + sz - p[2];
        self.hit(dx * dx + dy * dy + dz * dz, q, p)
    }

    /// Whether squared distance `r2` between `q` and `p`, computed as the cell search computes it,
    /// is a hit of the cell search.
    #[inline(always)]
    fn hit(&self, r2: f64, q: &[f64; 3], p: &[f64; 3]) -> bool {
        // Closer than 1 − 10⁻¹⁰ (cells are at least 1 wide): the cell coordinates of p and q, even
        // as rounded, differ by at most one on every axis, so the cell search looks at q's cell.
        r2 < 1.0 && (r2 < Self::SURE || self.neighbour_cells(q, p))
    }

    /// Below this squared distance a hit needs no cell check (see [`SlotCells::hit`]).
    const SURE: f64 = 1.0 - 2e-10;

    /// Whether `q`'s cell is one of the 27 around `p`'s (a hit within rounding of contact).
    #[cold]
    fn neighbour_cells(&self, q: &[f64; 3], p: &[f64; 3]) -> bool {
        let (ax, ay, az) = self.dims.coords(p);
        let (bx, by, bz) = self.dims.coords(q);
        let near = |a: u32, b: u32, n: u32| a == b || (a + 1) % n == b || (b + 1) % n == a;
        near(ax, bx, self.dims.nx) && ay.abs_diff(by) <= 1 && near(az, bz, self.dims.nz)
    }
}
