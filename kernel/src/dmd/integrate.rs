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
//! ([`super::contact::Lanes`]), stores each contact's load by slot, then a gather adds them to
//! the sums in the fixed order above. A step is three phases of [`super::tasks::PARTS`]
//! particle ranges (kick and drift with the skin test; the contact law; the gather with the
//! second half kick), each part writing only its own outputs: the lower partners' loads reach
//! a particle through the turned-around neighbour lists (built with the lists), so no part
//! writes another's sums. The floor contacts are gathered after the part's pairs and added
//! last.

use super::contact::{distances, History, Lanes, Springs, BATCH};
use super::simd;
use super::tasks::{bound, cuts, cuts_at, phase, used, Executor, Items, Serial};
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
    /// Scratch: each particle's floor contact load, force then torque (interleaved likewise),
    /// written by the contact pass for the particles on the floor, added last by the gather.
    pub sums: &'a mut [[f64; 6]],
    /// Scratch: v, ω, F and torque at t_{n+1} being written by the gather, swapped in once every
    /// part of the step has run.
    pub next_vel: &'a mut [[f64; 3]],
    pub next_omega: &'a mut [[f64; 3]],
    pub next_force: &'a mut [[f64; 3]],
    pub next_torque: &'a mut [[f64; 3]],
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
    /// Scratch: the counts, starts, partners, histories and floor contacts being written by the
    /// contact pass. Part p of the step writes the slots `bound(n, p) · capacity ..
    /// bound(n, p + 1) · capacity` (its particles' slots follow each other inside them).
    pub next_count: &'a mut [u32],
    pub next_start: &'a mut [u32],
    pub next_partner: &'a mut [u32],
    pub next_history: &'a mut [[f64; 7]],
    pub next_floor_on: &'a mut [u32],
    pub next_floor: &'a mut [[f64; 7]],
    /// Scratch: what each new pair contact does to its lower particle i, the force then the
    /// torque (by new slot; the partner gets −force and +torque).
    pub load: &'a mut [[f64; 6]],
    /// Scratch: the new slot of each neighbour-list entry (by packed entry number,
    /// `Neighbours::first`), `u32::MAX` if it does not touch.
    pub slot_of: &'a mut [u32],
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
    /// Packed entry numbers: particle i's entries are `first[i] .. first[i + 1]` (n + 1
    /// words), in list order.
    pub first: &'a mut [u32],
    /// The entries naming each particle as the partner: j's are `rev[rev_start[j] ..
    /// rev_start[j + 1]]` (n + 1 words), entries (k, j) by ascending k.
    pub rev_start: &'a mut [u32],
    pub rev: &'a mut [u32],
    /// Positions at the last build.
    pub reference: &'a mut [[f64; 3]],
    /// Longest list at the last build.
    pub longest: usize,
    /// Whether the lists match the current bed (false after an import or a refused build).
    pub valid: bool,
}

