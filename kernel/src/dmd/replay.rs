//! Deterministic replay of a DMD simulation: the state hash and snapshots.
//!
//! The state is everything that determines future results: the configuration (as a digest, plus
//! the seed and stream it started from), whether the bed is placed, the random stream, the floor,
//! the step and tap counters, the protocol phase (with its tap or step count) and the operation
//! record, every sphere's position, velocity, angular velocity, force and torque (the forces are
//! real state: the next half kick uses them), and the contact history: per particle its pair
//! contacts (partner and history, in slot order) and its floor contact. The neighbour lists, both
//! cell grids, the step plan and the other scratch arrays are derived or scratch: they are neither
//! hashed nor written, and reading a snapshot marks the neighbour lists invalid (results never
//! depend on when the lists were built).
//!
//! The byte layout is documented on [`Dmd::write_snapshot`], the hash order on
//! [`Dmd::state_hash`].

use super::contact::History;
use super::integrate::Floor;
use super::{Dmd, DmdConfig, HalfSine, OpState, Operation, Outcome, Phase};
use crate::measure::MeasureConfig;
use crate::rng::Rng;
use crate::snapshot::{self, Fnv64, Reader, Sink, ENGINE_DMD};
use crate::Error;

/// Bytes of the DMD payload before the per-particle arrays.
const FIXED_PAYLOAD: usize = 152;
/// Bytes per particle: position, velocity, angular velocity, force, torque (15 `f64`), the pair
/// contact count and the floor flag (2 `u32`).
const PARTICLE: usize = 15 * 8 + 2 * 4;
/// Bytes per pair contact: partner (`u32`) and history (7 `f64`).
const PAIR: usize = 4 + History::FLOATS * 8;
/// Bytes per floor contact: its history (7 `f64`).
const FLOOR: usize = History::FLOATS * 8;
/// Counters are refused above this, so no restored counter can overflow in any feasible run.
const COUNTER_LIMIT: u64 = 1 << 62;

