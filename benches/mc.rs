//! Criterion benches of the Monte Carlo kernel (issue 6): trial-move throughput, its scaling with
//! N, the cost of one tap, and the measures. Fixed seeds; every bed is built once, outside the
//! timed part. See `benches/README.md` for how to run them and the latest figures.

use std::hint::black_box;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use tapsim_kernel::mc::{Mc, McConfig, Tap};
use tapsim_kernel::{measure, Storage};

/// Trial moves per timed iteration of the trial-move benches.
const TRIALS: u64 = 100_000;

/// δ on the paper bed at β* = ∞: the median δ of a γ = 0.25 tap's settle. With adaptation every
/// 10⁴ trials at factor 0.995 and acceptance always below ½ at β* = ∞, δ(t) = 0.1 · 0.995^(t/10⁴);
/// the settle takes 1.6×10⁷ trials, so half its trials run at δ ≤ δ(8×10⁶) ≈ 1.8×10⁻³.
const PAPER_DELTA: f64 = 0.0018;

/// β* of the reference codes' workload.
const ANCHOR_BETA: f64 = 10.0;

/// δ that gives acceptance ≈ 0.15 at β* = 10 on the dense bed (measured: 0.18 at δ = 0.03, 0.13
/// at δ = 0.04; 0.152 falling to 0.138 over the first 10⁷ trials at δ = 0.035).
const ANCHOR_DELTA: f64 = 0.035;

/// Annealing that makes the dense bed: trial moves per particle at β* = 10, δ = 0.017 (adaptation
/// off) from the poured bed; it compacts v from 0.571 to ≈ 0.598.
const ANNEAL_PER_PARTICLE: u64 = 11_600;

/// Beds shared by every bench, built once.
struct Beds {
    /// The poured paper bed (N = 3456, 12 d × 12 d, seed 1).
    poured: Vec<[f64; 3]>,
    /// The poured bed annealed at β* = 10: the dense bed (v ≈ 0.60).
    dense: Vec<[f64; 3]>,
    /// A dense bed of N = 1000 in a √(1000/3456) · 12 d square box: as deep as the paper bed.
    small: (f64, Vec<[f64; 3]>),
}

/// The poured bed of `cfg` and its v, and the same annealed into a dense bed and its v.
type BedPair = ((Vec<[f64; 3]>, f64), (Vec<[f64; 3]>, f64));

fn dense_bed(cfg: &McConfig) -> BedPair {
    let mut mc = tapsim_suite::new_mc(cfg).expect("bed config");
    mc.pour().expect("pour");
    let v_poured = mc.measure().expect("bed").bed.bulk_fraction;
    let poured = mc.positions().to_vec();
    let mut hot = runner(&poured, cfg.box_x, cfg.box_z, ANCHOR_BETA, 0.017);
    hot.advance(ANNEAL_PER_PARTICLE * poured.len() as u64)
        .expect("anneal");
    let v_dense = hot.measure().expect("bed").bed.bulk_fraction;
    ((poured, v_poured), (hot.positions().to_vec(), v_dense))
}

fn beds() -> &'static Beds {
    static BEDS: OnceLock<Beds> = OnceLock::new();
    BEDS.get_or_init(|| {
        let t = Instant::now();
        let ((poured, v_poured), (dense, v_dense)) = dense_bed(&McConfig::default());
        let side = 12.0 * (1000.0f64 / 3456.0).sqrt();
        let (_, (small, v_small)) = dense_bed(&McConfig {
            particles: 1000,
            box_x: side,
            box_z: side,
            ..McConfig::default()
        });
        eprintln!(
            "beds built in {:.1} s: poured v = {v_poured:.4}, dense v = {v_dense:.4}, \
             N = 1000 dense v = {v_small:.4}",
            t.elapsed().as_secs_f64()
        );
        Beds {
            poured,
            dense,
            small: (side, small),
        }
    })
}

/// `bed` (in a `side` × `side` box) tiled `kx` × `kz` times: the box is periodic in x and z, so
/// the tiling has no overlap and the same depth.
fn tile(side: f64, bed: &[[f64; 3]], kx: u32, kz: u32) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(bed.len() * (kx * kz) as usize);
    for a in 0..kx {
        for b in 0..kz {
            let (ox, oz) = (f64::from(a) * side, f64::from(b) * side);
            out.extend(bed.iter().map(|p| [p[0] + ox, p[1], p[2] + oz]));
        }
    }
    out
}

