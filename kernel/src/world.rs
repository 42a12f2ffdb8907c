//! The box: periodic in x and z, a hard floor at y = 0, open at the top.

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

    /// `x` wrapped into [0, L). Valid for |x| < 2L, which every move here satisfies.
    #[inline]
    pub fn wrap(x: f64, l: f64) -> f64 {
        let w = if x >= l {
            x - l
        } else if x < 0.0 {
            x + l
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
