//! Deterministic replay of a Monte Carlo simulation: the state hash and snapshots.
//!
//! The state is everything that determines future results: the configuration (as a digest, plus
//! the seed and stream it started from), the placed count and the placed centers, δ, the phase
//! (idle, placing with its attempts, settling), the settle record, the global counters and the
//! random stream. The slot cells, the measure grid and the scratch arrays are derived or scratch:
//! they are neither hashed nor written, and reading a snapshot rebuilds the slot cells from the
//! centers (slot order inside a cell never affects a result).
//!
//! The byte layout is documented on [`Mc::write_snapshot`], the hash order on [`Mc::state_hash`].

use super::{LateralAmplitude, Mc, McConfig, Operation, Outcome, Phase, Settle, SettleRule};
use crate::measure::MeasureConfig;
use crate::rng::Rng;
use crate::snapshot::{self, Fnv64, Reader, Sink, Writer, ENGINE_MC};
use crate::Error;

/// Bytes of the MC payload before the centers.
const FIXED_PAYLOAD: usize = 164;
/// Bytes per center.
const CENTER: usize = 24;
/// Counters are refused above this, so no restored counter can overflow in any feasible run.
const COUNTER_LIMIT: u64 = 1 << 62;

impl Mc<'_> {
    /// A digest (FNV-1a 64) of every configuration field that changes the dynamics: all fields
    /// of [`McConfig`] in declaration order except `seed` and `stream` (a snapshot carries the
    /// random stream's own state). A snapshot can be read only into a simulation whose
    /// configuration has the same digest.
    pub fn config_digest(config: &McConfig) -> u64 {
        // Destructured without `..`: a new field fails to compile until it is placed here.
        let McConfig {
            particles,
            box_x,
            box_z,
            beta,
            gravity,
            delta_pour,
            delta_tap,
            delta_min,
            adapt,
            adapt_interval,
            adapt_factor,
            sample_interval,
            scale_intervals,
            reference_particles,
            rule,
            fraction_tolerance,
            height_tolerance,
            passes,
            max_trials,
            pour_fraction,
            pour_attempts,
            lateral_amplitude,
            ceiling,
            grid_height,
            cell_capacity,
            measure,
            seed: _,
            stream: _,
        } = *config;
        let MeasureConfig {
            slab_margin,
            contact_tolerance,
        } = measure;
        let mut h = Fnv64::new();
        h.u32(particles)
            .f64(box_x)
            .f64(box_z)
            .f64(beta)
            .f64(gravity)
            .f64(delta_pour)
            .f64(delta_tap)
            .f64(delta_min)
            .bool(adapt)
            .u64(adapt_interval)
            .f64(adapt_factor)
            .u64(sample_interval)
            .bool(scale_intervals)
            .u32(reference_particles)
            .u32(rule_code(rule))
            .f64(fraction_tolerance)
            .f64(height_tolerance)
            .u32(passes)
            .u64(max_trials)
            .f64(pour_fraction)
            .u32(pour_attempts)
            .u32(lateral_code(lateral_amplitude))
            .f64(ceiling)
            .f64(grid_height)
            .u32(cell_capacity)
            .f64(slab_margin)
            .f64(contact_tolerance);
        h.finish()
    }

    /// FNV-1a 64 of the whole state: equal hashes mean (up to hash collisions) equal futures.
    ///
    /// Fed through [`crate::snapshot::Fnv64`] (little-endian, floats canonicalized: −0.0 as +0.0),
    /// in this order: the engine tag (`u32` 1), the configuration digest (`u64`), N and placed
    /// (`u32`), the placed centers (x, y, z of particle 0, 1, …, `f64`), δ, the phase tag (`u32`)
    /// and attempts (`u64`), the settle record in the payload order of [`Mc::write_snapshot`],
    /// the four global counters (`u64`), and the RNG state and stream (`u128`). Unused capacity
    /// (centers past `placed`) is skipped. The configured seed and stream are not hashed: the
    /// RNG's own state carries everything they still decide.
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv64::new();
        h.u32(ENGINE_MC)
            .u64(Self::config_digest(&self.config))
            .u32(self.config.particles)
            .u32(self.placed);
        for p in self.positions() {
            h.f64(p[0]).f64(p[1]).f64(p[2]);
        }
        self.feed_operation(&mut h);
        let (state, stream) = self.rng.raw();
        h.u128(state).u128(stream);
        h.finish()
    }

    /// Bytes [`Mc::write_snapshot`] writes for the current state: `204 + 24 × placed`.
    pub fn snapshot_size(&self) -> usize {
        snapshot::snapshot_len(FIXED_PAYLOAD + CENTER * self.placed as usize)
    }

    /// The largest snapshot of `config` (all N placed): a buffer this long holds any snapshot of
    /// the simulation, so a firmware host can size it at build time.
    ///
    /// # Errors
    /// The configuration's validation errors; [`Error::Capacity`] if the size does not fit in a
    /// `usize` (only on 32-bit targets).
    pub fn max_snapshot_size(config: &McConfig) -> Result<usize, Error> {
        config.derive()?;
        CENTER
            .checked_mul(config.particles as usize)
            .and_then(|centers| centers.checked_add(snapshot::snapshot_len(FIXED_PAYLOAD)))
            .ok_or(Error::Capacity)
    }

    /// Writes a snapshot of the whole state into the start of `out` and returns its length,
    /// [`Mc::snapshot_size`]. Works at any time, also in the middle of a pour or a settle.
    ///
    /// # Layout
    ///
    /// The payload (engine tag 1, format version 1) inside the header and checksum described in
    /// [`crate::snapshot`]; offsets are from the payload's start (add 32 for the whole snapshot).
    /// Little-endian, floats as exact bits; the header's configuration digest is
    /// [`Mc::config_digest`].
    ///
    /// | offset | size   | field                                                                |
    /// |-------:|-------:|----------------------------------------------------------------------|
    /// | 0      | 4      | N (`particles`), `u32`                                               |
    /// | 4      | 4      | placed, `u32`                                                        |
    /// | 8      | 8      | configured seed, `u64`                                               |
    /// | 16     | 8      | configured stream, `u64`                                             |
    /// | 24     | 16     | RNG state, `u128`                                                    |
    /// | 40     | 16     | RNG stream, `u128`                                                   |
    /// | 56     | 8      | δ, `f64`                                                             |
    /// | 64     | 4      | phase: 0 idle, 1 placing, 2 settling, `u32`                          |
    /// | 68     | 8      | placement attempts (0 unless placing), `u64`                         |
    /// | 76     | 4      | settle operation: 0 none, 1 pour, 2 tap, `u32`                       |
    /// | 80     | 4      | settle outcome: 0 running, 1 converged, 2 capped, 3 frozen, 4 placement failed |
    /// | 84     | 8      | settle trials, `u64`                                                 |
    /// | 92     | 8      | settle accepted, `u64`                                               |
    /// | 100    | 8      | settle accepted in the current adaptation window, `u64`              |
    /// | 108    | 4      | settle samples, `u32`                                                |
    /// | 112    | 4      | settle consecutive passing samples, `u32`                            |
    /// | 116    | 8      | last sampled bulk fraction, `f64`                                    |
    /// | 124    | 8      | last sampled mean height, `f64`                                      |
    /// | 132    | 8      | trials since creation, `u64`                                         |
    /// | 140    | 8      | accepted since creation, `u64`                                       |
    /// | 148    | 8      | taps since the last pour, `u64`                                      |
    /// | 156    | 8      | samples since creation, `u64`                                        |
    /// | 164    | 24 × placed | centers x, y, z of particles 0 .. placed, `f64`                 |
    ///
    /// A whole snapshot is therefore `204 + 24 × placed` bytes.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `out` is shorter than [`Mc::snapshot_size`]; nothing is
    /// written then.
    pub fn write_snapshot(&self, out: &mut [u8]) -> Result<usize, Error> {
        let payload = FIXED_PAYLOAD + CENTER * self.placed as usize;
        let digest = Self::config_digest(&self.config);
        snapshot::write(out, ENGINE_MC, digest, payload, |w| self.write_payload(w))
    }

    /// Replaces the whole state with the one in `bytes`, written by [`Mc::write_snapshot`] under a
    /// configuration with the same [`Mc::config_digest`]; an operation in progress in the snapshot
    /// continues on the next [`Mc::advance`] exactly as it would have. The configuration's `seed`
    /// and `stream` are set to the snapshot's. Allowed at any time, also while this simulation is
    /// busy (its operation is replaced).
    ///
    /// Everything is validated before anything changes: the header and checksum (see
    /// [`crate::snapshot`]), then every value: N, placed ≤ N, known phase, operation and outcome
    /// codes that fit together, counters that fit together, δ finite in `[0, max(δ_pour, δ_tap)]`,
    /// finite samples, and centers finite, inside the box, without overlap and within cell
    /// capacity.
    ///
    /// # Errors
    /// [`Error::SnapshotTruncated`], [`Error::SnapshotVersion`], [`Error::SnapshotIncompatible`]
    /// (another engine or configuration), [`Error::SnapshotCorrupt`] (damaged or any value out of
    /// range). The simulation is unchanged on error.
    pub fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let mut r = snapshot::open(bytes, ENGINE_MC, Self::config_digest(&self.config))?;
        let image = Image::decode(&mut r, self)?;
        let centers = r.take(CENTER * image.placed as usize)?;
        r.finish()?;
        let centers = centers.as_chunks::<CENTER>().0;
        let (world, top) = (self.derived.world, self.derived.top);
        if !centers.iter().all(|c| {
            let p = decode_center(c);
            world.contains(&p) && p[1] <= top
        }) {
            return Err(Error::SnapshotCorrupt);
        }
        // The slot cells are derived state: fill them with the new centers, checking overlap
        // and capacity on the way, and rebuild them from the old centers if that fails.
        self.cells.clear();
        for (i, c) in centers.iter().enumerate() {
            let p = decode_center(c);
            if self.cells.overlaps(i, &p) || self.cells.insert(i, p).is_err() {
                self.rebuild_cells();
                return Err(Error::SnapshotCorrupt);
            }
        }
        for (p, c) in self.positions.iter_mut().zip(centers) {
            *p = decode_center(c);
        }
        // The neighbour lists belong to the old positions.
        self.lists.invalidate();
        self.config.seed = image.seed;
        self.config.stream = image.stream;
        self.rng = Rng::from_raw(image.rng.0, image.rng.1);
        self.placed = image.placed;
        self.delta = image.delta;
        self.phase = image.phase;
        self.settle = image.settle;
        self.trials = image.trials;
        self.accepted = image.accepted;
        self.taps = image.taps;
        self.samples = image.samples;
        Ok(())
    }

    fn write_payload(&self, w: &mut Writer<'_>) {
        let (state, stream) = self.rng.raw();
        w.u32(self.config.particles)
            .u32(self.placed)
            .u64(self.config.seed)
            .u64(self.config.stream)
            .u128(state)
            .u128(stream);
        self.feed_operation(w);
        for p in self.positions() {
            w.f64(p[0]).f64(p[1]).f64(p[2]);
        }
    }
}