impl Neighbours<'_> {
    /// The squared displacement from the references at which the lists must be rebuilt: some
    /// sphere has moved skin/2 (a pair may then have closed in by a full skin). A small margin
    /// keeps rounding on the safe side.
    fn limit(&self) -> f64 {
        0.25 * self.skin * self.skin * (1.0 - 1e-6)
    }

    /// Whether the lists must be rebuilt whatever has moved.
    fn expired(&self) -> bool {
        !self.valid || self.skin <= 0.0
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
        let mut total = 0u64;
        for (i, &k) in count.iter().enumerate() {
            list[i * cap..i * cap + k as usize].sort_unstable();
            longest = longest.max(k as usize);
            total += u64::from(k);
        }
        // Entry numbers are u32.
        if total > u64::from(u32::MAX) {
            return Err(Error::Capacity);
        }
        // The packed entry numbers, and the turned-around index: counted per partner, the
        // counts summed up to each partner's end, then filled from the last particle down,
        // each entry put just before the previous one of its partner, so that every partner's
        // entries end up by ascending lower particle (no scratch needed).
        let (first, rev_start, rev) = (&mut *self.first, &mut *self.rev_start, &mut *self.rev);
        first[0] = 0;
        rev_start.fill(0);
        for i in 0..count.len() {
            let own = &list[i * cap..i * cap + count[i] as usize];
            first[i + 1] = first[i] + own.len() as u32;
            for &j in own {
                rev_start[j as usize] += 1;
            }
        }
        let mut end = 0;
        for r in rev_start.iter_mut() {
            end += *r;
            *r = end;
        }
        for i in (0..count.len()).rev() {
            let own = &list[i * cap..i * cap + count[i] as usize];
            for (e, &j) in (first[i]..).zip(own) {
                let at = &mut rev_start[j as usize];
                *at -= 1;
                rev[*at as usize] = e;
            }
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

    /// Brings the lists up to date with `pos` (rebuilt when `moved` says some point has moved
    /// skin/2 since the last build, when they are invalid, or always with a zero skin), then
    /// checks that no particle has more contacts at `pos` than `slots`. Writes only scratch (the
    /// lists and the grid).
    ///
    /// # Errors
    /// [`Error::Capacity`] if a list or a particle's contacts would overflow.
    fn cover(
        &mut self,
        w: &World,
        pos: &[[f64; 3]],
        grid: &mut NeighbourGrid<'_>,
        slots: usize,
        moved: bool,
    ) -> Result<(), Error> {
        if moved || self.expired() {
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

/// Contacts gathered by the contact pass, evaluated together when the next particle's might not
/// fit (or at the end of a part): the law's lanes and, per lane, particle i and partner j (the
/// floor contacts, gathered after the part's pairs, use only i).
pub(crate) struct Batch {
    lanes: Lanes,
    i: [u32; BATCH],
    j: [u32; BATCH],
    /// The slot of the first pair lane in the part's chunk; the next pair lanes take the slots
    /// after it (the pairs are gathered in slot order).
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
    /// Lanes whose η and μ may not be the pairs' (set by floor contacts, or not yet set).
    floor_lanes: usize,
}

/// What the contact pass reads besides a batch: the half-step velocities, the old histories and
/// the constants of the pair contacts.
struct Scene<'a> {
    diameter: f64,
    half: &'a [[f64; 6]],
    history: &'a [[f64; 7]],
    springs: Springs,
    r: f64,
    slip_dt: f64,
}

/// A part's outputs in the contact pass: its particles' new counts, starts and floor contacts,
/// its chunk of the slots (partners, histories) and of the list entries' loads.
struct PairPart<'a> {
    first: usize,
    count: &'a mut [u32],
    start: &'a mut [u32],
    slots: Slots<'a>,
    /// The new slots of the part's particles' list entries (from the entry `nb.first[first]`).
    slot_of: &'a mut [u32],
    floor_on: &'a mut [u32],
    floor: &'a mut [[f64; 7]],
    floor_load: &'a mut [[f64; 6]],
}

/// A part's chunk of the new contact slots: partners, histories, loads.
struct Slots<'a> {
    partner: &'a mut [u32],
    history: &'a mut [[f64; 7]],
    load: &'a mut [[f64; 6]],
}

impl Batch {
    pub(crate) fn new() -> Self {
        Batch {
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
            floor_lanes: BATCH,
        }
    }

    /// Evaluates the gathered pair contacts and stores them in gathering order: the load on i
    /// (force and torque), the history and the partner, at the contact's new slot.
    #[inline(never)]
    fn flush(&mut self, scene: &Scene<'_>, out: &mut Slots<'_>) {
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
        // enough, at most (i − first)·capacity being taken before particle i).
        debug_assert!(self.slot + len <= out.history.len().min(out.partner.len()));
        let slots = out.history[self.slot..]
            .iter_mut()
            .zip(out.partner[self.slot..].iter_mut())
            .zip(out.load[self.slot..].iter_mut());
        for (l, ((history, partner), load)) in (0..len).zip(slots) {
            let (f, tq) = self::load(b, l, r);
            *load = [f[0], f[1], f[2], tq[0], tq[1], tq[2]];
            *history = b.history(l);
            *partner = self.j[l];
        }
        self.slot += len;
        self.len = 0;
    }

    /// Evaluates the gathered floor contacts (set when gathered) and stores them in gathering
    /// order: the load on i and its floor history.
    #[inline(never)]
    fn flush_floor(&mut self, scene: &Scene<'_>, out: &mut PairPart<'_>) {
        let len = self.len.min(BATCH);
        self.floor_lanes = self.floor_lanes.max(len);
        let b = &mut self.lanes;
        b.evaluate(&scene.springs, len);
        for l in 0..len {
            let (f, tq) = load(b, l, scene.r);
            let i = self.i[l] as usize - out.first;
            out.floor_load[i] = [f[0], f[1], f[2], tq[0], tq[1], tq[2]];
            out.floor[i] = b.history(l);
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

/// What every part of the contact pass reads.
struct PairShared<'a> {
    law: &'a Law,
    pos: &'a [[f64; 3]],
    half: &'a [[f64; 6]],
    /// The old contacts.
    count: &'a [u32],
    start: &'a [u32],
    partner: &'a [u32],
    history: &'a [[f64; 7]],
    floor_on: &'a [u32],
    floor: &'a [[f64; 7]],
    capacity: usize,
    nb: &'a Neighbours<'a>,
    at: Floor,
    slip_dt: f64,
}

/// What the gathering loop reads for every particle of a part (see [`pair_part`]): the touching
/// test's bounds, the positions, the old contacts' partners and the last slot.
struct Screen<'a> {
    world: World,
    sure: f64,
    band: f64,
    cut: f64,
    pos: &'a [[f64; 3]],
    partners: &'a [u32],
    last: usize,
}

/// The particle being gathered: its index, its old slots (count and first) and the global
/// number of its first new slot.
#[derive(Clone, Copy)]
struct Particle {
    i: usize,
    old: usize,
    base: usize,
    at: usize,
}

/// Gathers particle `p.i`'s list entries `list` into the batch (see [`pair_part`]) and writes
/// each entry's new slot into `slot_of` (one per entry; `u32::MAX`, no slot, for one that does
/// not touch). Returns its number of contacts. A function of its own so that its arguments,
/// the batch above all, are known not to overlap the slices it reads.
#[inline(always)]
fn gather_lanes(
    batch: &mut Batch,
    slot_of: &mut [u32],
    list: &[u32],
    sc: &Screen<'_>,
    p: Particle,
) -> usize {
    let pi = sc.pos[p.i];
    let d2 = sc.world.diameter * sc.world.diameter;
    let mut from = 0usize;
    let mut len = batch.len;
    let len0 = len;
    // A lane's contact takes the slot p.at + (lane − len0): the count of contacts is that of
    // the kept lanes.
    let off = (p.at as u32).wrapping_sub(len0 as u32);
    for (&j, slot) in list.iter().zip(slot_of.iter_mut()) {
        let s = separation(&sc.world, &pi, &sc.pos[j as usize]);
        let r2 = dot(&s, &s);
        // Touching iff r² < d²(1 + 10⁻⁹) and d − √r² > 0. Below d²(1 − 10⁻⁹) the second
        // holds for sure, so the root is taken here only in a thin band around d² (rare, so
        // a predictable branch), and for the kept pairs in the batch's second pass.
        // The band (one comparison: a compound one would be two branches) is wider than
        // [d²(1 − 10⁻⁹), d²(1 + 10⁻⁹)), and the test inside it the exact one.
        let mut touching = r2 < sc.sure;
        if (r2 - d2).abs() < sc.band {
            touching = (r2 < sc.cut) & (sc.world.diameter - simd::sqrt1(r2) > 0.0);
        }
        // Both the list and the old slots ascend by partner: merge (an old partner is
        // normally on the list, so the skip loop hardly ever runs).
        // The read is clamped into the array and `u32::MAX` or-ed in once i's old slots are
        // used up, by a mask from the sign of `from − old`: as a select or a compound
        // condition, LLVM makes it a branch, and whether old slots are left is not
        // predictable.
        let partner_at = |from: usize| {
            let left = ((from as i64).wrapping_sub(p.old as i64) >> 63) as u32;
            sc.partners[(p.base + from).min(sc.last)] | !left
        };
        let mut cur = partner_at(from);
        while cur < j {
            from += 1;
            cur = partner_at(from);
        }
        let found = cur == j;
        batch.src[len] = if found {
            (p.base + from) as u32
        } else {
            u32::MAX
        };
        from += usize::from(found);
        for (a, &x) in s.iter().enumerate() {
            batch.s[a][len] = x;
        }
        batch.r2[len] = r2;
        batch.i[len] = p.i as u32;
        batch.j[len] = j;
        // The slot, or all bits set (a mask from the flag: no select).
        *slot = off.wrapping_add(len as u32) | u32::from(touching).wrapping_sub(1);
        len += usize::from(touching);
    }
    batch.len = len;
    len - len0
}

/// The contact pass of one part (particles `out.first ..`): its pair contacts, found in the
/// fixed order (particle i, its partners ascending) and gathered without a branch (every list
/// entry is written to the next lane, which only a touching one keeps), evaluated together
/// ([`Lanes::evaluate`]) and stored by new slot, each list entry's new slot noted (all bits set
/// if it does not touch); then its floor contacts. Writes only `out`.
#[inline(never)]
fn pair_part(sh: &PairShared<'_>, out: &mut PairPart<'_>, batch: &mut Batch) {
    let law = sh.law;
    let w = &law.world;
    let r = w.radius();
    let cut = touch2(w);
    let d2 = w.diameter * w.diameter;
    let (sure, band) = (d2 * (1.0 - 1e-9), d2 * 2e-9);
    let nb = sh.nb;
    // The most pair contacts a particle can have (checked by `cover`).
    let per_particle = sh.capacity.min(BATCH);
    // The last slot (the slot arrays are never empty).
    let last = sh.partner.len() - 1;
    let partners = sh.partner;
    let scene = Scene {
        diameter: w.diameter,
        half: sh.half,
        history: sh.history,
        springs: Springs {
            k1: law.k1,
            k2: law.k2,
            plastic: law.plastic,
            kt0: law.kt0,
        },
        r,
        slip_dt: sh.slip_dt,
    };
    let first = out.first;
    let end = first + out.count.len();
    if out.count.is_empty() {
        return;
    }
    // Every lane holds the pairs' η and μ (the pair flush does not write them; only the floor
    // contacts, after the part's pairs, write others: those lanes are set again).
    let dirty = batch.floor_lanes.min(BATCH);
    batch.lanes.eta[..dirty].fill(law.eta_pair);
    batch.lanes.mu[..dirty].fill(law.mu);
    batch.floor_lanes = 0;
    batch.len = 0;
    batch.slot = 0;
    let screen = Screen {
        world: *w,
        sure,
        band,
        cut,
        pos: sh.pos,
        partners,
        last,
    };
    // The part's slots start at first·capacity.
    let mut at = first * sh.capacity;
    // Per particle: its old slots (count, first), its list, its new slots (first, count), all
    // zipped (no bounds check per particle); its entries' new slots follow the previous
    // particle's.
    let olds = sh.count[first..end].iter().zip(&sh.start[first..end]);
    let lists = nb.count[first..end]
        .iter()
        .zip(nb.list[first * nb.capacity..end * nb.capacity].chunks_exact(nb.capacity));
    let news = out.start.iter_mut().zip(out.count.iter_mut());
    let mut slot_of = &mut *out.slot_of;
    for (i, (((&old, &base), (&len, list)), (start, count))) in
        (first..).zip(olds.zip(lists).zip(news))
    {
        if batch.len + per_particle > BATCH {
            batch.flush(&scene, &mut out.slots);
        }
        // The new slots follow the previous particle's: at ≤ i·capacity, so they fit.
        *start = at as u32;
        let list = &list[..(len as usize).min(list.len())];
        let rest = core::mem::take(&mut slot_of);
        let (own, rest) = rest.split_at_mut(list.len().min(rest.len()));
        slot_of = rest;
        let k = gather_lanes(
            batch,
            own,
            list,
            &screen,
            Particle {
                i,
                old: old as usize,
                base: base as usize,
                at,
            },
        );
        *count = k as u32;
        at += k;
    }
    batch.flush(&scene, &mut out.slots);

    // The floor: a sphere of infinite mass and radius below i, n = −ŷ; the slip and the normal
    // velocity as v_rel = ẏ_f ŷ − v_i − R ω_i × n gives them. Its load is added to i's sums
    // after all of i's pair contacts, by the gather.
    let floor = sh.at;
    for i in first..end {
        let (pi, hi) = (&sh.pos[i], &sh.half[i]);
        let alpha = r - (pi[1] - floor.height);
        if alpha <= 0.0 {
            out.floor_on[i - first] = 0;
            continue;
        }
        if batch.len == BATCH {
            batch.flush_floor(&scene, out);
        }
        let (vi, oi) = ([hi[0], hi[1], hi[2]], [hi[3], hi[4], hi[5]]);
        let h = if sh.floor_on[i] == 1 {
            sh.floor[i]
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
        let ds = [rel[0] * sh.slip_dt, 0.0, rel[2] * sh.slip_dt];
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
        out.floor_on[i - first] = 1;
    }
    batch.flush_floor(&scene, out);
}

/// A part's outputs in the gather: its particles' v, ω, F and torque at t_{n+1}.
struct GatherPart<'a> {
    first: usize,
    vel: &'a mut [[f64; 3]],
    omega: &'a mut [[f64; 3]],
    force: &'a mut [[f64; 3]],
    torque: &'a mut [[f64; 3]],
}

/// What every part of the gather reads.
struct GatherShared<'a> {
    half: &'a [[f64; 6]],
    /// The loads by new slot, the new slot of each list entry, the lists' entry numbers.
    load: &'a [[f64; 6]],
    slot_of: &'a [u32],
    nb: &'a Neighbours<'a>,
    /// The new contacts.
    count: &'a [u32],
    start: &'a [u32],
    floor_on: &'a [u32],
    floor_load: &'a [[f64; 6]],
    /// `(h/m, h/I, h g)` of the second half kick, `None` to take the velocities as they are.
    kick: Option<(f64, f64, f64)>,
}

/// The gather of one part: each particle's sums in the fixed order (its contacts with lower
/// partners by ascending partner, its own contacts by ascending partner, its floor contact),
/// exactly the terms and order of one contact after the other in particle order; then the
/// second half kick `v = v½ + ½ a Δt`, ω likewise. Writes only `out`.
///
/// The contacts with lower partners are taken from the turned-around lists, so an entry that
/// does not touch adds +0.0 (subtracts it, for the force), which leaves every sum's bits as
/// they are. A sum starts at +0.0, and under
/// round-to-nearest x + y is −0.0 only when x and y are both −0.0, so a sum is never −0.0; and
/// s ± 0.0 = s for every s but −0.0 (and NaN stays NaN). So the sums are those of the contacts
/// alone, term by term (pinned by `tests/dmd_parallel.rs` against the serial goldens).
#[inline(never)]
fn gather_part(sh: &GatherShared<'_>, out: &mut GatherPart<'_>) {
    let first = out.first;
    let m = out.vel.len();
    let end = first + m;
    let nb = sh.nb;
    let load = &sh.load[..sh.load.len().min(u32::MAX as usize)];
    let (rev, slot_of) = (&*nb.rev, sh.slot_of);
    // The part's arrays sliced to its m particles once, so that indexing them by k < m needs no
    // bounds check.
    let rev_start = &nb.rev_start[first..=end];
    let count = &sh.count[first..end];
    let floor_on = &sh.floor_on[first..end];
    let floor_load = &sh.floor_load[first..end];
    let half = &sh.half[first..end];
    let (vel, omega) = (&mut out.vel[..m], &mut out.omega[..m]);
    let (force, torque) = (&mut out.force[..m], &mut out.torque[..m]);
    // The part's new slots follow each other from its first particle's.
    let mut own = sh.start.get(first).map_or(0, |&s| s as usize);
    let kick = sh.kick;
    for k in 0..m {
        let mut s = [0.0f64; 6];
        // The contacts with lower partners: i is their j, so they push i by −f and twist it by
        // the torque; by ascending lower partner.
        for &e in &rev[rev_start[k] as usize..rev_start[k + 1] as usize] {
            // All bits set: no slot, the entry does not touch (`load` is cut below u32::MAX).
            let l = load.get(slot_of[e as usize] as usize).unwrap_or(&[0.0; 6]);
            for a in 0..3 {
                s[a] -= l[a];
                s[3 + a] += l[3 + a];
            }
        }
        let next = own + count[k] as usize;
        for l in &load[own..next] {
            for a in 0..6 {
                s[a] += l[a];
            }
        }
        own = next;
        if floor_on[k] == 1 {
            for a in 0..6 {
                s[a] += floor_load[k][a];
            }
        }
        let u = &half[k];
        let (f, t) = ([s[0], s[1], s[2]], [s[3], s[4], s[5]]);
        (vel[k], omega[k]) = match kick {
            Some((hm, hi, hg)) => (
                [u[0] + f[0] * hm, u[1] + f[1] * hm - hg, u[2] + f[2] * hm],
                [u[3] + t[0] * hi, u[4] + t[1] * hi, u[5] + t[2] * hi],
            ),
            None => ([u[0], u[1], u[2]], [u[3], u[4], u[5]]),
        };
        force[k] = f;
        torque[k] = t;
    }
}

/// Forces and torques at `b.pos` from the contacts among the listed pairs (lists covering the
/// positions, slots checked by [`Neighbours::cover`]) with the slip `v_rel · slip_dt` from the
/// velocities in `b.half`, then v and ω at the end of the step (`kick`, or `b.half`'s as they
/// are); every part run by `exec`. Once all have run, the new contacts, v, ω, F and torque are
/// swapped in.
///
/// Two phases: the contact pass (each part's pair contacts, stored by slot with what they do to
/// their lower particle, each of its list entries' new slot, and its floor contacts), then the
/// gather (each particle's sums: through the turned-around lists the loads of its lower
/// partners by ascending partner, then its own slots', then its floor contact's). So each sum
/// receives the same terms in the same order as one contact after the other in particle order
/// (i's pairs, then i's floor contact) would give it, whatever the executor.
///
/// # Errors
/// [`Error::InvalidArgument`] if the executor left a part unrun; nothing but scratch has changed
/// then.
#[allow(clippy::too_many_arguments)]
fn forces(
    law: &Law,
    b: &mut Bodies<'_>,
    c: &mut Contacts<'_>,
    nb: &Neighbours<'_>,
    floor: Floor,
    slip_dt: f64,
    kick: Option<(f64, f64, f64)>,
    exec: &mut dyn Executor,
) -> Result<(), Error> {
    let n = b.pos.len();
    let cap = c.capacity;
    {
        let mut count = cuts(c.next_count, n, 1);
        let mut start = cuts(c.next_start, n, 1);
        let mut partner = cuts(c.next_partner, n, cap);
        let mut history = cuts(c.next_history, n, cap);
        let mut load = cuts(c.load, n, cap);
        let mut slot_of = cuts_at(c.slot_of, |p| nb.first[bound(n, p)] as usize);
        let mut floor_on = cuts(c.next_floor_on, n, 1);
        let mut floor_h = cuts(c.next_floor, n, 1);
        let mut floor_load = cuts(b.sums, n, 1);
        let mut items: Items<PairPart<'_>> = (0..used(n))
            .map(|p| PairPart {
                first: bound(n, p),
                count: count.next().unwrap_or_default(),
                start: start.next().unwrap_or_default(),
                slots: Slots {
                    partner: partner.next().unwrap_or_default(),
                    history: history.next().unwrap_or_default(),
                    load: load.next().unwrap_or_default(),
                },
                slot_of: slot_of.next().unwrap_or_default(),
                floor_on: floor_on.next().unwrap_or_default(),
                floor: floor_h.next().unwrap_or_default(),
                floor_load: floor_load.next().unwrap_or_default(),
            })
            .collect();
        let shared = PairShared {
            law,
            pos: b.pos,
            half: b.half,
            count: c.count,
            start: c.start,
            partner: c.partner,
            history: c.history,
            floor_on: c.floor_on,
            floor: c.floor,
            capacity: cap,
            nb,
            at: floor,
            slip_dt,
        };
        phase(exec, &mut items, |out, s| {
            pair_part(&shared, out, s.batch())
        })?;
    }
    {
        let mut vel = cuts(b.next_vel, n, 1);
        let mut omega = cuts(b.next_omega, n, 1);
        let mut force = cuts(b.next_force, n, 1);
        let mut torque = cuts(b.next_torque, n, 1);
        let mut items: Items<GatherPart<'_>> = (0..used(n))
            .map(|p| GatherPart {
                first: bound(n, p),
                vel: vel.next().unwrap_or_default(),
                omega: omega.next().unwrap_or_default(),
                force: force.next().unwrap_or_default(),
                torque: torque.next().unwrap_or_default(),
            })
            .collect();
        let shared = GatherShared {
            half: b.half,
            load: c.load,
            slot_of: c.slot_of,
            nb,
            count: c.next_count,
            start: c.next_start,
            floor_on: c.next_floor_on,
            floor_load: b.sums,
            kick,
        };
        phase(exec, &mut items, |out, _| gather_part(&shared, out))?;
    }
    core::mem::swap(&mut c.count, &mut c.next_count);
    core::mem::swap(&mut c.start, &mut c.next_start);
    core::mem::swap(&mut c.partner, &mut c.next_partner);
    core::mem::swap(&mut c.history, &mut c.next_history);
    core::mem::swap(&mut c.floor_on, &mut c.next_floor_on);
    core::mem::swap(&mut c.floor, &mut c.next_floor);
    core::mem::swap(&mut b.vel, &mut b.next_vel);
    core::mem::swap(&mut b.omega, &mut b.next_omega);
    core::mem::swap(&mut b.force, &mut b.next_force);
    core::mem::swap(&mut b.torque, &mut b.next_torque);
    Ok(())
}

/// A part's outputs in the first half kick and drift: its particles' drifted positions and
/// half-step velocities, and whether one of them has moved skin/2 since the lists were built.
struct KickPart<'a> {
    first: usize,
    next: &'a mut [[f64; 3]],
    half: &'a mut [[f64; 6]],
    moved: bool,
}

