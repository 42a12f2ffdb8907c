//! One time step: velocity Verlet with contact detection and the contact laws.
//!
//! A step from t_n to t_{n+1}:
//! 1. half kick and drift into scratch: `v½ = v + ½ a Δt`, `x' = x + v½ Δt` (x and z wrapped);
//! 2. make sure the neighbour lists cover x' (rebuilt from the cell list when some sphere has
//!    moved half a skin since they were built, or every step with a zero skin), and that no
//!    sphere would need more contact slots than the capacity: otherwise the step is refused and
//!    nothing of the state has changed yet (only scratch was written);
//! 3. commit x', then evaluate the forces in the fixed order (particle i, its contacts by
//!    ascending partner index, then its floor contact): each list entry that overlaps is a
//!    contact, its history found in i's old slots (also by ascending partner) or fresh, and
//!    written to the new slots; the slip of a step is `Δs = v_rel(t_{n+½}) Δt`, exactly the
//!    relative displacement of the contact points;
//! 4. second half kick `v = v½ + ½ a' Δt`, and the same for ω.
//!
//! The lists hold, for each particle, its partners of higher index within d + skin, sorted; a
//! pair touching now was within d + skin when they were built, so every contact is found. The
//! contacts and their order (ascending partner) do not depend on when the lists were built, so
//! neither does any result.
//!
//! Each pair's history is stored once, in the slots of its lower index, by ascending partner.
//! Every touching decision is one predicate ([`overlap`] > 0; [`forces`] gives the same answer
//! taking the root only within 2×10⁻⁹ d² of d², where the answer needs it), so the capacity
//! check and the force pass agree to the bit.
//!
//! The force pass gathers the contacts into batches and evaluates the law on several at once
//! ([`super::contact::Lanes`]), then adds them to the sums in the fixed order above. The floor
//! contacts are gathered in a second pass, after every pair: nothing adds to i's sums after
//! i's own pair contacts, so its floor contact is still the last term of its sums.

use super::contact::{distances, History, Lanes, Springs, BATCH};
use super::simd;
use crate::grid::NeighbourGrid;
use crate::{Error, World};

/// Particle arrays: the state (x, v, ω, F, torque at t_n) and scratch for the step.
#[derive(Debug)]
pub(crate) struct Bodies<'a> {
    pub pos: &'a mut [[f64; 3]],
    pub vel: &'a mut [[f64; 3]],
    pub omega: &'a mut [[f64; 3]],
    pub force: &'a mut [[f64; 3]],
    pub torque: &'a mut [[f64; 3]],
    /// Scratch: the drifted positions, or positions being imported.
    pub next: &'a mut [[f64; 3]],
    /// Scratch: the velocities the force pass reads, v then ω (half-step ones in a step):
    /// interleaved, so a partner's are one cache line, not two.
    pub half: &'a mut [[f64; 6]],
    /// Scratch: the force pass's sums, force then torque (interleaved likewise), copied to
    /// `force` and `torque` after it.
    pub sums: &'a mut [[f64; 6]],
}

/// Contact history, packed: particle i's contacts are the slots `start[i] .. start[i] + count[i]`
/// (by ascending partner; the particles' ranges follow each other in index order, so a step
/// reads and writes them as one stream), at most `capacity` per particle. The step in progress
/// writes a second set, swapped in at its end.
#[derive(Debug)]
pub(crate) struct Contacts<'a> {
    pub capacity: usize,
    /// Contacts in use per particle.
    pub count: &'a mut [u32],
    /// First slot of each particle's contacts.
    pub start: &'a mut [u32],
    pub partner: &'a mut [u32],
    pub history: &'a mut [[f64; 7]],
    /// 1 while particle i touches the floor (its floor history is valid).
    pub floor_on: &'a mut [u32],
    pub floor: &'a mut [[f64; 7]],
    /// Scratch: the starts, partners and histories being written by the force pass.
    pub next_start: &'a mut [u32],
    pub next_partner: &'a mut [u32],
    pub next_history: &'a mut [[f64; 7]],
}