impl Mc<'_> {
    /// δ, the phase and the settle record and global counters, in the order the snapshot and
    /// the hash share (payload offsets 56 .. 164).
    fn feed_operation(&self, out: &mut impl Sink) {
        let (phase, attempts) = phase_code(self.phase);
        let s = &self.settle;
        out.f64(self.delta)
            .u32(phase)
            .u64(attempts)
            .u32(operation_code(s.operation))
            .u32(outcome_code(s.outcome))
            .u64(s.trials)
            .u64(s.accepted)
            .u64(s.window_accepted)
            .u32(s.samples)
            .u32(s.passes)
            .f64(s.fraction)
            .f64(s.height)
            .u64(self.trials)
            .u64(self.accepted)
            .u64(self.taps)
            .u64(self.samples);
    }
}

/// The decoded fixed part of a payload, validated against the target's configuration.
struct Image {
    placed: u32,
    seed: u64,
    stream: u64,
    rng: (u128, u128),
    delta: f64,
    phase: Phase,
    settle: Settle,
    trials: u64,
    accepted: u64,
    taps: u64,
    samples: u64,
}

impl Image {
    fn decode(r: &mut Reader<'_>, mc: &Mc<'_>) -> Result<Image, Error> {
        let config = &mc.config;
        let n = config.particles;
        let particles = r.u32()?;
        let placed = r.u32()?;
        let seed = r.u64()?;
        let stream = r.u64()?;
        let rng = (r.u128()?, r.u128()?);
        let delta = r.f64()?;
        let phase = decode_phase(r.u32()?, r.u64()?)?;
        let settle = Settle {
            operation: decode_operation(r.u32()?)?,
            outcome: decode_outcome(r.u32()?)?,
            trials: r.u64()?,
            accepted: r.u64()?,
            window_accepted: r.u64()?,
            samples: r.u32()?,
            passes: r.u32()?,
            fraction: r.f64()?,
            height: r.f64()?,
        };
        let image = Image {
            placed,
            seed,
            stream,
            rng,
            delta,
            phase,
            settle,
            trials: r.u64()?,
            accepted: r.u64()?,
            taps: r.u64()?,
            samples: r.u64()?,
        };
        let s = &image.settle;
        let running = s.outcome == Outcome::Running;
        let phase_ok = match image.phase {
            Phase::Idle => !running || *s == Settle::NONE,
            Phase::Placing { attempts } => {
                running
                    && s.operation == Operation::Pour
                    && placed < n
                    && attempts <= u64::from(config.pour_attempts) * u64::from(n)
            }
            Phase::Settling => running && s.operation != Operation::None && placed == n,
        };
        let max_delta = config.delta_pour.max(config.delta_tap);
        let ok = particles == n
            && placed <= n
            // The generator drops the stream's top bit: a value with it set was never written.
            && image.rng.1 < 1 << 127
            && image.delta.is_finite()
            && image.delta >= 0.0
            && image.delta <= max_delta
            && phase_ok
            && s.trials <= config.max_trials
            && s.accepted <= s.trials
            && s.window_accepted <= s.accepted
            && (!config.adapt || s.window_accepted <= mc.derived.adapt_every)
            && u64::from(s.samples) <= s.trials / mc.derived.sample_every + 1
            && s.passes <= s.samples
            && s.passes <= config.passes
            && s.fraction.is_finite()
            && s.height.is_finite()
            && image.trials <= COUNTER_LIMIT
            && image.accepted <= image.trials
            && image.taps <= COUNTER_LIMIT
            && image.samples <= COUNTER_LIMIT
            && s.trials <= image.trials
            && s.accepted <= image.accepted
            && u64::from(s.samples) <= image.samples;
        if ok {
            Ok(image)
        } else {
            Err(Error::SnapshotCorrupt)
        }
    }
}

