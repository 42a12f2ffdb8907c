//! A model-based random-sequence test ("fuzz", on the stable toolchain) of every C call of both
//! engines: long seeded sequences of valid, invalid and out-of-order calls — snapshots restored
//! into other simulations (compatible or not, intact, truncated, corrupted or re-sealed), cancels
//! in the middle of operations, callbacks that refuse or call back in, extreme but finite values.
//! After every call it asserts that
//!
//! - a refused call changed nothing (the state hash of its simulation, and of every other one),
//!   except the documented partial progress of an advance (`TAPSIM_ERR_CAPACITY`, a callback's
//!   refusal after some steps), and wrote no output it was given;
//! - every state satisfies the invariants: finite, inside the box (0 ≤ x, z < L), MC above the
//!   floor and without overlap, DMD inside `tapsim_dmd_get_limits` unless the dynamics took it
//!   out (then the writer and the next step refuse it with `TAPSIM_ERR_OUT_OF_RANGE`);
//! - every new state round-trips through its own snapshot (written, read into a mirror
//!   simulation of the same configuration, same hash).
//!
//! `cargo test --test capi_fuzz` runs a short sequence (seconds). The long one (10⁶ calls) is
//! ignored by default; run it with
//! `cargo test --release --test capi_fuzz -- --ignored --nocapture` (it prints calls per second,
//! and `TAPSIM_FUZZ_CALLS` / `TAPSIM_FUZZ_SEED` set its length and seed). Measured: 10⁶ calls
//! (seed 20261216) in 105 s on a shared 2-core machine, 9.5 × 10³ calls/s, no failure; 65 states
//! carried out of the DMD limits by the dynamics, each refused by the writer and the next step.
//! CI runs 3000 calls of it under valgrind (`.ci/capi.sh`, ≈ 16 s).

use core::ffi::c_void;
use core::mem::MaybeUninit;
use core::ptr::null_mut;

use tapsim::dmd::*;
use tapsim::mc::*;
use tapsim::*;
use tapsim_kernel::snapshot::{fnv1a64, CHECKSUM_LEN, HEADER_LEN};

/// splitmix64: the test's own seeded stream.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn chance(&mut self, one_in: u64) -> bool {
        self.below(one_in) == 0
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len() as u64) as usize]
    }
    /// An extreme but (mostly) finite value, or a special one.
    fn extreme(&mut self) -> f64 {
        self.pick(&[
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            5e-324,
            f64::MIN_POSITIVE,
            1e300,
            -1e300,
            f64::MAX,
            -f64::MAX,
            1e15,
            -1e15,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1.0,
            -1.0,
        ])
    }
    /// A budget: mostly small, sometimes 0 or unbounded.
    fn budget(&mut self) -> u64 {
        match self.below(10) {
            0 => 0,
            1 => u64::MAX,
            2 => 1,
            _ => 1 + self.below(400),
        }
    }
}

const MC_N: usize = 16;
const DMD_N: usize = 8;

fn mc_config(variant: u32) -> tapsim_mc_config {
    let mut c = tapsim_mc_config_default();
    c.particles = MC_N as u32;
    c.box_x = 4.0;
    c.box_z = 4.0;
    c.max_trials = 20_000;
    if variant == 1 {
        c.beta = 5.0;
    }
    c
}

fn dmd_config(variant: u32) -> tapsim_dmd_config {
    let mut c = tapsim_dmd_config_default();
    c.particles = DMD_N as u32;
    c.box_x = 4.0;
    c.box_z = 4.0;
    // A short tap (≈ 360 steps) and a short pour keep each call cheap.
    c.tap_duration = 2e-3;
    c.tap_rest = 1e-3;
    c.tap_amplitude = 2e-4;
    c.max_pour_steps = 2_000;
    if variant == 1 {
        c.friction = 0.3;
    }
    c
}

/// A simulation of either engine, with its configuration variant and a mirror of the same
/// configuration for round trips.
#[derive(Clone, Copy)]
enum Sim {
    Mc(*mut tapsim_mc),
    Dmd(*mut tapsim_dmd),
}

fn hash(sim: Sim) -> u64 {
    let mut h = 0;
    let status = unsafe {
        match sim {
            Sim::Mc(s) => tapsim_mc_state_hash(s, &mut h),
            Sim::Dmd(s) => tapsim_dmd_state_hash(s, &mut h),
        }
    };
    assert_eq!(status, TAPSIM_OK);
    h
}