/// Whether the host asks for transparent huge pages (`TAPSIM_BENCH_HUGE=1`): the MC storage of
/// the trial benches and the memory probe's buffer are then `madvise(MADV_HUGEPAGE)` before
/// their first write, as a host that lends the kernel its memory can do (Linux with
/// `/sys/kernel/mm/transparent_hugepage/enabled` at `madvise` or `always`). Off by default.
#[cfg_attr(not(target_os = "linux"), allow(dead_code))]
fn huge_pages() -> bool {
    std::env::var_os("TAPSIM_BENCH_HUGE").is_some_and(|v| v == "1")
}

/// `n` zeros, on transparent huge pages if [`huge_pages`] (the 2 MiB pages inside the buffer;
/// Linux only).
fn zeroed<T: Copy + Default>(n: usize) -> Vec<T> {
    let mut v = Vec::<T>::with_capacity(n);
    #[cfg(target_os = "linux")]
    if huge_pages() {
        const HUGE: usize = 2 << 20;
        let start = v.as_mut_ptr() as usize;
        let (lo, hi) = (start.next_multiple_of(HUGE), start + n * size_of::<T>());
        if hi > lo + HUGE {
            let len = (hi - lo) / HUGE * HUGE;
            // SAFETY: [lo, lo + len) lies inside the allocation just made, which nothing has
            // read or written yet; MADV_HUGEPAGE only changes how its pages are backed.
            let r = unsafe { libc::madvise(lo as *mut libc::c_void, len, libc::MADV_HUGEPAGE) };
            assert_eq!(r, 0, "madvise(MADV_HUGEPAGE)");
        }
    }
    v.resize(n, T::default());
    v
}

/// `tapsim_suite::new_mc` with storage from [`zeroed`].
fn new_mc(config: &McConfig) -> Mc<'static> {
    let size = Mc::storage_size(config).expect("config");
    let floats = Box::leak(zeroed::<f64>(size.floats).into_boxed_slice());
    let words = Box::leak(zeroed::<u32>(size.words).into_boxed_slice());
    Mc::new(config, Storage { floats, words }).expect("runner config")
}

/// A simulation over `bed` that runs trial moves at a fixed `delta` and `beta` for ever: a settle
/// (begun by a negligible lift) with adaptation off that can neither converge nor reach its cap.
fn runner(bed: &[[f64; 3]], box_x: f64, box_z: f64, beta: f64, delta: f64) -> Mc<'static> {
    let cfg = McConfig {
        particles: bed.len() as u32,
        box_x,
        box_z,
        beta,
        adapt: false,
        delta_tap: delta,
        fraction_tolerance: f64::MIN_POSITIVE,
        height_tolerance: f64::MIN_POSITIVE,
        max_trials: u64::MAX,
        ..McConfig::default()
    };
    let mut mc = new_mc(&cfg);
    mc.set_positions(bed).expect("valid bed");
    mc.begin_tap(Tap::Lift { gamma: 1e-12 }).expect("settle");
    // The first trials build the neighbour lists (O(N)): do that outside the timed part.
    mc.advance(1).expect("trial");
    mc
}

fn run(mc: &mut Mc<'_>) {
    let p = mc.advance(TRIALS).expect("trials");
    debug_assert!(!p.done());
    black_box(p);
}

fn mc_trial(c: &mut Criterion) {
    let beds = beds();
    let mut g = c.benchmark_group("mc_trial");
    g.throughput(Throughput::Elements(TRIALS))
        .sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    let mut paper = runner(&beds.poured, 12.0, 12.0, f64::INFINITY, PAPER_DELTA);
    g.bench_function("paper", |b| b.iter(|| run(&mut paper)));
    let mut dense = runner(&beds.dense, 12.0, 12.0, f64::INFINITY, PAPER_DELTA);
    g.bench_function("paper_dense", |b| b.iter(|| run(&mut dense)));
    let mut anchor = runner(&beds.dense, 12.0, 12.0, ANCHOR_BETA, ANCHOR_DELTA);
    g.bench_function("anchor", |b| b.iter(|| run(&mut anchor)));
    g.finish();
}