fn decode_center(c: &[u8; CENTER]) -> [f64; 3] {
    let words = c.as_chunks::<8>().0;
    core::array::from_fn(|k| f64::from_le_bytes(words[k]))
}

fn rule_code(rule: SettleRule) -> u32 {
    match rule {
        SettleRule::FractionAndHeight => 0,
        SettleRule::FractionOnly => 1,
    }
}

fn lateral_code(amplitude: LateralAmplitude) -> u32 {
    match amplitude {
        LateralAmplitude::Uniform => 0,
        LateralAmplitude::HeightProportional => 1,
    }
}

fn phase_code(phase: Phase) -> (u32, u64) {
    match phase {
        Phase::Idle => (0, 0),
        Phase::Placing { attempts } => (1, attempts),
        Phase::Settling => (2, 0),
    }
}

fn decode_phase(code: u32, attempts: u64) -> Result<Phase, Error> {
    match (code, attempts) {
        (0, 0) => Ok(Phase::Idle),
        (1, attempts) => Ok(Phase::Placing { attempts }),
        (2, 0) => Ok(Phase::Settling),
        _ => Err(Error::SnapshotCorrupt),
    }
}

fn operation_code(operation: Operation) -> u32 {
    match operation {
        Operation::None => 0,
        Operation::Pour => 1,
        Operation::Tap => 2,
        Operation::Settle => 3,
    }
}