fn create(sim: Sim, variant: u32) -> Sim {
    unsafe {
        match sim {
            Sim::Mc(_) => {
                let mut s = null_mut();
                let mut c = mc_config(variant);
                c.seed = 7 + u64::from(variant);
                assert_eq!(tapsim_mc_create(&c, &mut s), TAPSIM_OK);
                Sim::Mc(s)
            }
            Sim::Dmd(_) => {
                let mut s = null_mut();
                assert_eq!(tapsim_dmd_create(&dmd_config(variant), &mut s), TAPSIM_OK);
                Sim::Dmd(s)
            }
        }
    }
}

fn destroy(sim: Sim) {
    let status = unsafe {
        match sim {
            Sim::Mc(s) => tapsim_mc_destroy(s),
            Sim::Dmd(s) => tapsim_dmd_destroy(s),
        }
    };
    assert_eq!(status, TAPSIM_OK);
}

/// Writes the snapshot of `sim`, or the status refusing it.
fn write_snapshot(sim: Sim) -> Result<Vec<u8>, tapsim_status> {
    let mut size = 0;
    let mut written = 0;
    unsafe {
        let status = match sim {
            Sim::Mc(s) => tapsim_mc_snapshot_size(s, &mut size),
            Sim::Dmd(s) => tapsim_dmd_snapshot_size(s, &mut size),
        };
        assert_eq!(status, TAPSIM_OK);
        let mut out = vec![0u8; size];
        let status = match sim {
            Sim::Mc(s) => tapsim_mc_snapshot_write(s, out.as_mut_ptr(), size, &mut written),
            Sim::Dmd(s) => tapsim_dmd_snapshot_write(s, out.as_mut_ptr(), size, &mut written),
        };
        if status == TAPSIM_OK {
            assert_eq!(written, size);
            Ok(out)
        } else {
            Err(status)
        }
    }
}

fn read_snapshot(sim: Sim, bytes: &[u8]) -> tapsim_status {
    unsafe {
        match sim {
            Sim::Mc(s) => tapsim_mc_snapshot_read(s, bytes.as_ptr(), bytes.len()),
            Sim::Dmd(s) => tapsim_dmd_snapshot_read(s, bytes.as_ptr(), bytes.len()),
        }
    }
}

/// The DMD vectors `which` of `sim`.
fn dmd_vectors(sim: *mut tapsim_dmd, which: u32) -> Vec<f64> {
    let mut out = vec![0.0; 3 * DMD_N];
    let mut written = 0;
    let status =
        unsafe { tapsim_dmd_get_vectors(sim, which, out.as_mut_ptr(), out.len(), &mut written) };
    assert_eq!(status, TAPSIM_OK);
    out
}

fn mc_positions(sim: *mut tapsim_mc) -> Vec<f64> {
    let mut out = vec![0.0; 3 * MC_N];
    let mut written = 0;
    let status = unsafe { tapsim_mc_positions(sim, out.as_mut_ptr(), out.len(), &mut written) };
    assert_eq!(status, TAPSIM_OK);
    out.truncate(written);
    out
}

fn dmd_limits(sim: *mut tapsim_dmd) -> tapsim_dmd_limits {
    let mut l = MaybeUninit::uninit();
    unsafe {
        assert_eq!(tapsim_dmd_get_limits(sim, l.as_mut_ptr()), TAPSIM_OK);
        l.assume_init()
    }
}

/// Whether the DMD state is inside its limits, as the test sees it.
fn dmd_in_range(sim: *mut tapsim_dmd) -> bool {
    let l = dmd_limits(sim);
    let norm2 = |v: &[f64]| v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let mut m = MaybeUninit::<tapsim_dmd_measures>::uninit();
    let floor_ok = match unsafe { tapsim_dmd_measure(sim, m.as_mut_ptr()) } {
        TAPSIM_OK => {
            let m = unsafe { m.assume_init() };
            m.floor_height.abs() <= l.height && m.floor_velocity.abs() <= l.speed
        }
        _ => true, // nothing placed: the floor is at rest at 0
    };
    floor_ok
        && dmd_vectors(sim, TAPSIM_DMD_POSITIONS)
            .chunks(3)
            .all(|p| p[1].abs() <= l.height)
        && dmd_vectors(sim, TAPSIM_DMD_VELOCITIES)
            .chunks(3)
            .all(|v| norm2(v) <= l.speed * l.speed)
        && dmd_vectors(sim, TAPSIM_DMD_ANGULAR_VELOCITIES)
            .chunks(3)
            .all(|w| norm2(w) <= l.spin * l.spin)
}

