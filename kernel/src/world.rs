//! The box: periodic in x and z, a hard floor at y = 0, open at the top.

/// The highest center (and, for DMD, floor) a simulation holds, in d: 2²⁰ d ≈ 1.05 × 10⁶ d,
/// above every grid a configuration can ask for (`grid_height` ≤ 10⁶ d). At this height a
/// coordinate still resolves 2⁻³² d ≈ 2 × 10⁻¹⁰ d, far below the smallest MC step (δ_min =
/// 10⁻⁶ d) and any DMD overlap that matters; higher, moves and overlaps would be lost to
/// rounding and sums over the bed could overflow. Centers above it are refused at every entry
/// (`set_positions`, `set_state`, snapshots), and an MC trial above it is rejected as if it hit a
/// ceiling (docs/model.md §0).
pub const HEIGHT_LIMIT: f64 = 1_048_576.0;

/// Box geometry shared by every engine. Lengths are in the engine's unit (d for Monte Carlo,
/// metres for DMD); `diameter` says how long d is in that unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct World {
    /// Periodic side along x.
    pub lx: f64,
    /// Periodic side along z.
    pub lz: f64,
    /// Sphere diameter d.
    pub diameter: f64,
}

impl World {
    /// Sphere radius R = d/2.
    #[inline]
    pub fn radius(&self) -> f64 {
        0.5 * self.diameter
    }

    /// Floor area Lx·Lz.
    #[inline]
    pub fn area(&self) -> f64 {
        self.lx * self.lz
    }

    /// Volume of one sphere, π d³/6.
    #[inline]
    pub fn sphere_volume(&self) -> f64 {
        core::f64::consts::PI * self.diameter * self.diameter * self.diameter / 6.0
    }

    /// `x` wrapped into [0, L), for every finite `x` (and L > 0). A move of less than a box side
    /// (every MC trial, every DMD step within the speed limit) takes the first branches, which
    /// subtract or add L once; anything farther is reduced with `fmod`, which is exact, so the
    /// result is the true remainder rounded once. Never outside [0, L): a remainder that rounds to
    /// L (x = −1e−17) is 0.
    #[inline]
    pub fn wrap(x: f64, l: f64) -> f64 {
        let w = if x >= l {
            if x < l + l {
                x - l
            } else {
                libm::fmod(x, l)
            }
        } else if x < 0.0 {
            if x >= -l {
                x + l
            } else {
                libm::fmod(x, l) + l
            }
        } else {
            x
        };
        // x = −1e−17 wraps to exactly L after rounding; keep the half-open range.
        if w >= l {
            0.0
        } else {
            w
        }
    }

    /// Minimum-image difference for two coordinates that lie in [0, L).
    #[inline]
    pub fn min_image(dx: f64, l: f64) -> f64 {
        if dx > 0.5 * l {
            dx - l
        } else if dx < -0.5 * l {
            dx + l
        } else {
            dx
        }
    }

    /// Squared minimum-image distance between two centers inside the box.
    #[inline]
    pub fn distance2(&self, a: &[f64; 3], b: &[f64; 3]) -> f64 {
        let dx = Self::min_image(b[0] - a[0], self.lx);
        let dy = b[1] - a[1];
        let dz = Self::min_image(b[2] - a[2], self.lz);
        dx * dx + dy * dy + dz * dz
    }

    /// Whether a center lies inside the box: x in [0, Lx), z in [0, Lz), y ≥ R, all finite.
    pub fn contains(&self, p: &[f64; 3]) -> bool {
        (0.0..self.lx).contains(&p[0])
            && (0.0..self.lz).contains(&p[2])
            && p[1] >= self.radius()
            && p[1].is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_keeps_half_open_range() {
        assert_eq!(World::wrap(12.0, 12.0), 0.0);
        assert_eq!(World::wrap(-1e-17, 12.0), 0.0);
        assert_eq!(World::wrap(-0.5, 12.0), 11.5);
        assert_eq!(World::wrap(12.25, 12.0), 0.25);
    }

    #[test]
    fn wrap_is_the_remainder_for_every_finite_input() {
        for l in [3.3, 12.0, 0.0768, 1e5] {
            for x in [
                2.0 * l,
                2.0 * l + 0.25,
                -l,
                -l - 1e-9,
                -2.5 * l,
                7.75 * l,
                1e15,
                -1e15,
                1e300,
                -1e300,
                f64::MAX,
                -f64::MAX,
                f64::MIN_POSITIVE,
                -f64::MIN_POSITIVE,
                -5e-324,
            ] {
                let w = World::wrap(x, l);
                assert!((0.0..l).contains(&w), "wrap({x}, {l}) = {w}");
                // Within rounding of a whole number of sides away from x (exact for moderate x).
                if x.abs() < 1e6 {
                    let k = libm::round((x - w) / l);
                    assert!(
                        (x - w - k * l).abs() <= 1e-9 * l.max(x.abs()),
                        "wrap({x}, {l}) = {w}"
                    );
                }
            }
        }
        // The old range keeps its bits: one subtraction or addition.
        assert_eq!(
            World::wrap(23.5, 12.0).to_bits(),
            (23.5f64 - 12.0).to_bits()
        );
        assert_eq!(
            World::wrap(-11.5, 12.0).to_bits(),
            (-11.5f64 + 12.0).to_bits()
        );
        assert_eq!(World::wrap(24.5, 12.0), 0.5);
        assert_eq!(World::wrap(-12.5, 12.0), 11.5);
    }

    #[test]
    fn minimum_image_distance() {
        let w = World {
            lx: 12.0,
            lz: 10.0,
            diameter: 1.0,
        };
        let d2 = w.distance2(&[0.1, 1.0, 9.9], &[11.9, 1.0, 0.1]);
        assert!((d2 - 0.08).abs() < 1e-12, "{d2}");
    }
}