impl Contacts<'_> {
    /// The slots of particle i's pair contacts.
    #[inline]
    pub fn slots(&self, i: usize) -> core::ops::Range<usize> {
        let s = self.start[i] as usize;
        s..s + self.count[i] as usize
    }
}

/// The constants of the contact laws for one step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Law {
    pub world: World,
    pub k1: f64,
    pub k2: f64,
    pub plastic: f64,
    pub kt0: f64,
    pub mu: f64,
    pub mu_floor: f64,
    pub eta_pair: f64,
    pub eta_floor: f64,
}

/// Mass properties and gravity.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Inertia {
    pub mass: f64,
    pub inertia: f64,
    pub gravity: f64,
}

/// The floor plane at one instant: height (m) and vertical velocity (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Floor {
    /// Height y_f of the floor plane, in m.
    pub height: f64,
    /// Vertical velocity ẏ_f, in m/s.
    pub velocity: f64,
}

/// Minimum-image vector from `a` to `b` (both inside the box).
#[inline]
pub(crate) fn separation(w: &World, a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        min_image(b[0] - a[0], w.lx),
        b[1] - a[1],
        min_image(b[2] - a[2], w.lz),
    ]
}

/// [`World::min_image`] (the same values) written as selects: whether a pair straddles the
/// periodic boundary is unpredictable, and a mispredicted branch costs more than both sides.
#[inline(always)]
fn min_image(dx: f64, l: f64) -> f64 {
    let h = 0.5 * l;
    let up = if dx > h { dx - l } else { dx };
    if dx < -h {
        dx + l
    } else {
        up
    }
}

/// Squared-distance bracket of the touching test, slightly above d²: the root is taken only
/// inside it (the padding makes the cut-off exact).
#[inline]
fn touch2(w: &World) -> f64 {
    w.diameter * w.diameter * (1.0 + 1e-9)
}

/// Overlap `d − |r_j − r_i|` if the spheres may touch, else −1 (the sqrt is skipped far away).
/// The same test as the force pass: a pair is a contact iff this is > 0.
#[inline]
pub(crate) fn overlap(w: &World, a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let s = separation(w, a, b);
    let r2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
    if r2 < touch2(w) {
        w.diameter - simd::sqrt1(r2)
    } else {
        -1.0
    }
}

/// The 13 cells "after" a cell (the other 13 of its 26 neighbours are the mirror images): every
/// pair of neighbouring cells is visited once, from the first of the two.
const FORWARD: [(i32, i32, i32); 13] = [
    (1, 0, 0),
    (-1, 0, 1),
    (0, 0, 1),
    (1, 0, 1),
    (-1, 1, -1),
    (0, 1, -1),
    (1, 1, -1),
    (-1, 1, 0),
    (0, 1, 0),
    (1, 1, 0),
    (-1, 1, 1),
    (0, 1, 1),
    (1, 1, 1),
];

/// Periodic neighbour `i + d` on a side of `n` cells and length `l`, with the shift that makes
/// plain differences minimum-image.
#[inline]
fn wrap_cell(i: u32, d: i32, n: u32, l: f64) -> (u32, f64) {
    let j = i as i64 + d as i64;
    if j < 0 {
        (n - 1, -l)
    } else if j >= n as i64 {
        (0, l)
    } else {
        (j as u32, 0.0)
    }
}

