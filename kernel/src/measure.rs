//! Measures of a bed, the same code for every engine (docs/model.md §3).
//!
//! Lengths are in the world's unit; heights are reported in that unit too, except the density
//! profile, whose bins are in units of d.

use crate::grid::NeighbourGrid;
use crate::{Error, World};

/// Parameters of the measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasureConfig {
    /// The bulk slab is `[margin, H_s − margin]`, in units of d. Default 2.
    pub slab_margin: f64,
    /// Two spheres are in contact when `|r_i − r_j| ≤ d (1 + ε)`. Default ε = 0.02.
    pub contact_tolerance: f64,
}

impl Default for MeasureConfig {
    fn default() -> Self {
        MeasureConfig {
            slab_margin: 2.0,
            contact_tolerance: 0.02,
        }
    }
}

/// Measures of a bed at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Bed {
    /// Number of particles measured.
    pub particles: u32,
    /// Bed surface height H_s: mean over d × d floor columns of the highest `y + R`.
    pub surface_height: f64,
    /// Bulk solids fraction v: sphere volume inside the slab over the slab volume (0 if the bed is
    /// too shallow to have a slab).
    pub bulk_fraction: f64,
    /// Global solids fraction `N (π d³/6) / (Lx Lz H_s)`.
    pub global_fraction: f64,
    /// Bottom of the bulk slab.
    pub slab_bottom: f64,
    /// Top of the bulk slab.
    pub slab_top: f64,
    /// Mean coordination number ⟨Nc⟩ over the particles with centers in the slab.
    pub coordination: f64,
    /// Number of particles with centers in the slab.
    pub slab_particles: u32,
    /// Number of spheres touching the floor (gap ≤ ε d).
    pub floor_contacts: u32,
    /// Mean center height ȳ.
    pub mean_height: f64,
}

/// Number of floor columns along each side: d × d columns, at least one.
pub fn columns(world: &World) -> (usize, usize) {
    let n = |l: f64| (libm::floor(l / world.diameter) as usize).max(1);
    (n(world.lx), n(world.lz))
}

/// Bed surface height H_s, using `scratch` (at least `columns` long) for the column maxima.
pub fn surface_height(world: &World, positions: &[[f64; 3]], scratch: &mut [f64]) -> f64 {
    let (cx, cz) = columns(world);
    let tops = &mut scratch[..cx * cz];
    tops.fill(0.0);
    let (wx, wz) = (world.lx / cx as f64, world.lz / cz as f64);
    let r = world.radius();
    for p in positions {
        let ix = ((p[0] / wx) as usize).min(cx - 1);
        let iz = ((p[2] / wz) as usize).min(cz - 1);
        let top = &mut tops[iz * cx + ix];
        *top = top.max(p[1] + r);
    }
    tops.iter().sum::<f64>() / tops.len() as f64
}

/// Volume of a sphere of radius `r` centered at height `yc` that lies below height `h`.
#[inline]
pub fn volume_below(yc: f64, r: f64, h: f64) -> f64 {
    let q = (h - (yc - r)).clamp(0.0, 2.0 * r);
    core::f64::consts::PI * q * q * (3.0 * r - q) / 3.0
}

/// Solids fraction of the slab `[lo, hi]`: exact sphere–slab intersection volume over slab volume.
pub fn slab_fraction(world: &World, positions: &[[f64; 3]], lo: f64, hi: f64) -> f64 {
    if hi <= lo {
        return 0.0;
    }
    let r = world.radius();
    let inside: f64 = positions
        .iter()
        .filter(|p| p[1] + r > lo && p[1] - r < hi)
        .map(|p| volume_below(p[1], r, hi) - volume_below(p[1], r, lo))
        .sum();
    inside / (world.area() * (hi - lo))
}

/// Mean center height.
pub fn mean_height(positions: &[[f64; 3]]) -> f64 {
    if positions.is_empty() {
        return 0.0;
    }
    positions.iter().map(|p| p[1]).sum::<f64>() / positions.len() as f64
}

