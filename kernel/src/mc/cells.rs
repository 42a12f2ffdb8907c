//! The Monte Carlo cell list: fixed slots per cell, holding copies of the positions so that an
//! overlap test reads memory in cell order, and an accepted move updates it in O(1).

use crate::grid::GridDims;
use crate::Error;

/// Cells of side ≥ d with `capacity` slots each; a particle's slot is found through `cell_of` and
/// `slot_of`. Slot order inside a cell never affects a result (overlap tests are yes/no).
#[derive(Debug)]
pub(crate) struct SlotCells<'a> {
    pub dims: GridDims,
    capacity: usize,
    count: &'a mut [u32],
    ids: &'a mut [u32],
    pos: &'a mut [[f64; 3]],
    cell_of: &'a mut [u32],
    slot_of: &'a mut [u32],
}

impl<'a> SlotCells<'a> {
    pub(crate) fn new(
        dims: GridDims,
        capacity: usize,
        count: &'a mut [u32],
        ids: &'a mut [u32],
        pos: &'a mut [[f64; 3]],
        cell_of: &'a mut [u32],
        slot_of: &'a mut [u32],
    ) -> Self {
        count.fill(0);
        SlotCells {
            dims,
            capacity,
            count,
            ids,
            pos,
            cell_of,
            slot_of,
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
        c == self.cell_of[i] as usize || (self.count[c] as usize) < self.capacity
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
        self.cell_of[i] = c as u32;
        self.slot_of[i] = s as u32;
        Ok(())
    }

    /// Moves particle `i` to `p`; the caller has checked [`SlotCells::has_room`].
    #[inline]
    pub(crate) fn relocate(&mut self, i: usize, p: [f64; 3]) {
        let old = self.cell_of[i] as usize;
        let c = self.dims.cell_of(&p);
        if c == old {
            self.pos[old * self.capacity + self.slot_of[i] as usize] = p;
            return;
        }
        // Fill the hole with the old cell's last slot.
        let hole = self.slot_of[i] as usize;
        let last = self.count[old] as usize - 1;
        let (kh, kl) = (old * self.capacity + hole, old * self.capacity + last);
        let moved = self.ids[kl];
        self.ids[kh] = moved;
        self.pos[kh] = self.pos[kl];
        self.slot_of[moved as usize] = hole as u32;
        self.count[old] -= 1;
        let s = self.count[c] as usize;
        debug_assert!(s < self.capacity, "relocate into a full cell");
        let k = c * self.capacity + s;
        self.ids[k] = i as u32;
        self.pos[k] = p;
        self.count[c] += 1;
        self.cell_of[i] = c as u32;
        self.slot_of[i] = s as u32;
    }

    /// Whether a sphere at `p` would overlap any particle other than `skip` (distance < d, with
    /// d = 1).
    #[inline]
    pub(crate) fn overlaps(&self, skip: usize, p: &[f64; 3]) -> bool {
        self.dims.for_each_neighbour(p, |n| {
            let base = n.cell * self.capacity;
            let end = base + self.count[n.cell] as usize;
            let (ids, pos) = (&self.ids[base..end], &self.pos[base..end]);
            for (&j, q) in ids.iter().zip(pos) {
                let dx = q[0] + n.shift_x - p[0];
                let dy = q[1] - p[1];
                let dz = q[2] + n.shift_z - p[2];
                if dx * dx + dy * dy + dz * dz < 1.0 && j as usize != skip {
                    return true;
                }
            }
            false
        })
    }
}