/// Calls `f(a, b, shift_x, shift_z)` once for every pair of points in the same or neighbouring
/// cells (a half-shell sweep in cell order); the shifts move b to the image next to a.
fn half_shell(
    w: &World,
    grid: &NeighbourGrid<'_>,
    mut f: impl FnMut(u32, u32, f64, f64) -> Result<(), Error>,
) -> Result<(), Error> {
    let dims = grid.dims();
    for iy in 0..dims.ny {
        for iz in 0..dims.nz {
            for ix in 0..dims.nx {
                let own = grid.cell(dims.index(ix, iy, iz));
                if own.is_empty() {
                    continue;
                }
                for (k, &a) in own.iter().enumerate() {
                    for &b in &own[k + 1..] {
                        f(a, b, 0.0, 0.0)?;
                    }
                }
                for &(ox, oy, oz) in &FORWARD {
                    let jy = iy + oy as u32;
                    if jy >= dims.ny {
                        continue;
                    }
                    let (jx, sx) = wrap_cell(ix, ox, dims.nx, w.lx);
                    let (jz, sz) = wrap_cell(iz, oz, dims.nz, w.lz);
                    let other = grid.cell(dims.index(jx, jy, jz));
                    for &a in own {
                        for &b in other {
                            f(a, b, sx, sz)?;
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// Verlet neighbour lists: for each particle, its partners of higher index within d + skin of
/// it when the lists were built. Scratch: results never depend on when they were built.
#[derive(Debug)]
pub(crate) struct Neighbours<'a> {
    /// Skin in m (> 0 when lists are used).
    pub skin: f64,
    pub capacity: usize,
    pub count: &'a mut [u32],
    pub list: &'a mut [u32],
    /// Positions at the last build.
    pub reference: &'a mut [[f64; 3]],
    /// Longest list at the last build.
    pub longest: usize,
    /// Whether the lists match the current bed (false after an import or a refused build).
    pub valid: bool,
}

impl Neighbours<'_> {
    /// Whether some point of `pos` has moved skin/2 or more since the lists were built (a pair
    /// may then have closed in by a full skin). A small margin keeps rounding on the safe side.
    fn stale(&self, w: &World, pos: &[[f64; 3]]) -> bool {
        if !self.valid || self.skin <= 0.0 {
            return true;
        }
        let limit = 0.25 * self.skin * self.skin * (1.0 - 1e-6);
        pos.iter().zip(self.reference.iter()).any(|(p, q)| {
            let s = separation(w, q, p);
            s[0] * s[0] + s[1] * s[1] + s[2] * s[2] >= limit
        })
    }

    /// Rebuilds the lists from `pos` (the grid built from them, cells ≥ d + skin).
    ///
    /// # Errors
    /// [`Error::Capacity`] if a particle has more partners within d + skin than the capacity (the
    /// lists are then marked invalid).
    fn build(
        &mut self,
        w: &World,
        pos: &[[f64; 3]],
        grid: &NeighbourGrid<'_>,
    ) -> Result<(), Error> {
        self.valid = false;
        self.count.fill(0);
        let reach = w.diameter + self.skin;
        let cut = reach * reach * (1.0 + 1e-9);
        let cap = self.capacity;
        let (count, list) = (&mut *self.count, &mut *self.list);
        half_shell(w, grid, |a, b, sx, sz| {
            let (p, q) = (&pos[a as usize], &pos[b as usize]);
            let (dx, dy, dz) = (q[0] + sx - p[0], q[1] - p[1], q[2] + sz - p[2]);
            if dx * dx + dy * dy + dz * dz >= cut {
                return Ok(());
            }
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            let k = count[lo as usize] as usize;
            if k == cap {
                return Err(Error::Capacity);
            }
            list[lo as usize * cap + k] = hi;
            count[lo as usize] = k as u32 + 1;
            Ok(())
        })?;
        // Ascending partners: the force pass merges them with the (sorted) contact slots.
        let mut longest = 0;
        for (i, &k) in count.iter().enumerate() {
            list[i * cap..i * cap + k as usize].sort_unstable();
            longest = longest.max(k as usize);
        }
        self.longest = longest;
        self.reference.copy_from_slice(pos);
        self.valid = true;
        Ok(())
    }

    /// Partners of higher index than `i` within d + skin at the last build, ascending.
    #[inline]
    fn of(&self, i: usize) -> &[u32] {
        &self.list[i * self.capacity..i * self.capacity + self.count[i] as usize]
    }

    /// Brings the lists up to date with `pos` (rebuilt when stale, or always with a zero skin),
    /// then checks that no particle has more contacts at `pos` than `slots`. Writes only
    /// scratch (the lists and the grid).
    ///
    /// # Errors
    /// [`Error::Capacity`] if a list or a particle's contacts would overflow.
    fn cover(
        &mut self,
        w: &World,
        pos: &[[f64; 3]],
        grid: &mut NeighbourGrid<'_>,
        slots: usize,
    ) -> Result<(), Error> {
        if self.stale(w, pos) {
            grid.build(pos)?;
            self.build(w, pos, grid)?;
        }
        // A list no longer than the slots cannot overflow them: count only the long ones.
        if self.longest > slots {
            for (i, p) in pos.iter().enumerate() {
                let list = self.of(i);
                if list.len() > slots
                    && list
                        .iter()
                        .filter(|&&j| overlap(w, p, &pos[j as usize]) > 0.0)
                        .count()
                        > slots
                {
                    return Err(Error::Capacity);
                }
            }
        }
        Ok(())
    }
}

#[inline]
fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The history a contact starts from, in storage form.
const FRESH: [f64; 7] = History::FRESH.store();

/// Contacts gathered by the force pass, evaluated together when the next particle's might not
/// fit (or at the end): the law's lanes and, per lane, particle i and partner j (the floor
/// contacts, gathered after all pairs, use only i).
struct Batch {
    lanes: Lanes,
    i: [u32; BATCH],
    j: [u32; BATCH],
    /// The new slot of the first pair lane; the next pair lanes take the slots after it (the
    /// pairs are gathered in slot order).
    slot: usize,
    /// A pair's separation r_j − r_i (minimum image) and its square.
    s: [[f64; BATCH]; 3],
    r2: [f64; BATCH],
    /// √r2 and 1/√r2, taken for the whole batch at once (packed roots and divisions).
    dist: [f64; BATCH],
    inv: [f64; BATCH],
    /// A pair's old history slot, `u32::MAX` for a new contact.
    src: [u32; BATCH],
    len: usize,
}

/// What the force pass reads besides a batch: the half-step velocities, the old histories and
/// the constants of the pair contacts.
struct Scene<'a> {
    diameter: f64,
    half: &'a [[f64; 6]],
    history: &'a [[f64; 7]],
    springs: Springs,
    r: f64,
    slip_dt: f64,
}

impl Batch {
    /// Evaluates the gathered pair contacts and scatters them in gathering order: i's sums gain
    /// f and the torque, the partner's lose f and gain the torque, the history and partner go
    /// to the contact's new slot.
    #[inline(never)]
    fn flush(
        &mut self,
        scene: &Scene<'_>,
        sums: &mut [[f64; 6]],
        next_partner: &mut [u32],
        next_history: &mut [[f64; 7]],
    ) {
        let len = self.len.min(BATCH);
        let r = scene.r;
        distances(&self.r2, &mut self.dist, &mut self.inv, len);
        // The histories, normals and slips (η and μ were set for every lane before the pairs).
        self.lanes.kinematics(
            len,
            (scene.diameter, r, scene.slip_dt),
            scene.half,
            scene.history,
            &self.s,
            (&self.dist, &self.inv),
            (&self.i, &self.j, &self.src),
        );
        let b = &mut self.lanes;
        b.evaluate(&scene.springs, len);
        // The new slots, in gathering order (zipped: no bounds check per lane; they are long
        // enough, at most i·capacity being taken before particle i).
        debug_assert!(self.slot + len <= next_history.len().min(next_partner.len()));
        let slots = next_history[self.slot..]
            .iter_mut()
            .zip(next_partner[self.slot..].iter_mut());
        for (l, (history, partner)) in (0..len).zip(slots) {
            let (f, tq) = load(b, l, r);
            let si = &mut sums[self.i[l] as usize];
            for a in 0..3 {
                si[a] += f[a];
                si[3 + a] += tq[a];
            }
            let sj = &mut sums[self.j[l] as usize];
            for a in 0..3 {
                sj[a] -= f[a];
                sj[3 + a] += tq[a];
            }
            *history = b.history(l);
            *partner = self.j[l];
        }
        self.slot += len;
        self.len = 0;
    }

    /// Evaluates the gathered floor contacts (set when gathered) and scatters them in gathering
    /// order: i's sums gain f and the torque, the history goes to i's floor history.
    #[inline(never)]
    fn flush_floor(&mut self, scene: &Scene<'_>, sums: &mut [[f64; 6]], floor: &mut [[f64; 7]]) {
        let len = self.len.min(BATCH);
        let b = &mut self.lanes;
        b.evaluate(&scene.springs, len);
        for l in 0..len {
            let (f, tq) = load(b, l, scene.r);
            let i = self.i[l] as usize;
            let si = &mut sums[i];
            for a in 0..3 {
                si[a] += f[a];
                si[3 + a] += tq[a];
            }
            floor[i] = b.history(l);
        }
        self.len = 0;
    }
}

/// What lane `l`'s contact does to i: the force `T − N n` and the torque `R n × T`.
#[inline(always)]
fn load(b: &Lanes, l: usize, r: f64) -> ([f64; 3], [f64; 3]) {
    let t = b.force(l);
    let normal = b.normal[l];
    let n = [b.n[0][l], b.n[1][l], b.n[2][l]];
    let f = [
        t[0] - normal * n[0],
        t[1] - normal * n[1],
        t[2] - normal * n[2],
    ];
    let rn = [r * n[0], r * n[1], r * n[2]];
    (f, cross(&rn, &t))
}

/// Forces and torques at `pos` from the contacts among the listed pairs (lists covering `pos`,
/// slots checked by [`Neighbours::cover`]), with the slip `v_rel · slip_dt` from the velocities
/// in `half`, summed into `sums` (which the caller has zeroed); writes the new contact slots and
/// swaps them in. Cannot fail.
///
/// The pair contacts are found in the fixed order (particle i, its partners ascending) and
/// gathered without a branch (every list entry is written to the next lane, which only a
/// touching one keeps), evaluated together ([`Lanes::evaluate`]), then added to the sums in that
/// same order; the floor contacts follow in a pass of their own (particle by particle, each the
/// last term of its particle's sums). So each sum receives the same terms in the same order as
/// one contact after the other (i's pairs, then i's floor contact) would give it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn forces(
    law: &Law,
    pos: &[[f64; 3]],
    half: &[[f64; 6]],
    sums: &mut [[f64; 6]],
    c: &mut Contacts<'_>,
    nb: &Neighbours<'_>,
    floor: Floor,
    slip_dt: f64,
) {
    let w = &law.world;
    let r = w.radius();
    let cut = touch2(w);
    let d2 = w.diameter * w.diameter;
    let (sure, band) = (d2 * (1.0 - 1e-9), d2 * 2e-9);
    // The most pair contacts a particle can have (checked by `cover`).
    let per_particle = c.capacity.min(BATCH);
    // The last slot (the slot arrays are never empty).
    let last = c.partner.len() - 1;
    let partners = &*c.partner;
    let springs = Springs {
        k1: law.k1,
        k2: law.k2,
        plastic: law.plastic,
        kt0: law.kt0,
    };
    let scene = Scene {
        diameter: w.diameter,
        half,
        history: c.history,
        springs,
        r,
        slip_dt,
    };
    let mut batch = Batch {
        lanes: Lanes::ZERO,
        i: [0; BATCH],
        j: [0; BATCH],
        slot: 0,
        s: [[0.0; BATCH]; 3],
        r2: [0.0; BATCH],
        dist: [0.0; BATCH],
        inv: [0.0; BATCH],
        src: [0; BATCH],
        len: 0,
    };
    // Every lane holds the pairs' η and μ (the pair flush does not write them; only the floor
    // pass, after all pairs, writes others).
    batch.lanes.eta = [law.eta_pair; BATCH];
    batch.lanes.mu = [law.mu; BATCH];
    let mut at = 0usize;
    for i in 0..pos.len() {
        if batch.len + per_particle > BATCH {
            batch.flush(&scene, sums, c.next_partner, c.next_history);
        }
        let pi = pos[i];
        // i's slots, sliced once (one bounds check per particle, not per contact).
        let old = c.count[i] as usize;
        let base = c.start[i] as usize;
        // The new slots follow the previous particle's: at ≤ i·capacity, so they fit.
        c.next_start[i] = at as u32;
        let (mut from, mut k) = (0usize, 0usize);
        let mut len = batch.len;
        for &j in nb.of(i) {
            let s = separation(w, &pi, &pos[j as usize]);
            let r2 = dot(&s, &s);
            // Touching iff r² < d²(1 + 10⁻⁹) and d − √r² > 0. Below d²(1 − 10⁻⁹) the second
            // holds for sure, so the root is taken here only in a thin band around d² (rare, so
            // a predictable branch), and for the kept pairs in the batch's second pass.
            // The band (one comparison: a compound one would be two branches) is wider than
            // [d²(1 − 10⁻⁹), d²(1 + 10⁻⁹)), and the test inside it the exact one.
            let mut touching = r2 < sure;
            if (r2 - d2).abs() < band {
                touching = (r2 < cut) & (w.diameter - simd::sqrt1(r2) > 0.0);
            }
            // Both the list and the old slots ascend by partner: merge (an old partner is
            // normally on the list, so the skip loop hardly ever runs).
            // The read is clamped into the array and `u32::MAX` or-ed in once i's old slots are
            // used up, by a mask from the sign of `from − old`: as a select or a compound
            // condition, LLVM makes it a branch, and whether old slots are left is not
            // predictable.
            let partner_at = |from: usize| {
                let left = ((from as i64).wrapping_sub(old as i64) >> 63) as u32;
                partners[(base + from).min(last)] | !left
            };
            let mut cur = partner_at(from);
            while cur < j {
                from += 1;
                cur = partner_at(from);
            }
            let found = cur == j;
            batch.src[len] = if found {
                (base + from) as u32
            } else {
                u32::MAX
            };
            from += usize::from(found);
            for (a, &x) in s.iter().enumerate() {
                batch.s[a][len] = x;
            }
            batch.r2[len] = r2;
            batch.i[len] = i as u32;
            batch.j[len] = j;
            len += usize::from(touching);
            k += usize::from(touching);
        }
        batch.len = len;
        c.count[i] = k as u32;
        at += k;
    }
    batch.flush(&scene, sums, c.next_partner, c.next_history);

    // The floor: a sphere of infinite mass and radius below i, n = −ŷ; the slip and the normal
    // velocity as v_rel = ẏ_f ŷ − v_i − R ω_i × n gives them. In a pass of its own: nothing
    // adds to i's sums after i's own contacts, so its floor contact is still the last term.
    for (i, (pi, hi)) in pos.iter().zip(half.iter()).enumerate() {
        let alpha = r - (pi[1] - floor.height);
        if alpha <= 0.0 {
            c.floor_on[i] = 0;
            continue;
        }
        if batch.len == BATCH {
            batch.flush_floor(&scene, sums, c.floor);
        }
        let (vi, oi) = ([hi[0], hi[1], hi[2]], [hi[3], hi[4], hi[5]]);
        let h = if c.floor_on[i] == 1 {
            c.floor[i]
        } else {
            FRESH
        };
        let n = [0.0, -1.0, 0.0];
        let spin = cross(&oi, &n);
        let rel = [
            -vi[0] - r * spin[0],
            floor.velocity - vi[1] - r * spin[1],
            -vi[2] - r * spin[2],
        ];
        let ds = [rel[0] * slip_dt, 0.0, rel[2] * slip_dt];
        let len = batch.len;
        batch.lanes.set(
            len,
            alpha,
            vi[1] - floor.velocity,
            law.eta_floor,
            law.mu_floor,
            &n,
            &ds,
            &h,
        );
        batch.i[len] = i as u32;
        batch.len = len + 1;
        c.floor_on[i] = 1;
    }
    batch.flush_floor(&scene, sums, c.floor);
    core::mem::swap(&mut c.start, &mut c.next_start);
    core::mem::swap(&mut c.partner, &mut c.next_partner);
    core::mem::swap(&mut c.history, &mut c.next_history);
}

/// One velocity-Verlet step to the floor state `floor` at t_{n+1}.
///
/// # Errors
/// [`Error::Capacity`] if the contacts at t_{n+1} would overflow a particle's slots; the state is
/// then exactly as before the call (only scratch was written).
#[allow(clippy::too_many_arguments)]
pub(crate) fn step(
    b: &mut Bodies<'_>,
    c: &mut Contacts<'_>,
    nb: &mut Neighbours<'_>,
    grid: &mut NeighbourGrid<'_>,
    law: &Law,
    m: &Inertia,
    floor: Floor,
    dt: f64,
) -> Result<(), Error> {
    let h = 0.5 * dt;
    let (hm, hi) = (h / m.mass, h / m.inertia);
    let hg = h * m.gravity;
    let w = &law.world;
    // Zipped, so that no array is bounds-checked per particle.
    let kick = b
        .pos
        .iter()
        .zip(b.vel.iter().zip(b.force.iter()))
        .zip(b.omega.iter().zip(b.torque.iter()))
        .zip(
            b.next
                .iter_mut()
                .zip(b.half.iter_mut().zip(b.sums.iter_mut())),
        );
    for (((p, (v, f)), (o, t)), (next, (half, sums))) in kick {
        let vh = [v[0] + f[0] * hm, v[1] + f[1] * hm - hg, v[2] + f[2] * hm];
        let wh = [o[0] + t[0] * hi, o[1] + t[1] * hi, o[2] + t[2] * hi];
        *next = [
            World::wrap(p[0] + vh[0] * dt, w.lx),
            p[1] + vh[1] * dt,
            World::wrap(p[2] + vh[2] * dt, w.lz),
        ];
        *half = [vh[0], vh[1], vh[2], wh[0], wh[1], wh[2]];
        // The force pass's sums start from zero (scratch: harmless if the step is refused).
        *sums = [0.0; 6];
    }
    nb.cover(w, b.next, grid, c.capacity)?;
    core::mem::swap(&mut b.pos, &mut b.next);
    forces(law, b.pos, b.half, b.sums, c, nb, floor, dt);
    let kick = b
        .half
        .iter()
        .zip(b.sums.iter())
        .zip(b.vel.iter_mut().zip(b.omega.iter_mut()))
        .zip(b.force.iter_mut().zip(b.torque.iter_mut()));
    for (((u, s), (vel, omega)), (force, torque)) in kick {
        let (f, t) = ([s[0], s[1], s[2]], [s[3], s[4], s[5]]);
        *vel = [u[0] + f[0] * hm, u[1] + f[1] * hm - hg, u[2] + f[2] * hm];
        *omega = [u[3] + t[0] * hi, u[4] + t[1] * hi, u[5] + t[2] * hi];
        *force = f;
        *torque = t;
    }
    Ok(())
}

/// Velocities and angular velocities to import.
pub(crate) type Velocities<'v> = (&'v [[f64; 3]], &'v [[f64; 3]]);

/// Imports the positions in `b.next` and the velocities (v, ω), zero if `None` (validated by the
/// caller):
/// all contact history is dropped, contacts are created fresh (α_max = α, T = 0) and the forces
/// evaluated without slip.
///
/// # Errors
/// [`Error::Capacity`] if the contacts would overflow; nothing changes then.
pub(crate) fn import(
    b: &mut Bodies<'_>,
    c: &mut Contacts<'_>,
    nb: &mut Neighbours<'_>,
    grid: &mut NeighbourGrid<'_>,
    law: &Law,
    floor: Floor,
    velocities: Option<Velocities<'_>>,
) -> Result<(), Error> {
    nb.valid = false;
    nb.cover(&law.world, b.next, grid, c.capacity)?;
    c.count.fill(0);
    core::mem::swap(&mut b.pos, &mut b.next);
    if let Some((vel, omega)) = velocities {
        b.vel.copy_from_slice(vel);
        b.omega.copy_from_slice(omega);
    } else {
        b.vel.fill([0.0; 3]);
        b.omega.fill([0.0; 3]);
    }
    c.floor_on.fill(0);
    for ((u, v), o) in b.half.iter_mut().zip(b.vel.iter()).zip(b.omega.iter()) {
        *u = [v[0], v[1], v[2], o[0], o[1], o[2]];
    }
    b.sums.fill([0.0; 6]);
    forces(law, b.pos, b.half, b.sums, c, nb, floor, 0.0);
    for ((s, f), t) in b
        .sums
        .iter()
        .zip(b.force.iter_mut())
        .zip(b.torque.iter_mut())
    {
        *f = [s[0], s[1], s[2]];
        *t = [s[3], s[4], s[5]];
    }
    Ok(())
}