fn decode_operation(code: u32) -> Result<Operation, Error> {
    match code {
        0 => Ok(Operation::None),
        1 => Ok(Operation::Pour),
        2 => Ok(Operation::Tap),
        3 => Ok(Operation::Settle),
        _ => Err(Error::SnapshotCorrupt),
    }
}

fn outcome_code(outcome: Outcome) -> u32 {
    match outcome {
        Outcome::Running => 0,
        Outcome::Converged => 1,
        Outcome::Capped => 2,
        Outcome::Frozen => 3,
        Outcome::PlacementFailed => 4,
        Outcome::Cancelled => 5,
    }
}

fn decode_outcome(code: u32) -> Result<Outcome, Error> {
    match code {
        0 => Ok(Outcome::Running),
        1 => Ok(Outcome::Converged),
        2 => Ok(Outcome::Capped),
        3 => Ok(Outcome::Frozen),
        4 => Ok(Outcome::PlacementFailed),
        5 => Ok(Outcome::Cancelled),
        _ => Err(Error::SnapshotCorrupt),
    }
}

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;
    use crate::mc::Tap;
    use crate::Storage;
    use std::vec;

    fn config() -> McConfig {
        McConfig {
            particles: 60,
            box_x: 4.0,
            box_z: 4.0,
            seed: 11,
            ..McConfig::default()
        }
    }

    /// Runs `f` on a simulation of 60 spheres stopped in the middle of a tap's settle.
    fn with_mc(f: impl FnOnce(&mut Mc<'_>)) {
        let size = Mc::storage_size(&config()).unwrap();
        let (mut floats, mut words) = (vec![0.0; size.floats], vec![0u32; size.words]);
        let storage = Storage {
            floats: &mut floats,
            words: &mut words,
        };
        let mut mc = Mc::new(&config(), storage).unwrap();
        mc.pour().unwrap();
        mc.begin_tap(Tap::Lift { gamma: 0.25 }).unwrap();
        mc.advance(mc.sample_every() + 100).unwrap();
        f(&mut mc);
    }

    /// Every part of the state, changed alone, changes the hash.
    #[test]
    fn each_part_changes_the_hash() {
        type Change = fn(&mut Mc<'_>);
        let changes: [(&str, Change); 21] = [
            ("config", |m| m.config.beta = 9.0),
            ("placed", |m| m.placed -= 1),
            ("x", |m| m.positions[7][0] += 1e-12),
            ("y", |m| m.positions[7][1] += 1e-12),
            ("z", |m| m.positions[59][2] += 1e-12),
            ("delta", |m| m.delta *= 0.5),
            ("phase", |m| m.phase = Phase::Idle),
            ("operation", |m| m.settle.operation = Operation::Pour),
            ("outcome", |m| m.settle.outcome = Outcome::Capped),
            ("settle trials", |m| m.settle.trials += 1),
            ("settle accepted", |m| m.settle.accepted += 1),
            ("window", |m| m.settle.window_accepted += 1),
            ("samples", |m| m.settle.samples += 1),
            ("passes", |m| m.settle.passes += 1),
            ("fraction", |m| m.settle.fraction += 1e-9),
            ("height", |m| m.settle.height += 1e-9),
            ("trials", |m| m.trials += 1),
            ("accepted", |m| m.accepted += 1),
            ("taps", |m| m.taps += 1),
            ("global samples", |m| m.samples += 1),
            ("rng", |m| {
                m.rng.next_u64();
            }),
        ];
        for (label, change) in changes {
            with_mc(|mc| {
                let before = mc.state_hash();
                change(mc);
                assert_ne!(mc.state_hash(), before, "{label}");
            });
        }
        with_mc(|mc| {
            let before = mc.state_hash();
            let (state, stream) = mc.rng.raw();
            mc.rng = Rng::from_raw(state, stream ^ 1);
            assert_ne!(mc.state_hash(), before, "rng stream");
            mc.phase = Phase::Placing { attempts: 3 };
            let before = mc.state_hash();
            mc.phase = Phase::Placing { attempts: 4 };
            assert_ne!(mc.state_hash(), before, "attempts");
        });
    }

    /// What does not decide the future does not enter the hash: unused capacity, the configured
    /// seed, the sign of a zero.
    #[test]
    fn derived_and_unused_parts_do_not() {
        with_mc(|mc| {
            let before = mc.state_hash();
            mc.config.seed ^= 1;
            mc.config.stream ^= 1;
            mc.grid.build(&mc.positions[..10]).unwrap();
            mc.columns.fill(7.0);
            assert_eq!(mc.state_hash(), before);
            mc.placed -= 1;
            let h = mc.state_hash();
            mc.positions[59] = [1.0, 2.0, 3.0];
            assert_eq!(mc.state_hash(), h, "unused capacity hashed");
            mc.settle.fraction = 0.0;
            let h = mc.state_hash();
            mc.settle.fraction = -0.0;
            assert_eq!(mc.state_hash(), h, "−0.0 hashed apart from +0.0");
        });
    }

    #[test]
    fn digest_covers_each_dynamic_field_but_not_the_seed() {
        let base = config();
        let d = Mc::config_digest(&base);
        assert_eq!(
            Mc::config_digest(&McConfig {
                seed: 5,
                stream: 6,
                ..base
            }),
            d
        );
        let mut measure = base.measure;
        measure.slab_margin = 1.0;
        let others = [
            McConfig {
                particles: 61,
                ..base
            },
            McConfig {
                adapt: false,
                ..base
            },
            McConfig {
                rule: SettleRule::FractionOnly,
                ..base
            },
            McConfig {
                lateral_amplitude: LateralAmplitude::HeightProportional,
                ..base
            },
            McConfig {
                cell_capacity: 99,
                ..base
            },
            McConfig { measure, ..base },
        ];
        for c in others {
            assert_ne!(Mc::config_digest(&c), d, "{c:?}");
        }
    }
}