/// The invariants every state satisfies.
fn check_invariants(sim: Sim, variant: u32, context: &str) {
    match sim {
        Sim::Mc(s) => {
            let side = mc_config(variant).box_x;
            let p = mc_positions(s);
            for c in p.chunks(3) {
                assert!(c.iter().all(|x| x.is_finite()), "{context}: {c:?}");
                assert!(
                    (0.0..side).contains(&c[0]) && (0.0..side).contains(&c[2]),
                    "{context}: {c:?}"
                );
                assert!(c[1] >= 0.5 && c[1] <= 1_048_576.0, "{context}: {c:?}");
            }
            let image = |d: f64| {
                let d = d.abs();
                d.min(side - d)
            };
            for (i, a) in p.chunks(3).enumerate() {
                for b in p.chunks(3).skip(i + 1) {
                    let (dx, dy, dz) = (image(a[0] - b[0]), a[1] - b[1], image(a[2] - b[2]));
                    let r2 = dx * dx + dy * dy + dz * dz;
                    assert!(r2 >= 1.0 - 1e-9, "{context}: overlap {a:?} {b:?} ({r2})");
                }
            }
        }
        Sim::Dmd(s) => {
            let c = dmd_config(variant);
            let side = c.box_x * c.diameter;
            for p in dmd_vectors(s, TAPSIM_DMD_POSITIONS).chunks(3) {
                assert!(p.iter().all(|x| x.is_finite()), "{context}: {p:?}");
                assert!(
                    (0.0..side).contains(&p[0]) && (0.0..side).contains(&p[2]),
                    "{context}: {p:?}"
                );
            }
            for which in [
                TAPSIM_DMD_VELOCITIES,
                TAPSIM_DMD_ANGULAR_VELOCITIES,
                TAPSIM_DMD_FORCES,
            ] {
                let v = dmd_vectors(s, which);
                assert!(
                    v.iter().all(|x| x.is_finite()),
                    "{context}: vectors {which} {v:?}, positions {:?}",
                    dmd_vectors(s, TAPSIM_DMD_POSITIONS)
                );
            }
        }
    }
}

/// What a fuzzed floor callback does.
struct FloorUser {
    mode: u32,
    value: f64,
    refuse_at: u64,
    sim: *mut tapsim_dmd,
}

unsafe extern "C" fn fuzz_floor(user: *mut c_void, step: u64, y: *mut f64, ydot: *mut f64) -> i32 {
    let u = unsafe { &mut *user.cast::<FloorUser>() };
    unsafe {
        match u.mode {
            0 => {
                *y = 0.0;
                *ydot = 0.0;
            }
            1 => {
                // A small wobble.
                *y = u.value * (step % 7) as f64;
                *ydot = u.value;
            }
            2 => {
                *y = u.value;
                *ydot = -u.value;
            }
            3 => {
                if step >= u.refuse_at {
                    return 1;
                }
                *y = 0.0;
                *ydot = 0.0;
            }
            4 => {
                // Calls back into its own simulation: refused, changes nothing.
                let mut h = 0;
                assert_eq!(tapsim_dmd_state_hash(u.sim, &mut h), TAPSIM_ERR_REENTRANT);
                assert_eq!(tapsim_dmd_cancel(u.sim), TAPSIM_ERR_REENTRANT);
                assert_eq!(tapsim_dmd_destroy(u.sim), TAPSIM_ERR_REENTRANT);
                *y = 0.0;
                *ydot = 0.0;
            }
            _ => {} // leaves both outputs unwritten
        }
    }
    0
}

/// A sentinel progress: a refused call must leave it as it was.
fn sentinel<T>() -> MaybeUninit<T> {
    let mut p = MaybeUninit::<T>::uninit();
    unsafe {
        p.as_mut_ptr()
            .cast::<u8>()
            .write_bytes(0xA5, size_of::<T>())
    };
    p
}

fn untouched<T>(p: &MaybeUninit<T>) -> bool {
    let bytes = unsafe { core::slice::from_raw_parts(p.as_ptr().cast::<u8>(), size_of::<T>()) };
    bytes.iter().all(|&b| b == 0xA5)
}

/// Whether `status` from operation `op` may leave the simulation changed (documented partial
/// progress).
fn partial(op: &str, status: tapsim_status) -> bool {
    match op {
        "mc advance" | "mc pour" | "mc tap" | "mc settle" | "dmd advance" | "dmd pour"
        | "dmd tap" | "dmd path table" => status == TAPSIM_ERR_CAPACITY,
        "dmd path callback" => matches!(
            status,
            TAPSIM_ERR_CAPACITY
                | TAPSIM_ERR_CALLBACK
                | TAPSIM_ERR_NOT_FINITE
                | TAPSIM_ERR_OUT_OF_RANGE
        ),
        _ => false,
    }
}