impl Dmd<'_> {
    /// A digest (FNV-1a 64) of every configuration field that changes the dynamics: all fields of
    /// [`DmdConfig`] in declaration order (the tap as amplitude, duration, rest; the measure
    /// configuration as slab margin, contact tolerance) except `seed` and `stream` (a snapshot
    /// carries the random stream's own state). A snapshot can be read only into a simulation whose
    /// configuration has the same digest.
    pub fn config_digest(config: &DmdConfig) -> u64 {
        // Destructured without `..`: a new field fails to compile until it is placed here.
        let DmdConfig {
            particles,
            box_x,
            box_z,
            diameter,
            density,
            gravity,
            stiffness,
            restitution,
            tangential_ratio,
            friction,
            floor_friction,
            pour_friction,
            damping,
            time_step,
            tap,
            settle_energy,
            settle_interval,
            max_pour_steps,
            pour_fraction,
            pour_attempts,
            contact_capacity,
            skin,
            neighbour_capacity,
            grid_height,
            measure,
            seed: _,
            stream: _,
        } = *config;
        let HalfSine {
            amplitude,
            duration,
            rest,
        } = tap;
        let MeasureConfig {
            slab_margin,
            contact_tolerance,
        } = measure;
        let mut h = Fnv64::new();
        h.u32(particles)
            .f64(box_x)
            .f64(box_z)
            .f64(diameter)
            .f64(density)
            .f64(gravity)
            .f64(stiffness)
            .f64(restitution)
            .f64(tangential_ratio)
            .f64(friction)
            .f64(floor_friction)
            .f64(pour_friction)
            .f64(damping)
            .f64(time_step)
            .f64(amplitude)
            .f64(duration)
            .f64(rest)
            .f64(settle_energy)
            .u32(settle_interval)
            .u64(max_pour_steps)
            .f64(pour_fraction)
            .u32(pour_attempts)
            .u32(contact_capacity)
            .f64(skin)
            .u32(neighbour_capacity)
            .f64(grid_height)
            .f64(slab_margin)
            .f64(contact_tolerance);
        h.finish()
    }

    /// FNV-1a 64 of the whole state: equal hashes mean (up to hash collisions) equal futures.
    ///
    /// Fed through [`crate::snapshot::Fnv64`] (little-endian, floats canonicalized: −0.0 as +0.0),
    /// in this order: the engine tag (`u32` 2), the configuration digest (`u64`), then the payload
    /// of [`Dmd::write_snapshot`] field by field without the configured seed and stream (offsets
    /// 8–23): N, placed, the RNG, the floor, the counters, the phase, the operation record, the
    /// per-particle arrays, the pair contacts and the floor contacts. Slots past each particle's
    /// contact count and floor histories of particles off the floor are skipped. The configured
    /// seed and stream are not hashed: the RNG's own state carries everything they still decide.
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv64::new();
        h.u32(ENGINE_DMD).u64(Self::config_digest(&self.config));
        self.feed(&mut h, false);
        h.finish()
    }

    /// Bytes [`Dmd::write_snapshot`] writes for the current state:
    /// `192 + 128 N + 60 P + 56 F` with P the pair contacts and F the floor contacts.
    pub fn snapshot_size(&self) -> usize {
        snapshot::snapshot_len(self.payload_len())
    }

    /// The largest snapshot of `config` (every contact slot and every floor contact in use):
    /// `192 + (184 + 60 × contact_capacity) N` bytes. A buffer this long holds any snapshot of the
    /// simulation, so a firmware host can size it at build time.
    ///
    /// # Errors
    /// The configuration's validation errors; [`Error::Capacity`] if the size does not fit in a
    /// `usize` (only on 32-bit targets).
    pub fn max_snapshot_size(config: &DmdConfig) -> Result<usize, Error> {
        config.derive()?;
        let n = config.particles as usize;
        (config.contact_capacity as usize)
            .checked_mul(PAIR)
            .and_then(|slots| slots.checked_add(PARTICLE + FLOOR))
            .and_then(|per| per.checked_mul(n))
            .and_then(|all| all.checked_add(snapshot::snapshot_len(FIXED_PAYLOAD)))
            .ok_or(Error::Capacity)
    }

    /// Writes a snapshot of the whole state into the start of `out` and returns its length,
    /// [`Dmd::snapshot_size`]. Works at any time, also in the middle of a pour, a tap or a path.
    ///
    /// # Layout
    ///
    /// The payload (engine tag 2, format version 1) inside the header and checksum described in
    /// [`crate::snapshot`]; offsets are from the payload's start (add 32 for the whole snapshot).
    /// Little-endian, floats as exact bits; the header's configuration digest is
    /// [`Dmd::config_digest`].
    ///
    /// | offset | size   | field                                                                |
    /// |-------:|-------:|----------------------------------------------------------------------|
    /// | 0      | 4      | N (`particles`), `u32`                                               |
    /// | 4      | 4      | placed: 0 or 1, `u32`                                                |
    /// | 8      | 8      | configured seed, `u64`                                               |
    /// | 16     | 8      | configured stream, `u64`                                             |
    /// | 24     | 16     | RNG state, `u128`                                                    |
    /// | 40     | 16     | RNG stream, `u128`                                                   |
    /// | 56     | 8      | floor height, m, `f64`                                               |
    /// | 64     | 8      | floor velocity, m/s, `f64`                                           |
    /// | 72     | 8      | steps since creation, `u64`                                          |
    /// | 80     | 8      | taps since the last pour, `u64`                                      |
    /// | 88     | 4      | phase: 0 idle, 1 pour, 2 tap, 3 path, 4 run, `u32`                   |
    /// | 92     | 8      | steps of a path or run (else 0), `u64`                               |
    /// | 100    | 24     | the running tap's amplitude, duration, rest (else 0), `f64` × 3      |
    /// | 124    | 4      | operation: 0 none, 1 pour, 2 tap, 3 path, 4 run, `u32`               |
    /// | 128    | 4      | outcome: 0 running, 1 settled, 2 capped, 3 done, `u32`               |
    /// | 132    | 8      | steps of the operation, `u64`                                        |
    /// | 140    | 8      | last kinetic energy per particle of the operation, `f64`             |
    /// | 148    | 4      | pour armed (energy was above the threshold once): 0 or 1, `u32`      |
    /// | 152    | 120 N  | per particle i = 0 .. N: position, velocity, angular velocity, force, torque (x, y, z each), `f64` |
    /// | +0     | 4 N    | pair contacts of each particle (slot count), `u32`                   |
    /// | +4 N   | 4 N    | floor flag of each particle: 0 or 1, `u32`                           |
    /// | +8 N   | 60 P   | for each particle, for each of its pair contacts in slot order: partner `u32`, history (α_max, T x y z, T*, N_old, sign) `f64` × 7 |
    /// | +60 P  | 56 F   | for each particle on the floor: its floor history, `f64` × 7        |
    ///
    /// A whole snapshot is therefore `192 + 128 N + 60 P + 56 F` bytes (P pair contacts, F floor
    /// contacts).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `out` is shorter than [`Dmd::snapshot_size`];
    /// [`Error::OutOfRange`] if the state is outside [`Dmd::limits`] (only the dynamics can put it
    /// there; [`Dmd::read_snapshot`] would refuse it). Nothing is written on error.
    pub fn write_snapshot(&self, out: &mut [u8]) -> Result<usize, Error> {
        if !self.in_range() {
            return Err(Error::OutOfRange);
        }
        let digest = Self::config_digest(&self.config);
        snapshot::write(out, ENGINE_DMD, digest, self.payload_len(), |w| {
            self.feed(w, true)
        })
    }

    /// Replaces the whole state with the one in `bytes`, written by [`Dmd::write_snapshot`] under
    /// a configuration with the same [`Dmd::config_digest`]; an operation in progress in the
    /// snapshot continues on the next [`Dmd::advance`] (or [`Dmd::advance_path`]) exactly as it
    /// would have. The configuration's `seed` and `stream` are set to the snapshot's. Allowed at
    /// any time, also while this simulation is busy (its operation is replaced).
    ///
    /// Everything is validated before anything changes: the header and checksum (see
    /// [`crate::snapshot`]), then every value: N, flags 0 or 1, known phase, operation and outcome
    /// codes that fit together, a running tap that is valid and not past its end, counters that
    /// fit together, every float finite, centers inside the box laterally, contact counts within
    /// the capacity, partners of higher index without repeats, histories with α_max ≥ 0,
    /// N_old ≥ 0 and sign ±1; and the floor, every center height, velocity, angular velocity,
    /// force, torque and contact history inside [`Dmd::limits`] (the test of [`Dmd::in_range`]).
    ///
    /// # Errors
    /// [`Error::SnapshotTruncated`], [`Error::SnapshotVersion`], [`Error::SnapshotIncompatible`]
    /// (another engine or configuration), [`Error::SnapshotCorrupt`] (damaged or any value out of
    /// its format's range), [`Error::OutOfRange`] (a state value outside [`Dmd::limits`], as
    /// [`Dmd::set_state`] refuses it). The simulation is unchanged on error.
    pub fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let mut r = snapshot::open(bytes, ENGINE_DMD, Self::config_digest(&self.config))?;
        let image = Image::decode(&mut r, self)?;
        let n = self.bodies.pos.len();
        let cap = self.contacts.capacity;
        let vectors = r.take(120 * n)?;
        let counts = r.take(4 * n)?;
        let flags = r.take(4 * n)?;
        let word = |b: &[u8], i: usize| {
            u32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]])
        };
        let (mut pairs, mut on_floor) = (0usize, 0usize);
        for i in 0..n {
            let (c, f) = (word(counts, i), word(flags, i));
            if c as usize > cap || f > 1 {
                return Err(Error::SnapshotCorrupt);
            }
            pairs += c as usize;
            on_floor += f as usize;
        }
        let pair_bytes = r.take(PAIR * pairs)?;
        let floor_bytes = r.take(FLOOR * on_floor)?;
        r.finish()?;

        let float = |b: &[u8], k: usize| {
            let mut a = [0u8; 8];
            a.copy_from_slice(&b[8 * k..8 * k + 8]);
            f64::from_le_bytes(a)
        };
        let w = self.derived.world;
        let limits = self.limits();
        let mut in_range = limits.floor(image.floor.height, image.floor.velocity);
        for i in 0..n {
            let v = &vectors[120 * i..120 * (i + 1)];
            if !(0..15).all(|k| float(v, k).is_finite()) {
                return Err(Error::SnapshotCorrupt);
            }
            let (x, z) = (float(v, 0), float(v, 2));
            if !((0.0..w.lx).contains(&x) && (0.0..w.lz).contains(&z)) {
                return Err(Error::SnapshotCorrupt);
            }
            let get = |k: usize| [float(v, k), float(v, k + 1), float(v, k + 2)];
            in_range &= limits.height(float(v, 1))
                && limits.velocity(&get(3))
                && limits.angular(&get(6))
                && limits.load(&get(9), &get(12));
        }
        let history_ok = |b: &[u8]| {
            let h = History::load(&core::array::from_fn(|k| float(b, k)));
            h.store().iter().all(|x| x.is_finite())
                && h.alpha_max >= 0.0
                && h.normal_old >= 0.0
                && (h.sign == 1.0 || h.sign == -1.0)
        };
        // The format's checks above (SnapshotCorrupt); the range of a history's values below
        // (OutOfRange, as for every other state value).
        let history_in_range = |b: &[u8]| {
            let h = History::load(&core::array::from_fn(|k| float(b, k)));
            limits.history(&h, w.diameter)
        };
        let mut at = 0;
        for i in 0..n {
            let c = word(counts, i) as usize;
            let mine = &pair_bytes[PAIR * at..PAIR * (at + c)];
            for k in 0..c {
                let e = &mine[PAIR * k..PAIR * (k + 1)];
                let j = word(e, 0) as usize;
                let repeated = (0..k).any(|m| word(&mine[PAIR * m..], 0) as usize == j);
                if j <= i || j >= n || repeated || !history_ok(&e[4..]) {
                    return Err(Error::SnapshotCorrupt);
                }
                in_range &= history_in_range(&e[4..]);
            }
            at += c;
        }
        if !floor_bytes
            .as_chunks::<FLOOR>()
            .0
            .iter()
            .all(|h| history_ok(h))
        {
            return Err(Error::SnapshotCorrupt);
        }
        in_range &= floor_bytes
            .as_chunks::<FLOOR>()
            .0
            .iter()
            .all(|h| history_in_range(h));

        // A state outside the limits is refused as at every other entry (a simulation never writes
        // one).
        if !in_range {
            return Err(Error::OutOfRange);
        }

        // Everything is valid: commit.
        for i in 0..n {
            let v = &vectors[120 * i..120 * (i + 1)];
            let get = |k: usize| [float(v, k), float(v, k + 1), float(v, k + 2)];
            self.bodies.pos[i] = get(0);
            self.bodies.vel[i] = get(3);
            self.bodies.omega[i] = get(6);
            self.bodies.force[i] = get(9);
            self.bodies.torque[i] = get(12);
        }
        let c = &mut self.contacts;
        let (mut at, mut f) = (0, 0);
        for i in 0..n {
            let count = word(counts, i);
            c.count[i] = count;
            // Packed in index order, as the force pass writes them.
            let first = at;
            c.start[i] = first as u32;
            for k in 0..count as usize {
                let e = &pair_bytes[PAIR * at..PAIR * (at + 1)];
                c.partner[first + k] = word(e, 0);
                c.history[first + k] = core::array::from_fn(|m| float(&e[4..], m));
                at += 1;
            }
            // The force pass needs the slots by ascending partner (the order this engine
            // writes; an older writer's order is sorted here).
            for k in 1..count as usize {
                let mut m = first + k;
                while m > first && c.partner[m - 1] > c.partner[m] {
                    c.partner.swap(m - 1, m);
                    c.history.swap(m - 1, m);
                    m -= 1;
                }
            }
            c.floor_on[i] = word(flags, i);
            if c.floor_on[i] == 1 {
                let e = &floor_bytes[FLOOR * f..FLOOR * (f + 1)];
                c.floor[i] = core::array::from_fn(|m| float(e, m));
                f += 1;
            }
        }
        // The neighbour lists belong to the old positions.
        self.neighbours.valid = false;
        self.config.seed = image.seed;
        self.config.stream = image.stream;
        self.rng = Rng::from_raw(image.rng.0, image.rng.1);
        self.placed = image.placed;
        self.floor = image.floor;
        self.steps = image.steps;
        self.taps = image.taps;
        self.phase = image.phase;
        self.op = image.op;
        Ok(())
    }

    fn payload_len(&self) -> usize {
        let c = &self.contacts;
        let pairs: usize = c.count.iter().map(|&k| k as usize).sum();
        let floor: usize = c.floor_on.iter().map(|&k| k as usize).sum();
        FIXED_PAYLOAD + PARTICLE * self.bodies.pos.len() + PAIR * pairs + FLOOR * floor
    }

    /// Feeds the payload to `s` in the layout of [`Dmd::write_snapshot`]; the configured seed and
    /// stream only if `seed`.
    fn feed(&self, s: &mut impl Sink, seed: bool) {
        s.u32(self.config.particles).u32(u32::from(self.placed));
        if seed {
            s.u64(self.config.seed).u64(self.config.stream);
        }
        let (state, stream) = self.rng.raw();
        let (phase, count, tap) = phase_code(self.phase);
        let op = &self.op;
        s.u128(state)
            .u128(stream)
            .f64(self.floor.height)
            .f64(self.floor.velocity)
            .u64(self.steps)
            .u64(self.taps)
            .u32(phase)
            .u64(count)
            .f64(tap.amplitude)
            .f64(tap.duration)
            .f64(tap.rest)
            .u32(operation_code(op.operation))
            .u32(outcome_code(op.outcome))
            .u64(op.steps)
            .f64(op.kinetic)
            .u32(u32::from(op.armed));
        let b = &self.bodies;
        for i in 0..b.pos.len() {
            for v in [&b.pos[i], &b.vel[i], &b.omega[i], &b.force[i], &b.torque[i]] {
                s.f64(v[0]).f64(v[1]).f64(v[2]);
            }
        }
        let c = &self.contacts;
        for &k in c.count.iter() {
            s.u32(k);
        }
        for &f in c.floor_on.iter() {
            s.u32(f);
        }
        for i in 0..b.pos.len() {
            for k in c.slots(i) {
                s.u32(c.partner[k]);
                for &x in &c.history[k] {
                    s.f64(x);
                }
            }
        }
        for i in 0..b.pos.len() {
            if c.floor_on[i] == 1 {
                for &x in &c.floor[i] {
                    s.f64(x);
                }
            }
        }
    }
}

