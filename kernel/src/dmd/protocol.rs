//! Protocol pieces: host-given floor paths and the random placement that starts a pour.

use super::integrate::overlap;
use crate::grid::GridDims;
use crate::rng::Rng;
use crate::{Error, World};

/// A floor trajectory given by the host, one state per step.
///
/// Step `k` (1-based) of a path moves the bed from `(k − 1) Δt` to `k Δt` after the path began;
/// `floor(k)` returns the floor at the *end* of that step as `(y_f, ẏ_f)`, in m and m/s (ẏ_f
/// enters the normal dashpot and is reported; the position sets the overlaps).
pub trait FloorDrive {
    /// The floor at the end of step `k` of the path.
    ///
    /// # Errors
    /// Any error the drive reports (for a table: [`Error::WrongLength`] past its end); the step is
    /// then refused and the simulation left as before it.
    fn floor(&mut self, step: u64) -> Result<(f64, f64), Error>;
}

impl<F: FnMut(u64) -> (f64, f64)> FloorDrive for F {
    fn floor(&mut self, step: u64) -> Result<(f64, f64), Error> {
        Ok(self(step))
    }
}

/// A floor path as a table: row `k − 1` is the floor `(y_f, ẏ_f)` at the end of step `k`.
#[derive(Clone, Copy, Debug)]
pub struct FloorTable<'t>(pub &'t [[f64; 2]]);

impl FloorDrive for FloorTable<'_> {
    fn floor(&mut self, step: u64) -> Result<(f64, f64), Error> {
        let row = usize::try_from(step)
            .ok()
            .and_then(|k| k.checked_sub(1))
            .and_then(|k| self.0.get(k))
            .ok_or(Error::WrongLength)?;
        Ok((row[0], row[1]))
    }
}

/// Random sequential placement of `out.len()` non-overlapping centers, uniform in
/// `[0, Lx) × [R, top] × [0, Lz)`, with at most `attempts` tries in all. Uses a linked cell list
/// over `dims` (`head`: one word per cell, `link`: one per particle).
///
/// # Errors
/// [`Error::Capacity`] if the attempts run out (`out` is then partly written; the caller keeps
/// it as scratch).
#[allow(clippy::too_many_arguments)]
pub(crate) fn place(
    w: &World,
    dims: &GridDims,
    top: f64,
    rng: &mut Rng,
    attempts: u64,
    out: &mut [[f64; 3]],
    head: &mut [u32],
    link: &mut [u32],
) -> Result<(), Error> {
    const END: u32 = u32::MAX;
    head.fill(END);
    let r = w.radius();
    let mut used = 0u64;
    for i in 0..out.len() {
        loop {
            if used >= attempts {
                return Err(Error::Capacity);
            }
            used += 1;
            let p = [
                World::wrap(rng.uniform() * w.lx, w.lx),
                r + rng.uniform() * (top - r),
                World::wrap(rng.uniform() * w.lz, w.lz),
            ];
            let hit = dims.for_each_neighbour(&p, |nb| {
                let mut j = head[nb.cell];
                while j != END {
                    if overlap(w, &p, &out[j as usize]) > 0.0 {
                        return true;
                    }
                    j = link[j as usize];
                }
                false
            });
            if !hit {
                out[i] = p;
                let c = dims.cell_of(&p);
                link[i] = head[c];
                head[c] = i as u32;
                break;
            }
        }
    }
    Ok(())
}