/// All bulk measures of a bed. `grid` is rebuilt from `positions`; its cells must be at least
/// `d (1 + ε)` wide; `scratch` must hold [`columns`] values.
///
/// # Errors
/// [`Error::Capacity`] if `grid` was made for fewer points than `positions`.
pub fn bed(
    world: &World,
    config: &MeasureConfig,
    positions: &[[f64; 3]],
    grid: &mut NeighbourGrid<'_>,
    scratch: &mut [f64],
) -> Result<Bed, Error> {
    let d = world.diameter;
    let hs = surface_height(world, positions, scratch);
    let (lo, hi) = (config.slab_margin * d, hs - config.slab_margin * d);
    let reach = d * (1.0 + config.contact_tolerance);
    grid.build(positions)?;
    let mut contacts = 0u64;
    let mut slab = 0u32;
    let mut floor = 0u32;
    for (i, p) in positions.iter().enumerate() {
        if p[1] - world.radius() <= config.contact_tolerance * d {
            floor += 1;
        }
        if p[1] >= lo && p[1] <= hi {
            slab += 1;
            grid.for_each_within(positions, i, reach, |_, _| contacts += 1);
        }
    }
    let n = positions.len();
    Ok(Bed {
        particles: n as u32,
        surface_height: hs,
        bulk_fraction: slab_fraction(world, positions, lo, hi),
        global_fraction: if hs > 0.0 {
            n as f64 * world.sphere_volume() / (world.area() * hs)
        } else {
            0.0
        },
        slab_bottom: lo,
        slab_top: hi.max(lo),
        coordination: if slab > 0 {
            contacts as f64 / f64::from(slab)
        } else {
            0.0
        },
        slab_particles: slab,
        floor_contacts: floor,
        mean_height: mean_height(positions),
    })
}

/// Number of bins a density profile of bin width `bin` (in units of d) needs: bins cover
/// `[0, y_max]` of the center heights.
///
/// # Errors
/// [`Error::InvalidArgument`] if `bin` is not a positive finite number or would need more than
/// 2³² bins.
pub fn profile_len(world: &World, positions: &[[f64; 3]], bin: f64) -> Result<usize, Error> {
    if !(bin.is_finite() && bin > 0.0) {
        return Err(Error::InvalidArgument);
    }
    let top = positions.iter().map(|p| p[1]).fold(0.0, f64::max) / world.diameter;
    let bins = libm::floor(top / bin) + 1.0;
    if bins > u32::MAX as f64 {
        return Err(Error::InvalidArgument);
    }
    Ok(bins as usize)
}

/// Density profile n̄(y/d): the fraction of all centers in each bin `[k w, (k + 1) w)` of width
/// `w = bin` (units of d), written to the start of `out`. Returns the number of bins written; the
/// values sum to 1.
///
/// # Errors
/// [`Error::InvalidArgument`] for a bad `bin`, [`Error::BufferTooSmall`] if `out` is shorter than
/// [`profile_len`] (nothing is written), [`Error::Empty`] with no positions.
pub fn profile(
    world: &World,
    positions: &[[f64; 3]],
    bin: f64,
    out: &mut [f64],
) -> Result<usize, Error> {
    let len = profile_len(world, positions, bin)?;
    if positions.is_empty() {
        return Err(Error::Empty);
    }
    if out.len() < len {
        return Err(Error::BufferTooSmall);
    }
    let out = &mut out[..len];
    out.fill(0.0);
    let share = 1.0 / positions.len() as f64;
    for p in positions {
        let k = ((p[1] / world.diameter / bin) as usize).min(len - 1);
        out[k] += share;
    }
    Ok(len)
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: World = World {
        lx: 4.0,
        lz: 4.0,
        diameter: 1.0,
    };

    #[test]
    fn cap_volume_limits() {
        let full = core::f64::consts::PI / 6.0;
        assert_eq!(volume_below(5.0, 0.5, 4.0), 0.0);
        assert!((volume_below(5.0, 0.5, 6.0) - full).abs() < 1e-15);
        assert!((volume_below(5.0, 0.5, 5.0) - full / 2.0).abs() < 1e-15);
    }

    #[test]
    fn slab_of_a_simple_cubic_lattice() {
        // Simple cubic lattice of spacing 1: solids fraction π/6 in any slab of whole layers.
        let mut pos = [[0.0; 3]; 4 * 4 * 10];
        for (k, p) in pos.iter_mut().enumerate() {
            *p = [
                (k % 4) as f64 + 0.5,
                (k / 16) as f64 + 0.5,
                ((k / 4) % 4) as f64 + 0.5,
            ];
        }
        let v = slab_fraction(&W, &pos, 2.0, 8.0);
        assert!((v - core::f64::consts::PI / 6.0).abs() < 1e-12, "{v}");
        let mut cols = [0.0; 16];
        assert_eq!(surface_height(&W, &pos, &mut cols), 10.0);
    }

    #[test]
    fn profile_sums_to_one() {
        let pos = [[0.5, 0.5, 0.5], [1.5, 0.74, 0.5], [2.5, 3.2, 0.5]];
        let mut out = [0.0; 80];
        let n = profile(&W, &pos, 0.05, &mut out).unwrap();
        assert_eq!(n, 65);
        assert!((out[..n].iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert_eq!(
            profile(&W, &pos, 0.05, &mut out[..10]),
            Err(Error::BufferTooSmall)
        );
    }
}