/// The decoded fixed part of a payload, validated against the target's configuration.
struct Image {
    placed: bool,
    seed: u64,
    stream: u64,
    rng: (u128, u128),
    floor: Floor,
    steps: u64,
    taps: u64,
    phase: Phase,
    op: OpState,
}

impl Image {
    fn decode(r: &mut Reader<'_>, dmd: &Dmd<'_>) -> Result<Image, Error> {
        let config = &dmd.config;
        let particles = r.u32()?;
        let placed = r.bool()?;
        let seed = r.u64()?;
        let stream = r.u64()?;
        let rng = (r.u128()?, r.u128()?);
        let floor = Floor {
            height: r.f64()?,
            velocity: r.f64()?,
        };
        let steps = r.u64()?;
        let taps = r.u64()?;
        let code = r.u32()?;
        let count = r.u64()?;
        let tap = HalfSine {
            amplitude: r.f64()?,
            duration: r.f64()?,
            rest: r.f64()?,
        };
        let phase = decode_phase(code, count, tap)?;
        let op = OpState {
            operation: decode_operation(r.u32()?)?,
            outcome: decode_outcome(r.u32()?)?,
            steps: r.u64()?,
            kinetic: r.f64()?,
            armed: r.bool()?,
        };
        let running = op.outcome == Outcome::Running;
        let k = op.steps;
        let phase_ok = match phase {
            Phase::Idle => {
                !running
                    || (op.operation == Operation::None && k == 0 && op.kinetic == 0.0 && !op.armed)
            }
            Phase::Pour => {
                running && op.operation == Operation::Pour && k < config.max_pour_steps && placed
            }
            Phase::Tap(tap) => {
                let n = tap.steps(dmd.derived.dt);
                running
                    && op.operation == Operation::Tap
                    && tap.valid().is_ok()
                    && (1..1 << 53).contains(&n)
                    && k < n
                    && placed
                    && taps >= 1
            }
            Phase::Path(n) => running && op.operation == Operation::Path && k < n && placed,
            Phase::Run(n) => running && op.operation == Operation::Run && k < n && placed,
        };
        let ok = particles == config.particles
            // The generator drops the stream's top bit: a value with it set was never written.
            && rng.1 < 1 << 127
            && floor.height.is_finite()
            && floor.velocity.is_finite()
            && steps <= COUNTER_LIMIT
            && taps <= COUNTER_LIMIT
            && k <= steps
            && op.kinetic.is_finite()
            && op.kinetic >= 0.0
            && (op.operation != Operation::None || (k == 0 && taps == 0))
            && phase_ok;
        if ok {
            Ok(Image {
                placed,
                seed,
                stream,
                rng,
                floor,
                steps,
                taps,
                phase,
                op,
            })
        } else {
            Err(Error::SnapshotCorrupt)
        }
    }
}