struct Fuzz {
    rng: Rng,
    /// Simulations under test: (simulation, configuration variant).
    sims: Vec<(Sim, u32)>,
    /// One mirror per engine and variant, for round trips.
    mirrors: Vec<(Sim, u32)>,
    /// Recent snapshots of either engine.
    store: Vec<Vec<u8>>,
    calls: u64,
    refused: u64,
    round_trips: u64,
    out_of_range: u64,
    /// Per call name: (accepted, refused).
    tally: std::collections::BTreeMap<&'static str, (u64, u64)>,
}

impl Fuzz {
    fn new(seed: u64) -> Fuzz {
        let mut sims = Vec::new();
        let mut mirrors = Vec::new();
        for variant in [0, 0, 1] {
            sims.push((create(Sim::Mc(null_mut()), variant), variant));
            sims.push((create(Sim::Dmd(null_mut()), variant), variant));
        }
        for variant in [0, 1] {
            mirrors.push((create(Sim::Mc(null_mut()), variant), variant));
            mirrors.push((create(Sim::Dmd(null_mut()), variant), variant));
        }
        Fuzz {
            rng: Rng(seed),
            sims,
            mirrors,
            store: Vec::new(),
            calls: 0,
            refused: 0,
            round_trips: 0,
            out_of_range: 0,
            tally: Default::default(),
        }
    }

    fn mirror(&self, sim: Sim, variant: u32) -> Sim {
        let same = |m: &Sim| {
            matches!(
                (m, sim),
                (Sim::Mc(_), Sim::Mc(_)) | (Sim::Dmd(_), Sim::Dmd(_))
            )
        };
        self.mirrors
            .iter()
            .find(|(m, v)| *v == variant && same(m))
            .map(|&(m, _)| m)
            .expect("a mirror per engine and variant")
    }

    /// A snapshot to read: from the store (any engine), maybe damaged.
    fn some_snapshot(&mut self) -> Vec<u8> {
        if self.store.is_empty() {
            return vec![0u8; self.rng.below(64) as usize];
        }
        let k = self.rng.below(self.store.len() as u64) as usize;
        let mut bytes = self.store[k].clone();
        match self.rng.below(8) {
            0 => {
                let cut = self.rng.below(bytes.len() as u64) as usize;
                bytes.truncate(cut);
            }
            1 => {
                let at = self.rng.below(bytes.len() as u64) as usize;
                bytes[at] ^= 1 << self.rng.below(8);
            }
            2 if bytes.len() > HEADER_LEN + CHECKSUM_LEN + 8 => {
                // A value rewritten under a valid checksum: the value checks must refuse it.
                let payload = bytes.len() - HEADER_LEN - CHECKSUM_LEN;
                let at = HEADER_LEN + 8 * self.rng.below((payload / 8) as u64) as usize;
                let value = self.rng.extreme();
                bytes[at..at + 8].copy_from_slice(&value.to_le_bytes());
                let end = bytes.len() - CHECKSUM_LEN;
                let sum = fnv1a64(&bytes[..end]).to_le_bytes();
                bytes[end..].copy_from_slice(&sum);
            }
            _ => {}
        }
        bytes
    }

    /// Positions for `set_positions` / `set_state`: a lattice, the current bed moved a little,
    /// or either with an extreme value in it.
    fn positions(&mut self, current: &[f64], n: usize, side: f64, unit: f64) -> Vec<f64> {
        let mut p = if current.len() == 3 * n && self.rng.chance(2) {
            let mut p = current.to_vec();
            let k = self.rng.below(p.len() as u64) as usize;
            p[k] += (self.rng.unit() - 0.5) * 0.2 * unit;
            p
        } else {
            let per_row = (side / (1.2 * unit)).floor().max(1.0) as usize;
            let mut p = Vec::new();
            for i in 0..n {
                let (a, b) = (i % per_row, (i / per_row) % per_row);
                let layer = i / (per_row * per_row);
                p.extend([
                    (0.5 + 1.2 * a as f64) * unit,
                    (0.5 + 1.2 * layer as f64) * unit + self.rng.unit() * 0.1 * unit,
                    (0.5 + 1.2 * b as f64) * unit,
                ]);
            }
            p
        };
        if self.rng.chance(4) {
            let k = self.rng.below(p.len() as u64) as usize;
            p[k] = self.rng.extreme();
        }
        if self.rng.chance(12) {
            p.pop();
        }
        p
    }

    /// One random call on `self.sims[index]`; returns its name and status.
    fn call(&mut self, index: usize) -> (&'static str, tapsim_status) {
        let (sim, variant) = self.sims[index];
        match sim {
            Sim::Mc(s) => self.call_mc(index, s, variant),
            Sim::Dmd(s) => self.call_dmd(index, s, variant),
        }
    }