fn mc_scaling(c: &mut Criterion) {
    let (side, small) = &beds().small;
    let mut g = c.benchmark_group("mc_scaling");
    g.throughput(Throughput::Elements(TRIALS))
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    // N = 1000 · kx · kz: 10³, 10⁴, 10⁵, 10⁶.
    for (kx, kz) in [(1u32, 1u32), (2, 5), (10, 10), (25, 40)] {
        let bed = tile(*side, small, kx, kz);
        let (bx, bz) = (side * f64::from(kx), side * f64::from(kz));
        let mut mc = runner(&bed, bx, bz, ANCHOR_BETA, ANCHOR_DELTA);
        drop(bed);
        let n = u64::from(kx * kz) * 1000;
        g.bench_with_input(BenchmarkId::new("anchor", n), &n, |b, _| {
            b.iter(|| run(&mut mc))
        });
    }
    g.finish();
}

fn mc_tap(c: &mut Criterion) {
    let beds = beds();
    let mut mc = tapsim_suite::new_mc(&McConfig::default()).expect("paper config");
    let mut g = c.benchmark_group("mc_tap");
    g.throughput(Throughput::Elements(1))
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(12));
    let mut trials = (0u64, 0u64);
    g.bench_function("gamma_0.25", |b| {
        b.iter_custom(|iters| {
            let mut spent = Duration::ZERO;
            for _ in 0..iters {
                mc.set_positions(&beds.poured).expect("valid bed");
                let t = Instant::now();
                let p = mc.tap(Tap::Lift { gamma: 0.25 }).expect("tap");
                spent += t.elapsed();
                trials.0 += p.trials;
                trials.1 += 1;
            }
            spent
        })
    });
    g.finish();
    if trials.1 > 0 {
        eprintln!(
            "mc_tap/gamma_0.25: {:.3e} trials per tap (mean of {})",
            trials.0 as f64 / trials.1 as f64,
            trials.1
        );
    }
}

fn measures(c: &mut Criterion) {
    let beds = beds();
    let mut mc = tapsim_suite::new_mc(&McConfig::default()).expect("paper config");
    mc.set_positions(&beds.poured).expect("valid bed");
    let world = *mc.world();
    let (cx, cz) = measure::columns(&world);
    let mut scratch = vec![0.0; cx * cz];
    let mut out = vec![0.0; mc.profile_len(0.25).expect("bed")];
    let mut g = c.benchmark_group("measure");
    g.sample_size(30).measurement_time(Duration::from_secs(3));
    g.bench_function("bulk_fraction", |b| {
        b.iter(|| {
            let hs = measure::surface_height(&world, &beds.poured, &mut scratch);
            black_box(measure::slab_fraction(&world, &beds.poured, 2.0, hs - 2.0))
        })
    });
    g.bench_function("bed_with_coordination", |b| {
        b.iter(|| black_box(mc.measure().expect("bed")))
    });
    g.bench_function("profile", |b| {
        b.iter(|| black_box(mc.profile(0.25, &mut out).expect("profile")))
    });
    g.finish();
}

/// A C-ABI simulation in a Rust-owned buffer (`tapsim_mc_init`), configured like [`runner`] over
/// `bed` when `settle` is set (a never-ending fixed-δ settle), else the paper preset with `bed`
/// imported.
struct CSim {
    sim: *mut tapsim::mc::tapsim_mc,
    _buffer: Vec<u64>,
}

impl CSim {
    fn new(bed: &[[f64; 3]], beta: f64, delta: f64, settle: bool) -> CSim {
        use tapsim::mc::*;
        let mut config = tapsim_mc_config_default();
        if settle {
            config.beta = beta;
            config.adapt = 0;
            config.delta_tap = delta;
            config.fraction_tolerance = f64::MIN_POSITIVE;
            config.height_tolerance = f64::MIN_POSITIVE;
            config.max_trials = u64::MAX;
        }
        let mut need = 0usize;
        let mut sim = std::ptr::null_mut();
        // SAFETY: valid pointers to live locals; the buffer outlives the handle (same struct).
        let buffer = unsafe {
            assert_eq!(
                tapsim_mc_storage_size(&config, &mut need),
                tapsim::TAPSIM_OK
            );
            let mut buffer = vec![0u64; need.div_ceil(8)];
            let status = tapsim_mc_init(buffer.as_mut_ptr().cast(), need, &config, &mut sim);
            assert_eq!(status, tapsim::TAPSIM_OK);
            let flat = bed.as_flattened();
            assert_eq!(
                tapsim_mc_set_positions(sim, flat.as_ptr(), flat.len()),
                tapsim::TAPSIM_OK
            );
            if settle {
                let p = std::ptr::null_mut();
                assert_eq!(
                    tapsim_mc_begin_tap(sim, tapsim::types::TAPSIM_TAP_LIFT, 1e-12, p),
                    tapsim::TAPSIM_OK
                );
                assert_eq!(tapsim_mc_advance(sim, 1, p), tapsim::TAPSIM_OK);
            }
            buffer
        };
        CSim {
            sim,
            _buffer: buffer,
        }
    }
}