const NO_TAP: HalfSine = HalfSine {
    amplitude: 0.0,
    duration: 0.0,
    rest: 0.0,
};

fn phase_code(phase: Phase) -> (u32, u64, HalfSine) {
    match phase {
        Phase::Idle => (0, 0, NO_TAP),
        Phase::Pour => (1, 0, NO_TAP),
        Phase::Tap(tap) => (2, 0, tap),
        Phase::Path(n) => (3, n, NO_TAP),
        Phase::Run(n) => (4, n, NO_TAP),
    }
}

fn decode_phase(code: u32, count: u64, tap: HalfSine) -> Result<Phase, Error> {
    let no_tap =
        tap.amplitude.to_bits() == 0 && tap.duration.to_bits() == 0 && tap.rest.to_bits() == 0;
    match (code, count, no_tap) {
        (0, 0, true) => Ok(Phase::Idle),
        (1, 0, true) => Ok(Phase::Pour),
        (2, 0, _) => Ok(Phase::Tap(tap)),
        (3, n, true) if n > 0 => Ok(Phase::Path(n)),
        (4, n, true) if n > 0 => Ok(Phase::Run(n)),
        _ => Err(Error::SnapshotCorrupt),
    }
}

fn operation_code(operation: Operation) -> u32 {
    match operation {
        Operation::None => 0,
        Operation::Pour => 1,
        Operation::Tap => 2,
        Operation::Path => 3,
        Operation::Run => 4,
    }
}