    fn call_mc(
        &mut self,
        index: usize,
        s: *mut tapsim_mc,
        variant: u32,
    ) -> (&'static str, tapsim_status) {
        let r = &mut self.rng;
        let mut progress = sentinel::<tapsim_mc_progress>();
        let p = if r.chance(4) {
            null_mut()
        } else {
            progress.as_mut_ptr()
        };
        let kind = r.pick(&[TAPSIM_TAP_LIFT, TAPSIM_TAP_LIFT, TAPSIM_TAP_DILATE, 7]);
        let amount = match r.below(4) {
            0 => r.extreme(),
            1 => 1.0 + r.unit() * 0.05,
            _ => r.unit() * 0.5,
        };
        let (name, status) = unsafe {
            match r.below(20) {
                0 => ("mc begin pour", tapsim_mc_begin_pour(s, p)),
                1 => ("mc begin tap", tapsim_mc_begin_tap(s, kind, amount, p)),
                2 => ("mc begin settle", tapsim_mc_begin_settle(s, p)),
                3..=5 => {
                    let budget = r.budget().min(50_000);
                    ("mc advance", tapsim_mc_advance(s, budget, p))
                }
                6 => ("mc cancel", tapsim_mc_cancel(s)),
                7 => ("mc pour", tapsim_mc_pour(s, p)),
                8 => ("mc tap", tapsim_mc_tap(s, kind, amount, p)),
                9 => ("mc settle", tapsim_mc_settle(s, p)),
                10 => {
                    let mut m = sentinel::<tapsim_mc_measures>();
                    let status = tapsim_mc_measure(s, m.as_mut_ptr());
                    assert!(status == TAPSIM_OK || untouched(&m));
                    ("mc measure", status)
                }
                11 => {
                    let bin = if r.chance(3) {
                        r.extreme()
                    } else {
                        0.05 + r.unit()
                    };
                    let mut len = 0;
                    let status = tapsim_mc_profile_len(s, bin, &mut len);
                    if status == TAPSIM_OK {
                        let want = if r.chance(3) {
                            len.saturating_sub(1)
                        } else {
                            len
                        };
                        let mut out = vec![0.0; want];
                        let mut written = 0;
                        let ptr = if out.is_empty() {
                            std::ptr::dangling_mut::<f64>()
                        } else {
                            out.as_mut_ptr()
                        };
                        let st = tapsim_mc_profile(s, bin, ptr, want, &mut written);
                        ("mc profile", st)
                    } else {
                        ("mc profile len", status)
                    }
                }
                12 => {
                    let len = r.pick(&[0usize, 3, 3 * MC_N - 1, 3 * MC_N, 3 * MC_N + 6]);
                    let mut out = vec![0.0; len.max(1)];
                    let mut written = 0;
                    (
                        "mc positions",
                        tapsim_mc_positions(s, out.as_mut_ptr(), len, &mut written),
                    )
                }
                13 | 14 => {
                    let current = mc_positions(s);
                    let q = self.positions(&current, MC_N, 4.0, 1.0);
                    (
                        "mc set positions",
                        tapsim_mc_set_positions(s, q.as_ptr(), q.len()),
                    )
                }
                15 => {
                    let mut info = sentinel::<tapsim_mc_info>();
                    let mut config = sentinel::<tapsim_mc_config>();
                    assert_eq!(tapsim_mc_get_info(s, info.as_mut_ptr()), TAPSIM_OK);
                    assert_eq!(tapsim_mc_get_config(s, config.as_mut_ptr()), TAPSIM_OK);
                    assert_eq!(tapsim_mc_state_hash(s, null_mut()), TAPSIM_ERR_NULL);
                    // A DMD handle passed as an MC one.
                    let other = self.sims.iter().find_map(|(o, _)| match o {
                        Sim::Dmd(d) => Some(*d),
                        _ => None,
                    });
                    let status = match other {
                        Some(d) => tapsim_mc_cancel(d.cast()),
                        None => TAPSIM_ERR_BAD_HANDLE,
                    };
                    assert_eq!(status, TAPSIM_ERR_BAD_HANDLE);
                    ("mc info", TAPSIM_OK)
                }
                16 => {
                    let mut size = 0;
                    assert_eq!(tapsim_mc_snapshot_size(s, &mut size), TAPSIM_OK);
                    let len = r.pick(&[0, size - 1, size, size + 10]);
                    let mut out = vec![0u8; len.max(1)];
                    let mut written = 7usize;
                    let status = tapsim_mc_snapshot_write(s, out.as_mut_ptr(), len, &mut written);
                    assert!(status == TAPSIM_OK || written == 7);
                    ("mc snapshot write", status)
                }
                17 | 18 => {
                    let bytes = self.some_snapshot();
                    ("mc snapshot read", read_snapshot(Sim::Mc(s), &bytes))
                }
                _ => {
                    if r.chance(4) {
                        destroy(Sim::Mc(s));
                        self.sims[index].0 = create(Sim::Mc(s), variant);
                        ("mc recreate", TAPSIM_OK)
                    } else {
                        ("mc cancel", tapsim_mc_cancel(s))
                    }
                }
            }
        };
        if status != TAPSIM_OK && !p.is_null() && !partial(name, status) {
            assert!(
                untouched(&progress),
                "{name} refused ({status}) but wrote its progress"
            );
        }
        (name, status)
    }