/// The `mc_trial/paper` and `mc_tap/gamma_0.25` workloads again, through the C ABI
/// (`tapsim_mc_advance`, `tapsim_mc_set_positions` + `tapsim_mc_tap`), to show its overhead.
fn capi(c: &mut Criterion) {
    use tapsim::mc::*;
    let beds = beds();
    let mut g = c.benchmark_group("capi");
    g.throughput(Throughput::Elements(TRIALS))
        .sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    let trial = CSim::new(&beds.poured, f64::INFINITY, PAPER_DELTA, true);
    let mut progress = std::mem::MaybeUninit::<tapsim::tapsim_mc_progress>::uninit();
    g.bench_function("mc_trial_paper", |b| {
        b.iter(|| {
            // SAFETY: a live handle and a writable progress.
            let s = unsafe { tapsim_mc_advance(trial.sim, TRIALS, progress.as_mut_ptr()) };
            assert_eq!(s, tapsim::TAPSIM_OK);
            black_box(&progress);
        })
    });
    g.throughput(Throughput::Elements(1))
        .sample_size(10)
        .measurement_time(Duration::from_secs(12));
    let tap = CSim::new(&beds.poured, 0.0, 0.0, false);
    let flat = beds.poured.as_flattened();
    g.bench_function("mc_tap_gamma_0.25", |b| {
        b.iter_custom(|iters| {
            let mut spent = Duration::ZERO;
            for _ in 0..iters {
                // SAFETY: a live handle, a readable bed and a writable progress.
                unsafe {
                    let s = tapsim_mc_set_positions(tap.sim, flat.as_ptr(), flat.len());
                    assert_eq!(s, tapsim::TAPSIM_OK);
                    let t = Instant::now();
                    let s = tapsim_mc_tap(
                        tap.sim,
                        tapsim::types::TAPSIM_TAP_LIFT,
                        0.25,
                        progress.as_mut_ptr(),
                    );
                    spent += t.elapsed();
                    assert_eq!(s, tapsim::TAPSIM_OK);
                }
            }
            spent
        })
    });
    g.finish();
}

/// Lines of the memory probe: 2²⁴ × 64 bytes = 1 GiB, as much as the N = 10⁶ bed's arrays.
const PROBE_LINES: usize = 1 << 24;

/// Reads per timed iteration of the memory probe.
const PROBE_READS: u64 = 100_000;

/// The machine's floor for `mc_scaling` at N = 10⁶: reads of random 64-byte lines of 1 GiB, each
/// line holding the index of the next (one cycle through all of them). `chase_1`: one read after
/// the other, the memory latency; `chase_16`: 16 independent chains, what reading a batch of
/// trials ahead can hope for. A trial on a big bed needs at least a few lines that no cache holds.
fn memory(c: &mut Criterion) {
    let mut next = zeroed::<u32>(PROBE_LINES * 16);
    let mut order: Vec<u32> = (0..PROBE_LINES as u32).collect();
    let mut s = 0x9e37_79b9_7f4a_7c15_u64;
    for i in (1..PROBE_LINES).rev() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        order.swap(i, (s % (i as u64 + 1)) as usize);
    }
    for k in 0..PROBE_LINES {
        next[order[k] as usize * 16] = order[(k + 1) % PROBE_LINES];
    }
    drop(order);
    let mut g = c.benchmark_group("memory");
    g.throughput(Throughput::Elements(PROBE_READS))
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    let mut at = 0u32;
    g.bench_function("chase_1", |b| {
        b.iter(|| {
            for _ in 0..PROBE_READS {
                at = next[at as usize * 16];
            }
            black_box(at)
        })
    });
    let mut heads: [u32; 16] = core::array::from_fn(|k| (k * PROBE_LINES / 16) as u32);
    g.bench_function("chase_16", |b| {
        b.iter(|| {
            for _ in 0..PROBE_READS / 16 {
                for h in heads.iter_mut() {
                    *h = next[*h as usize * 16];
                }
            }
            black_box(heads)
        })
    });
    g.finish();
}

criterion_group!(benches, mc_trial, mc_scaling, mc_tap, measures, capi, memory);
criterion_main!(benches);
