//! One DMD bed on several threads gives the same bits as on one: the parts of a step
//! (`tapsim_kernel::dmd::tasks`) are run by executors of 1–4 std threads, in reverse order, in
//! uneven groups, and the whole state (its hash, which covers positions, velocities, forces,
//! every contact history and the floor) must match the serial run's after a pour and through a
//! tap. An executor that leaves a part unrun gets the step refused, the simulation unchanged.

use tapsim_kernel::dmd::tasks::{self, Executor, Part};
use tapsim_kernel::dmd::{Dmd, DmdConfig, Serial, PARTS};
use tapsim_kernel::{Error, Storage};

fn new_dmd(config: &DmdConfig) -> Dmd<'static> {
    let size = Dmd::storage_size(config).expect("valid config");
    let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
    let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
    Dmd::new(config, Storage { floats, words }).expect("storage")
}

/// `k` scoped std threads, each running one contiguous group of parts.
struct Threads(usize);

impl Executor for Threads {
    fn run(&mut self, parts: &mut [Part<'_>]) {
        let per = parts.len().div_ceil(self.0).max(1);
        std::thread::scope(|s| {
            for group in parts.chunks_mut(per) {
                s.spawn(move || tasks::run(group));
            }
        });
    }
}

/// Every part on its own, last part first.
struct Reversed;

impl Executor for Reversed {
    fn run(&mut self, parts: &mut [Part<'_>]) {
        for k in (0..parts.len()).rev() {
            tasks::run(&mut parts[k..k + 1]);
        }
    }
}

/// Uneven groups (1, 2, 3, … parts), the later groups on a second thread first.
struct Uneven;

impl Executor for Uneven {
    fn run(&mut self, parts: &mut [Part<'_>]) {
        let (head, tail) = parts.split_at_mut(parts.len() / 3);
        std::thread::scope(|s| {
            s.spawn(move || {
                let mut rest = tail;
                let mut size = 1;
                while !rest.is_empty() {
                    let (g, r) = rest.split_at_mut(size.min(rest.len()));
                    tasks::run(g);
                    rest = r;
                    size += 1;
                }
            });
            tasks::run(head);
        });
        // Running parts again does nothing.
        tasks::run(parts);
    }
}

/// Runs every part but the last at its call number `fail_at` (a step has three phases: the
/// kick and drift, the contacts, the gather).
struct Forgetful {
    calls: usize,
    fail_at: usize,
}

impl Executor for Forgetful {
    fn run(&mut self, parts: &mut [Part<'_>]) {
        let n = parts.len();
        let skip = usize::from(self.calls == self.fail_at);
        self.calls += 1;
        tasks::run(&mut parts[..n - skip]);
    }
}

fn config(particles: u32, seed: u64) -> DmdConfig {
    DmdConfig {
        particles,
        box_x: 5.0,
        box_z: 5.0,
        max_pour_steps: 20_000,
        pour_fraction: 0.3,
        seed,
        ..DmdConfig::default()
    }
}

/// The bed after a capped pour, every step run through `exec`, and its snapshot.
fn poured(config: &DmdConfig, exec: &mut dyn Executor) -> (u64, Vec<u8>) {
    let mut sim = new_dmd(config);
    sim.begin_pour().expect("pour");
    let p = sim.advance_on(u64::MAX, exec).expect("pour steps");
    assert!(p.done());
    let m = sim.measure().expect("measure");
    assert!(m.pair_contacts > 0 && m.floor_contacts > 0, "{m:?}");
    let mut snap = vec![0u8; sim.snapshot_size()];
    sim.write_snapshot(&mut snap).expect("snapshot");
    (sim.state_hash(), snap)
}

/// State hashes after each of three slices of a tap from the poured bed (the lift, with its
/// neighbour-list rebuilds), every step run through `exec`.
fn tapped(config: &DmdConfig, bed: &[u8], exec: &mut dyn Executor) -> Vec<u64> {
    let mut sim = new_dmd(config);
    sim.read_snapshot(bed).expect("restore");
    sim.begin_tap().expect("tap");
    (0..3)
        .map(|_| {
            sim.advance_on(300, exec).expect("tap steps");
            sim.state_hash()
        })
        .collect()
}

#[test]
fn any_executor_gives_the_serial_bits() {
    // 200 spheres (7 parts), and 40 (2 parts: a small bed gets fewer).
    for (n, seed) in [(200, 11), (40, 12)] {
        let c = config(n, seed);
        let (hash, bed) = poured(&c, &mut Serial);
        // Advancing without an executor is the serial executor.
        let mut plain = new_dmd(&c);
        plain.pour().expect("pour");
        assert_eq!(plain.state_hash(), hash);
        assert_eq!(poured(&c, &mut Reversed).0, hash, "reversed pour, N = {n}");
        let serial = tapped(&c, &bed, &mut Serial);
        for k in 1..=4 {
            assert_eq!(
                tapped(&c, &bed, &mut Threads(k)),
                serial,
                "{k} threads, N = {n}"
            );
        }
        assert_eq!(tapped(&c, &bed, &mut Reversed), serial, "reversed, N = {n}");
        assert_eq!(tapped(&c, &bed, &mut Uneven), serial, "uneven, N = {n}");
    }
}

#[test]
fn a_part_left_unrun_refuses_the_step() {
    const { assert!(PARTS >= 2) };
    let c = config(200, 13);
    let mut sim = new_dmd(&c);
    sim.pour().expect("pour");
    sim.begin_tap().expect("tap");
    sim.advance(300).expect("lift");
    let mut before = vec![0u8; sim.snapshot_size()];
    sim.write_snapshot(&mut before).expect("snapshot");
    let steps = sim.steps();
    // Each phase of the first step, then the first phase of the second step.
    for fail_at in [0, 1, 2, 3] {
        let mut exec = Forgetful { calls: 0, fail_at };
        assert_eq!(sim.advance_on(5, &mut exec), Err(Error::InvalidArgument));
        let mut after = vec![0u8; sim.snapshot_size()];
        sim.write_snapshot(&mut after).expect("snapshot");
        assert_eq!(sim.steps(), steps + fail_at as u64 / 3);
        if fail_at < 3 {
            assert!(
                before == after,
                "a step refused in phase {fail_at} changed the state"
            );
        } else {
            sim.read_snapshot(&before).expect("back");
        }
    }
    // It goes on as if nothing had happened: the same bits as a twin that never saw it.
    let mut twin = new_dmd(&c);
    twin.read_snapshot(&before).expect("restore");
    sim.advance(200).expect("steps");
    twin.advance(200).expect("steps");
    assert_eq!(sim.state_hash(), twin.state_hash());
}

/// The gather adds, for every neighbour-list entry naming a particle as partner, that entry's
/// load, +0.0 when the pair does not touch (its force subtracted, its torque added). That is
/// exact, so the bits are those of the contacts alone: a sum started at +0.0 is never −0.0 under
/// round-to-nearest (x + y is −0.0 only if x and y both are), and s ± 0.0 = s for any other s.
/// Checked here on long random folds full of exact cancellations, subnormals, signed zeros and
/// infinities, with ±0.0 terms slipped in between the real ones; and the reason it needs the
/// +0.0 start: from −0.0 the same extra term would change the sum.
#[test]
fn zero_terms_leave_every_sum_as_it_was() {
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    for _ in 0..2_000 {
        let len = 1 + next() as usize % 40;
        let mut terms: Vec<f64> = Vec::with_capacity(len);
        for k in 0..len {
            let r = next();
            let t = match r % 8 {
                // A previous term again, negated: the sum may come back to exactly zero.
                0 if k > 0 => -terms[(r >> 8) as usize % k],
                1 => f64::from_bits(r >> 12) * if r & 1 == 0 { 1.0 } else { -1.0 }, // subnormal
                2 => {
                    if r & 2 == 0 {
                        0.0
                    } else {
                        -0.0
                    }
                }
                3 if r % 1000 == 3 => f64::INFINITY,
                _ => ((r >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e3,
            };
            terms.push(t);
        }
        // `subtract`: the force side of an entry turned around (s −= l), else s += l.
        let subtract: Vec<bool> = (0..len).map(|_| next() & 1 == 1).collect();
        let fold = |with_zeros: bool, start: f64, next: &mut dyn FnMut() -> u64| {
            let mut s = start;
            for (t, &minus) in terms.iter().zip(&subtract) {
                if with_zeros && next().is_multiple_of(3) {
                    // A non-touching entry: its +0.0 load, subtracted or added.
                    s = if next() & 1 == 1 { s - 0.0 } else { s + 0.0 };
                }
                s = if minus { s - t } else { s + t };
                assert!(start.is_sign_negative() || s.to_bits() != (-0.0f64).to_bits());
            }
            s
        };
        let plain = fold(false, 0.0, &mut next);
        let padded = fold(true, 0.0, &mut next);
        assert!(
            plain.to_bits() == padded.to_bits() || (plain.is_nan() && padded.is_nan()),
            "{terms:?}: {plain:e} vs {padded:e}"
        );
    }
    // Started at −0.0, a fold of −0.0 terms stays −0.0, and one +0.0 term more flips it.
    let minus = -0.0f64 + -0.0 - 0.0;
    assert_eq!(minus.to_bits(), (-0.0f64).to_bits());
    assert_ne!((minus + 0.0).to_bits(), minus.to_bits());
}

/// The C ABI's `tapsim_dmd_set_tasks`: bad arguments refused; a host that runs every item
/// inline gives the serial bits; one that leaves an item unrun gets the step refused with
/// `TAPSIM_ERR_INVALID_ARGUMENT`, the state hash unchanged.
mod c_abi {
    use std::ffi::c_void;
    use std::ptr::null_mut;
    use std::sync::atomic::{AtomicU32, Ordering};
    use tapsim::dmd::*;
    use tapsim::*;

    /// Runs items 0 .. items − skip (`user` points at skip) on the calling thread.
    unsafe extern "C" fn inline(
        task: tapsim_task_fn,
        items: u32,
        _min_range: u32,
        context: *mut c_void,
        user: *mut c_void,
    ) -> *mut c_void {
        let skip = unsafe { &*(user as *const AtomicU32) }.load(Ordering::Relaxed);
        let task = task.expect("task");
        // In two ranges, the second first.
        let mid = items / 2;
        unsafe {
            task(mid, items - skip, context);
            task(0, mid, context);
        }
        null_mut()
    }

    unsafe extern "C" fn finish(_: *mut c_void, _: *mut c_void) {}

    fn sim(skip: &AtomicU32) -> *mut tapsim_dmd {
        let mut config = tapsim_dmd_config_default();
        config.particles = 60;
        config.box_x = 4.0;
        config.box_z = 4.0;
        config.max_pour_steps = 2000;
        let mut sim = null_mut();
        unsafe {
            assert_eq!(tapsim_dmd_create(&config, &mut sim), TAPSIM_OK);
            let user = skip as *const AtomicU32 as *mut c_void;
            assert_eq!(
                tapsim_dmd_set_tasks(sim, Some(inline), Some(finish), user, 2),
                TAPSIM_OK
            );
        }
        sim
    }

    fn hash(sim: *mut tapsim_dmd) -> u64 {
        let mut h = 0;
        assert_eq!(unsafe { tapsim_dmd_state_hash(sim, &mut h) }, TAPSIM_OK);
        h
    }

    #[test]
    fn set_tasks_runs_the_steps_on_the_host_or_refuses_them() {
        let skip = AtomicU32::new(0);
        let on_host = sim(&skip);
        let none = AtomicU32::new(0);
        let serial = sim(&none);
        unsafe {
            // Back to the calling thread; bad arguments change nothing.
            assert_eq!(
                tapsim_dmd_set_tasks(serial, None, None, null_mut(), 0),
                TAPSIM_OK
            );
            assert_eq!(
                tapsim_dmd_set_tasks(on_host, Some(inline), None, null_mut(), 2),
                TAPSIM_ERR_NULL
            );
            assert_eq!(
                tapsim_dmd_set_tasks(on_host, Some(inline), Some(finish), null_mut(), 0),
                TAPSIM_ERR_INVALID_ARGUMENT
            );
            for s in [on_host, serial] {
                assert_eq!(tapsim_dmd_pour(s, null_mut()), TAPSIM_OK);
                assert_eq!(tapsim_dmd_begin_tap(s, null_mut()), TAPSIM_OK);
                assert_eq!(tapsim_dmd_advance(s, 300, null_mut()), TAPSIM_OK);
            }
            assert_eq!(hash(on_host), hash(serial));
            let before = hash(on_host);
            skip.store(1, Ordering::Relaxed);
            assert_eq!(
                tapsim_dmd_advance(on_host, 10, null_mut()),
                TAPSIM_ERR_INVALID_ARGUMENT
            );
            assert_eq!(hash(on_host), before);
            skip.store(0, Ordering::Relaxed);
            for s in [on_host, serial] {
                assert_eq!(tapsim_dmd_advance(s, 10, null_mut()), TAPSIM_OK);
            }
            assert_eq!(hash(on_host), hash(serial));
            assert_eq!(tapsim_dmd_destroy(on_host), TAPSIM_OK);
            assert_eq!(tapsim_dmd_destroy(serial), TAPSIM_OK);
        }
    }
}