    fn call_dmd(
        &mut self,
        index: usize,
        s: *mut tapsim_dmd,
        variant: u32,
    ) -> (&'static str, tapsim_status) {
        let mut progress = sentinel::<tapsim_dmd_progress>();
        let p = if self.rng.chance(4) {
            null_mut()
        } else {
            progress.as_mut_ptr()
        };
        let limits = dmd_limits(s);
        let config = dmd_config(variant);
        let r = &mut self.rng;
        let value = |r: &mut Rng, scale: f64| match r.below(3) {
            0 => r.extreme(),
            1 => scale * (1.0 - 2.0 * r.unit()) * (1.0 + 1e-12),
            _ => scale * (1.0 - 1e-15),
        };
        let (name, status) = unsafe {
            match r.below(25) {
                0 => ("dmd begin pour", tapsim_dmd_begin_pour(s, p)),
                1 => ("dmd begin tap", tapsim_dmd_begin_tap(s, p)),
                2 => {
                    let steps = r.pick(&[0u64, 1, 50, 300]);
                    ("dmd begin run", tapsim_dmd_begin_run(s, steps, p))
                }
                3 => {
                    let (a, t, rest) = if r.chance(2) {
                        (r.unit() * 1e-3, 1e-4 + r.unit() * 2e-3, r.unit() * 1e-3)
                    } else {
                        (r.extreme(), r.extreme(), r.extreme())
                    };
                    (
                        "dmd begin tap with",
                        tapsim_dmd_begin_tap_with(s, a, t, rest, p),
                    )
                }
                4 => {
                    let gamma = if r.chance(2) {
                        r.unit() * 3.0
                    } else {
                        r.extreme()
                    };
                    (
                        "dmd begin tap gamma",
                        tapsim_dmd_begin_tap_gamma(s, gamma, 2e-3, 1e-3, p),
                    )
                }
                5 => {
                    let (mut y, mut ydot) = (0.0, 0.0);
                    let step = r.pick(&[0u64, 1, 100, 1 << 40]);
                    (
                        "dmd tap floor",
                        tapsim_dmd_tap_floor(s, 1e-4, 2e-3, 1e-3, step, &mut y, &mut ydot),
                    )
                }
                6 | 24 => {
                    let steps = r.pick(&[0u64, 1, 20, 200]);
                    ("dmd begin path", tapsim_dmd_begin_path(s, steps, p))
                }
                7 | 8 => {
                    let rows = r.pick(&[0usize, 10, 200, 240]);
                    let mut table = vec![0.0; 2 * rows.max(1)];
                    for x in table.iter_mut().take(2 * rows) {
                        *x = 1e-5 * (1.0 - 2.0 * r.unit());
                    }
                    if rows > 0 && r.chance(3) {
                        let k = r.below(2 * rows as u64) as usize;
                        table[k] = if r.chance(2) {
                            r.extreme()
                        } else {
                            limits.speed * (1.0 - 2.0 * r.unit()) * (1.0 + 1e-9)
                        };
                    }
                    let budget = r.budget().min(500);
                    (
                        "dmd path table",
                        tapsim_dmd_advance_path_table(s, budget, table.as_ptr(), rows, p),
                    )
                }
                9 => {
                    let mut user = FloorUser {
                        mode: r.below(6) as u32,
                        value: value(r, 1e-5),
                        refuse_at: r.below(40),
                        sim: s,
                    };
                    let budget = r.budget().min(500);
                    let user_ptr = (&mut user as *mut FloorUser).cast::<c_void>();
                    let callback = if r.chance(10) {
                        None
                    } else {
                        Some(fuzz_floor as _)
                    };
                    (
                        "dmd path callback",
                        tapsim_dmd_advance_path_callback(s, budget, callback, user_ptr, p),
                    )
                }
                10..=12 => {
                    let budget = r.budget().min(2_000);
                    ("dmd advance", tapsim_dmd_advance(s, budget, p))
                }
                13 => ("dmd cancel", tapsim_dmd_cancel(s)),
                14 => ("dmd pour", tapsim_dmd_pour(s, p)),
                15 => ("dmd tap", tapsim_dmd_tap(s, p)),
                16 => {
                    let mut m = sentinel::<tapsim_dmd_measures>();
                    let status = tapsim_dmd_measure(s, m.as_mut_ptr());
                    assert!(status == TAPSIM_OK || untouched(&m));
                    if status == TAPSIM_OK {
                        let m = m.assume_init();
                        assert!(m.kinetic_translational.is_finite() || !dmd_in_range(s));
                    }
                    let bin = if r.chance(3) {
                        r.extreme()
                    } else {
                        0.05 + r.unit()
                    };
                    let mut len = 0;
                    if tapsim_dmd_profile_len(s, bin, &mut len) == TAPSIM_OK {
                        let mut out = vec![0.0; len.max(1)];
                        let mut written = 0;
                        assert_eq!(
                            tapsim_dmd_profile(s, bin, out.as_mut_ptr(), len, &mut written),
                            TAPSIM_OK
                        );
                    }
                    ("dmd measure", status)
                }
                17 => {
                    let which = r.pick(&[0u32, 1, 2, 3, 4, u32::MAX]);
                    let len = r.pick(&[0usize, 3 * DMD_N - 1, 3 * DMD_N]);
                    let mut out = vec![0.0; len.max(1)];
                    let mut written = 0;
                    (
                        "dmd get vectors",
                        tapsim_dmd_get_vectors(s, which, out.as_mut_ptr(), len, &mut written),
                    )
                }
                18 | 19 => {
                    let current = dmd_vectors(s, TAPSIM_DMD_POSITIONS);
                    let placed = current.iter().any(|&x| x != 0.0);
                    let current = if placed { current } else { Vec::new() };
                    let d = config.diameter;
                    let q = self.positions(&current, DMD_N, config.box_x * d, d);
                    let r = &mut self.rng;
                    let mut v: Vec<f64> = (0..q.len())
                        .map(|_| 1e-3 * (1.0 - 2.0 * r.unit()))
                        .collect();
                    let mut w: Vec<f64> = (0..q.len())
                        .map(|_| 1e-2 * (1.0 - 2.0 * r.unit()))
                        .collect();
                    if !v.is_empty() && r.chance(2) {
                        // One value near the limit (inside or just outside it), or extreme.
                        let k = r.below(v.len() as u64) as usize;
                        if r.chance(2) {
                            v[k] = value(r, limits.speed);
                        } else {
                            w[k] = value(r, limits.spin);
                        }
                    }
                    if r.chance(2) {
                        (
                            "dmd set state",
                            tapsim_dmd_set_state(s, q.as_ptr(), v.as_ptr(), w.as_ptr(), q.len()),
                        )
                    } else {
                        (
                            "dmd set velocities",
                            tapsim_dmd_set_velocities(s, v.as_ptr(), w.as_ptr(), v.len()),
                        )
                    }
                }
                20 => {
                    let mut c = sentinel::<tapsim_dmd_config>();
                    let mut dt = 0.0;
                    assert_eq!(tapsim_dmd_get_config(s, c.as_mut_ptr()), TAPSIM_OK);
                    assert_eq!(tapsim_dmd_time_step(s, &mut dt), TAPSIM_OK);
                    assert_eq!(tapsim_dmd_get_limits(s, null_mut()), TAPSIM_ERR_NULL);
                    ("dmd config", TAPSIM_OK)
                }
                21 => {
                    let mut size = 0;
                    assert_eq!(tapsim_dmd_snapshot_size(s, &mut size), TAPSIM_OK);
                    let len = r.pick(&[0, size - 1, size]);
                    let mut out = vec![0u8; len.max(1)];
                    let mut written = 7usize;
                    let status = tapsim_dmd_snapshot_write(s, out.as_mut_ptr(), len, &mut written);
                    assert!(status == TAPSIM_OK || written == 7);
                    ("dmd snapshot write", status)
                }
                22 => {
                    let bytes = self.some_snapshot();
                    ("dmd snapshot read", read_snapshot(Sim::Dmd(s), &bytes))
                }
                _ => {
                    if r.chance(4) {
                        destroy(Sim::Dmd(s));
                        self.sims[index].0 = create(Sim::Dmd(s), variant);
                        ("dmd recreate", TAPSIM_OK)
                    } else {
                        ("dmd cancel", tapsim_dmd_cancel(s))
                    }
                }
            }
        };
        if status != TAPSIM_OK && !p.is_null() && !partial(name, status) {
            assert!(
                untouched(&progress),
                "{name} refused ({status}) but wrote its progress"
            );
        }
        (name, status)
    }

