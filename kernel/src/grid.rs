//! Cell grids over the box, shared by the engines and the measures.
//!
//! [`GridDims`] maps a point to a cell: cells at least `reach` wide in every direction, periodic in
//! x and z, and a fixed number of layers in y whose top layer also takes every point above it (so a
//! point never falls outside the grid). Because every periodic side has at least 3 cells, the 27
//! cells around a point are distinct and hold every other point within `reach` of it.
//!
//! [`NeighbourGrid`] is a CSR cell list rebuilt in O(N) from positions (counting sort, particle
//! order kept inside each cell, so the result is deterministic).

use crate::{Error, World};

/// Cell layout of a grid. Cell index: `(iy · nz + iz) · nx + ix`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridDims {
    /// Cells along x.
    pub nx: u32,
    /// Cell layers along y (the top one is open upwards).
    pub ny: u32,
    /// Cells along z.
    pub nz: u32,
    /// Cell side along x.
    pub sx: f64,
    /// Cell side along y.
    pub sy: f64,
    /// Cell side along z.
    pub sz: f64,
    lx: f64,
    lz: f64,
}

/// A neighbour cell of a point, with the shift to add to the coordinates of the points in it so
/// that plain differences are minimum-image differences.
#[derive(Clone, Copy, Debug)]
pub struct Neighbour {
    /// Cell index.
    pub cell: usize,
    /// Shift along x (0 or ±Lx).
    pub shift_x: f64,
    /// Shift along z (0 or ±Lz).
    pub shift_z: f64,
}

impl GridDims {
    /// Cells at least `reach` wide over `world`, with layers up to `height`.
    ///
    /// # Errors
    /// [`Error::BoxTooSmall`] if a periodic side holds fewer than 3 cells of `reach`.
    pub fn new(world: &World, reach: f64, height: f64) -> Result<Self, Error> {
        let nx = libm::floor(world.lx / reach);
        let nz = libm::floor(world.lz / reach);
        if !(nx >= 3.0 && nz >= 3.0) || nx > 1e6 || nz > 1e6 {
            return Err(Error::BoxTooSmall);
        }
        let ny = libm::floor(height / reach).clamp(1.0, 1e6);
        Ok(GridDims {
            nx: nx as u32,
            ny: ny as u32,
            nz: nz as u32,
            sx: world.lx / nx,
            sy: if ny >= 1.0 {
                height.max(reach) / ny
            } else {
                reach
            },
            sz: world.lz / nz,
            lx: world.lx,
            lz: world.lz,
        })
    }

    /// Number of cells.
    #[inline]
    pub fn cells(&self) -> usize {
        self.nx as usize * self.ny as usize * self.nz as usize
    }

    /// Integer coordinates of the cell holding `p` (x and z in the box; any y ≥ 0).
    #[inline]
    pub fn coords(&self, p: &[f64; 3]) -> (u32, u32, u32) {
        // `as` saturates, so negative or huge values clamp instead of wrapping.
        let ix = ((p[0] / self.sx) as u32).min(self.nx - 1);
        let iy = ((p[1] / self.sy) as u32).min(self.ny - 1);
        let iz = ((p[2] / self.sz) as u32).min(self.nz - 1);
        (ix, iy, iz)
    }

    /// Periodic side along x.
    #[inline]
    pub fn lx(&self) -> f64 {
        self.lx
    }

    /// Periodic side along z.
    #[inline]
    pub fn lz(&self) -> f64 {
        self.lz
    }

    /// Index of the cell with coordinates `(ix, iy, iz)`.
    #[inline]
    pub fn index(&self, ix: u32, iy: u32, iz: u32) -> usize {
        (iy as usize * self.nz as usize + iz as usize) * self.nx as usize + ix as usize
    }

    /// Index of the cell holding `p`.
    #[inline]
    pub fn cell_of(&self, p: &[f64; 3]) -> usize {
        let (ix, iy, iz) = self.coords(p);
        self.index(ix, iy, iz)
    }