/// One velocity-Verlet step to the floor state `floor` at t_{n+1}, its parts run by `exec`.
///
/// # Errors
/// [`Error::Capacity`] if the contacts at t_{n+1} would overflow a particle's slots;
/// [`Error::InvalidArgument`] if the executor left a part unrun. The state is then exactly as
/// before the call (only scratch was written).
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
    exec: &mut dyn Executor,
) -> Result<(), Error> {
    let h = 0.5 * dt;
    let (hm, hi) = (h / m.mass, h / m.inertia);
    let hg = h * m.gravity;
    let w = &law.world;
    let n = b.pos.len();
    let expired = nb.expired();
    let moved = {
        let mut next = cuts(b.next, n, 1);
        let mut half = cuts(b.half, n, 1);
        let mut items: Items<KickPart<'_>> = (0..used(n))
            .map(|p| KickPart {
                first: bound(n, p),
                next: next.next().unwrap_or_default(),
                half: half.next().unwrap_or_default(),
                moved: false,
            })
            .collect();
        let (pos, vel, force, omega, torque) = (&*b.pos, &*b.vel, &*b.force, &*b.omega, &*b.torque);
        let shared_nb = &*nb;
        let w = *w;
        let limit = nb.limit();
        phase(exec, &mut items, |out, _| {
            // The constants in locals: captured by reference, they would be read again after
            // every store.
            let (hm, hi, hg, dt, w, limit) = (hm, hi, hg, dt, w, limit);
            let r = out.first..out.first + out.next.len();
            // Zipped, so that no array is bounds-checked per particle.
            let kick = pos[r.clone()]
                .iter()
                .zip(vel[r.clone()].iter().zip(force[r.clone()].iter()))
                .zip(omega[r.clone()].iter().zip(torque[r.clone()].iter()))
                .zip(out.next.iter_mut().zip(out.half.iter_mut()))
                .zip(shared_nb.reference[r].iter());
            let mut far = false;
            for ((((p, (v, f)), (o, t)), (next, half)), q) in kick {
                let vh = [v[0] + f[0] * hm, v[1] + f[1] * hm - hg, v[2] + f[2] * hm];
                let wh = [o[0] + t[0] * hi, o[1] + t[1] * hi, o[2] + t[2] * hi];
                let x = [
                    World::wrap(p[0] + vh[0] * dt, w.lx),
                    p[1] + vh[1] * dt,
                    World::wrap(p[2] + vh[2] * dt, w.lz),
                ];
                *next = x;
                *half = [vh[0], vh[1], vh[2], wh[0], wh[1], wh[2]];
                // The skin test, in the same pass (`Neighbours::moved`'s, without its early
                // exit; its answer is not needed when the lists are rebuilt anyway).
                let s = separation(&w, q, &x);
                far |= s[0] * s[0] + s[1] * s[1] + s[2] * s[2] >= limit;
            }
            out.moved = !expired && far;
        })?;
        items.iter().any(|p| p.moved)
    };
    nb.cover(w, b.next, grid, c.capacity, moved)?;
    core::mem::swap(&mut b.pos, &mut b.next);
    let done = forces(law, b, c, nb, floor, dt, Some((hm, hi, hg)), exec);
    if done.is_err() {
        core::mem::swap(&mut b.pos, &mut b.next);
    }
    done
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
    nb.cover(&law.world, b.next, grid, c.capacity, true)?;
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
    // On the calling thread: a serial executor runs every part.
    forces(law, b, c, nb, floor, 0.0, None, &mut Serial)
}