    /// One step of the sequence: a random call, then every check.
    fn step(&mut self) {
        let index = self.rng.below(self.sims.len() as u64) as usize;
        let before: Vec<u64> = self.sims.iter().map(|&(s, _)| hash(s)).collect();
        let (name, status) = self.call(index);
        self.calls += 1;
        if std::env::var("TAPSIM_FUZZ_TRACE").is_ok() {
            eprintln!("{} sim {index}: {name} -> {status}", self.calls);
        }
        let tally = self.tally.entry(name).or_default();
        if status == TAPSIM_OK {
            tally.0 += 1;
        } else {
            tally.1 += 1;
        }
        let (sim, variant) = self.sims[index];
        let after = hash(sim);
        let context = format!("call {} ({name} → {status})", self.calls);
        for (k, &(other, _)) in self.sims.iter().enumerate() {
            if k != index {
                assert_eq!(
                    hash(other),
                    before[k],
                    "{context} changed another simulation"
                );
            }
        }
        if status != TAPSIM_OK {
            self.refused += 1;
            if !partial(name, status) && name != "mc recreate" && name != "dmd recreate" {
                assert_eq!(
                    after, before[index],
                    "{context}: a refusal changed the state"
                );
            }
        }
        check_invariants(sim, variant, &context);
        if after != before[index] {
            self.round_trip(sim, variant, &context);
        }
    }