    /// Calls `f` for each of the (up to 27) cells around the cell of `p`, in a fixed order.
    #[inline]
    pub fn for_each_neighbour(&self, p: &[f64; 3], mut f: impl FnMut(Neighbour) -> bool) -> bool {
        let (ix, iy, iz) = self.coords(p);
        let y_lo = iy.saturating_sub(1);
        let y_hi = (iy + 1).min(self.ny - 1);
        for jy in y_lo..=y_hi {
            for dz in 0..3u32 {
                let (jz, shift_z) = wrap_index(iz, dz, self.nz, self.lz);
                for dx in 0..3u32 {
                    let (jx, shift_x) = wrap_index(ix, dx, self.nx, self.lx);
                    let n = Neighbour {
                        cell: self.index(jx, jy, jz),
                        shift_x,
                        shift_z,
                    };
                    if f(n) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// Neighbour `i − 1 + d` (d in 0..3) of cell coordinate `i` on a periodic side of `n` cells, and
/// the coordinate shift that makes differences minimum-image.
#[inline]
fn wrap_index(i: u32, d: u32, n: u32, l: f64) -> (u32, f64) {
    let j = i + d; // in 0..=n+1, offset by one
    if j == 0 {
        (n - 1, -l)
    } else if j > n {
        (0, l)
    } else {
        (j - 1, 0.0)
    }
}

/// A CSR cell list over borrowed storage, rebuilt from positions in O(N + cells).
#[derive(Debug)]
pub struct NeighbourGrid<'a> {
    dims: GridDims,
    start: &'a mut [u32],
    items: &'a mut [u32],
    len: usize,
}

impl<'a> NeighbourGrid<'a> {
    /// Words of storage a grid needs for `dims` and `capacity` points.
    pub fn words(dims: &GridDims, capacity: usize) -> usize {
        dims.cells() + 1 + capacity
    }

    /// A grid over `storage`, which must hold [`NeighbourGrid::words`] words.
    pub fn new(dims: GridDims, storage: &'a mut [u32]) -> Self {
        let (start, items) = storage.split_at_mut(dims.cells() + 1);
        NeighbourGrid {
            dims,
            start,
            items,
            len: 0,
        }
    }

    /// The grid's layout.
    pub fn dims(&self) -> &GridDims {
        &self.dims
    }

    /// Sorts `positions` into cells. Points beyond the grid's capacity are refused.
    ///
    /// # Errors
    /// [`Error::Capacity`] if there are more positions than the grid was made for.
    pub fn build(&mut self, positions: &[[f64; 3]]) -> Result<(), Error> {
        if positions.len() > self.items.len() {
            return Err(Error::Capacity);
        }
        self.start.fill(0);
        for p in positions {
            self.start[self.dims.cell_of(p) + 1] += 1;
        }
        for c in 0..self.dims.cells() {
            self.start[c + 1] += self.start[c];
        }
        for (i, p) in positions.iter().enumerate() {
            let c = self.dims.cell_of(p);
            self.items[self.start[c] as usize] = i as u32;
            self.start[c] += 1;
        }
        // Each start[c] now holds the end of cell c, which is the start of cell c + 1.
        self.start.copy_within(0..self.dims.cells(), 1);
        self.start[0] = 0;
        self.len = positions.len();
        Ok(())
    }

    /// Indices of the points in cell `cell`, in increasing order.
    #[inline]
    pub fn cell(&self, cell: usize) -> &[u32] {
        &self.items[self.start[cell] as usize..self.start[cell + 1] as usize]
    }

    /// Calls `f(j, r²)` for every point `j ≠ i` within `reach` of point `i` (minimum image), in a
    /// fixed order. `positions` must be the slice the grid was last built from.
    pub fn for_each_within(
        &self,
        positions: &[[f64; 3]],
        i: usize,
        reach: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        let p = positions[i];
        let reach2 = reach * reach;
        self.dims.for_each_neighbour(&p, |n| {
            for &j in self.cell(n.cell) {
                let j = j as usize;
                if j == i {
                    continue;
                }
                let q = positions[j];
                let dx = q[0] + n.shift_x - p[0];
                let dy = q[1] - p[1];
                let dz = q[2] + n.shift_z - p[2];
                let r2 = dx * dx + dy * dy + dz * dz;
                if r2 <= reach2 {
                    f(j, r2);
                }
            }
            false
        });
    }

    /// Number of points the grid was last built from.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the grid holds no points.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> World {
        World {
            lx: 5.0,
            lz: 4.0,
            diameter: 1.0,
        }
    }

    #[test]
    fn small_boxes_are_refused() {
        let w = World {
            lx: 2.9,
            lz: 12.0,
            diameter: 1.0,
        };
        assert_eq!(GridDims::new(&w, 1.0, 10.0), Err(Error::BoxTooSmall));
    }

    #[test]
    fn neighbour_search_matches_brute_force() {
        let w = world();
        let dims = GridDims::new(&w, 1.1, 3.0).unwrap();
        let mut rng = crate::rng::Rng::new(3, 0);
        let mut pos = [[0.0; 3]; 60];
        for p in pos.iter_mut() {
            *p = [
                rng.uniform() * w.lx,
                0.5 + rng.uniform() * 5.0,
                rng.uniform() * w.lz,
            ];
        }
        let mut words = [0u32; 256];
        let mut grid = NeighbourGrid::new(dims, &mut words);
        grid.build(&pos).unwrap();
        for i in 0..pos.len() {
            let mut found = 0;
            grid.for_each_within(&pos, i, 1.1, |_, _| found += 1);
            let brute = (0..pos.len())
                .filter(|&j| j != i && w.distance2(&pos[i], &pos[j]) <= 1.21)
                .count();
            assert_eq!(found, brute, "point {i}");
        }
    }
}