fn decode_operation(code: u32) -> Result<Operation, Error> {
    match code {
        0 => Ok(Operation::None),
        1 => Ok(Operation::Pour),
        2 => Ok(Operation::Tap),
        3 => Ok(Operation::Path),
        4 => Ok(Operation::Run),
        _ => Err(Error::SnapshotCorrupt),
    }
}

fn outcome_code(outcome: Outcome) -> u32 {
    match outcome {
        Outcome::Running => 0,
        Outcome::Settled => 1,
        Outcome::Capped => 2,
        Outcome::Done => 3,
    }
}

fn decode_outcome(code: u32) -> Result<Outcome, Error> {
    match code {
        0 => Ok(Outcome::Running),
        1 => Ok(Outcome::Settled),
        2 => Ok(Outcome::Capped),
        3 => Ok(Outcome::Done),
        _ => Err(Error::SnapshotCorrupt),
    }
}

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;
    use crate::Storage;
    use std::vec;

    fn config() -> DmdConfig {
        DmdConfig {
            particles: 60,
            box_x: 4.0,
            box_z: 4.0,
            ..DmdConfig::default()
        }
    }

    /// Runs `f` on a simulation of 60 spheres poured and 40 steps into a tap (pair and floor
    /// contacts in use).
    fn with_dmd(f: impl FnOnce(&mut Dmd<'_>)) {
        let size = Dmd::storage_size(&config()).unwrap();
        let (mut floats, mut words) = (vec![0.0; size.floats], vec![0u32; size.words]);
        let storage = Storage {
            floats: &mut floats,
            words: &mut words,
        };
        let mut dmd = Dmd::new(&config(), storage).unwrap();
        dmd.pour().unwrap();
        dmd.begin_tap().unwrap();
        dmd.advance(40).unwrap();
        assert!(dmd.contacts.count.iter().any(|&c| c > 0));
        assert!(dmd.contacts.floor_on.contains(&1));
        f(&mut dmd);
    }

    /// The particle with the first pair contact, and that contact's slot.
    fn first_pair(d: &Dmd<'_>) -> (usize, usize) {
        let i = d.contacts.count.iter().position(|&c| c > 0).unwrap();
        (i, d.contacts.slots(i).start)
    }

    fn first_floor(d: &Dmd<'_>) -> usize {
        d.contacts.floor_on.iter().position(|&f| f == 1).unwrap()
    }

    /// Every part of the state, changed alone, changes the hash and the snapshot.
    #[test]
    fn each_part_changes_the_hash() {
        type Change = fn(&mut Dmd<'_>);
        let changes: [(&str, Change); 26] = [
            ("config", |d| d.config.friction = 0.3),
            ("placed", |d| d.placed = false),
            ("rng", |d| {
                d.rng.next_u64();
            }),
            ("floor height", |d| d.floor.height += 1e-12),
            ("floor velocity", |d| d.floor.velocity += 1e-12),
            ("steps", |d| d.steps += 1),
            ("taps", |d| d.taps += 1),
            ("phase", |d| d.phase = Phase::Run(5)),
            ("tap", |d| {
                if let Phase::Tap(t) = &mut d.phase {
                    t.rest *= 2.0;
                }
            }),
            ("operation", |d| d.op.operation = Operation::Run),
            ("outcome", |d| d.op.outcome = Outcome::Done),
            ("op steps", |d| d.op.steps += 1),
            ("kinetic", |d| d.op.kinetic += 1e-9),
            ("armed", |d| d.op.armed = !d.op.armed),
            ("x", |d| d.bodies.pos[7][0] += 1e-12),
            ("v", |d| d.bodies.vel[7][1] += 1e-12),
            ("omega", |d| d.bodies.omega[59][2] += 1e-12),
            ("force", |d| d.bodies.force[3][0] += 1e-12),
            ("torque", |d| d.bodies.torque[3][2] += 1e-12),
            ("count", |d| {
                let (i, _) = first_pair(d);
                d.contacts.count[i] -= 1;
            }),
            ("partner", |d| {
                let (_, k) = first_pair(d);
                d.contacts.partner[k] += 1;
            }),
            ("alpha_max", |d| {
                let (_, k) = first_pair(d);
                d.contacts.history[k][0] += 1e-12;
            }),
            ("tangential", |d| {
                let (_, k) = first_pair(d);
                d.contacts.history[k][2] += 1e-12;
            }),
            ("sign", |d| {
                let (_, k) = first_pair(d);
                d.contacts.history[k][6] = -d.contacts.history[k][6];
            }),
            ("floor flag", |d| {
                let i = first_floor(d);
                d.contacts.floor_on[i] = 0;
            }),
            ("floor history", |d| {
                let i = first_floor(d);
                d.contacts.floor[i][5] += 1e-9;
            }),
        ];
        with_dmd(|d| {
            // Each change starts from the same state, restored from a snapshot.
            let mut saved = vec![0u8; d.snapshot_size()];
            d.write_snapshot(&mut saved).unwrap();
            let before = d.state_hash();
            let config = d.config;
            for (label, change) in changes {
                d.config = config;
                d.read_snapshot(&saved).unwrap();
                assert_eq!(d.state_hash(), before);
                change(d);
                assert_ne!(d.state_hash(), before, "{label}");
                let mut b = vec![0u8; d.snapshot_size()];
                d.write_snapshot(&mut b).unwrap();
                assert_ne!(saved, b, "{label}");
            }
        });
    }

    /// Scratch, unused slots and the configured seed do not enter the hash.
    #[test]
    fn scratch_and_unused_parts_do_not() {
        with_dmd(|d| {
            let before = d.state_hash();
            d.config.seed ^= 1;
            d.config.stream ^= 1;
            d.bodies.next[3] = [9.0; 3];
            d.bodies.half[3] = [9.0; 6];
            d.bodies.sums[3] = [9.0; 6];
            d.neighbours.valid = false;
            d.columns.fill(7.0);
            // Slots past the last particle's contacts are unused.
            let n = d.contacts.count.len();
            let unused = d.contacts.slots(n - 1).end;
            assert!(unused < d.contacts.partner.len());
            d.contacts.partner[unused] = 12345;
            d.contacts.history[unused] = [5.0; 7];
            let off = d.contacts.floor_on.iter().position(|&f| f == 0).unwrap();
            d.contacts.floor[off] = [5.0; 7];
            assert_eq!(d.state_hash(), before);
        });
    }

    #[test]
    fn digest_covers_each_dynamic_field_but_not_the_seed() {
        let base = config();
        let d = Dmd::config_digest(&base);
        assert_eq!(
            Dmd::config_digest(&DmdConfig {
                seed: 5,
                stream: 6,
                ..base
            }),
            d
        );
        let mut tap = base.tap;
        tap.rest = 0.1;
        let mut measure = base.measure;
        measure.contact_tolerance = 0.01;
        let others = [
            DmdConfig {
                particles: 61,
                ..base
            },
            DmdConfig {
                restitution: 0.8,
                ..base
            },
            DmdConfig {
                pour_friction: 0.5,
                ..base
            },
            DmdConfig {
                contact_capacity: 12,
                ..base
            },
            DmdConfig { tap, ..base },
            DmdConfig { measure, ..base },
        ];
        for c in others {
            assert_ne!(Dmd::config_digest(&c), d, "{c:?}");
        }
    }
}