    /// The new state round-trips through its own snapshot (into the mirror of its
    /// configuration), or — DMD only, when the dynamics left the limits — the writer and the
    /// next step refuse it.
    fn round_trip(&mut self, sim: Sim, variant: u32, context: &str) {
        let h = hash(sim);
        match write_snapshot(sim) {
            Ok(bytes) => {
                let mirror = self.mirror(sim, variant);
                assert_eq!(
                    read_snapshot(mirror, &bytes),
                    TAPSIM_OK,
                    "{context}: own snapshot refused"
                );
                assert_eq!(hash(mirror), h, "{context}: restored state differs");
                self.round_trips += 1;
                if self.store.len() < 16 {
                    self.store.push(bytes);
                } else {
                    let k = self.rng.below(16) as usize;
                    self.store[k] = bytes;
                }
            }
            Err(status) => {
                let Sim::Dmd(s) = sim else {
                    panic!("{context}: MC snapshot refused with {status}");
                };
                assert_eq!(status, TAPSIM_ERR_OUT_OF_RANGE, "{context}");
                assert!(
                    !dmd_in_range(s),
                    "{context}: in range, yet the snapshot was refused"
                );
                assert_ne!(unsafe { tapsim_dmd_advance(s, 1, null_mut()) }, TAPSIM_OK);
                assert_eq!(hash(sim), h);
                self.out_of_range += 1;
            }
        }
    }
}

impl Drop for Fuzz {
    fn drop(&mut self) {
        for &(s, _) in self.sims.iter().chain(&self.mirrors) {
            destroy(s);
        }
    }
}

fn run(seed: u64, calls: u64) -> Fuzz {
    let mut fuzz = Fuzz::new(seed);
    while fuzz.calls < calls {
        fuzz.step();
    }
    fuzz
}

#[test]
fn a_short_random_sequence_of_every_call_keeps_every_rule() {
    for seed in [1, 2] {
        let f = run(seed, 1_500);
        println!("seed {seed}: {:?}", f.tally);
        // The sequence exercised refusals and accepted changes alike.
        assert!(f.refused > 100, "seed {seed}: only {} refusals", f.refused);
        assert!(
            f.round_trips > 100,
            "seed {seed}: only {} round trips",
            f.round_trips
        );
    }
}

/// The long run (10⁶ calls by default); see the module docs for how to run it.
#[test]
#[ignore = "long: cargo test --release --test capi_fuzz -- --ignored --nocapture"]
fn a_long_random_sequence_of_every_call_keeps_every_rule() {
    let calls = std::env::var("TAPSIM_FUZZ_CALLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000);
    let seed = std::env::var("TAPSIM_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20261216);
    let start = std::time::Instant::now();
    let f = run(seed, calls);
    let secs = start.elapsed().as_secs_f64();
    println!(
        "fuzz seed {seed}: {} calls in {secs:.1} s ({:.0} calls/s), {} refused, {} round trips, \
         {} states out of range",
        f.calls,
        f.calls as f64 / secs,
        f.refused,
        f.round_trips,
        f.out_of_range
    );
    println!("{:?}", f.tally);
}
