//! Criterion bench of the DMD kernel (issue 7 item 7): `dmd_step`, the cost of one time step per
//! particle on the settled paper bed (N = 3456, 12 d × 12 d, the paper preset), and (issue 19)
//! `dmd_step_parallel`, the same steps with their parts run on 1 and 2 rayon workers. The bed is
//! poured once, outside the timed part; see `benches/README.md` for how and for the latest
//! figures.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tapsim_cli::run::Rayon;
use tapsim_kernel::dmd::{Dmd, DmdConfig};
use tapsim_kernel::Storage;

/// Time steps per timed iteration.
const STEPS: u64 = 100;

/// Steps of the paper preset run on the imported bed before timing: its contacts restart fresh
/// (α_max = α, T = 0), so let that transient ring down.
const SETTLE_STEPS: u64 = 5_000;

fn new_dmd(config: &DmdConfig) -> Dmd<'static> {
    let size = Dmd::storage_size(config).expect("valid config");
    let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
    let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
    Dmd::new(config, Storage { floats, words }).expect("storage")
}

/// The settled paper bed, as a paper-preset simulation ready to step. The pour itself runs at a
/// coarser time step (t_c/12 instead of t_c/50) with a normal dashpot (ζ = 0.1) and a settle
/// threshold of 10⁻⁴ m g d, ≈ 6× cheaper than the paper pour (≈ 2 min of CPU); the positions are
/// then imported, at rest, into the paper preset, which alone is timed.
fn paper_bed() -> Dmd<'static> {
    let t = Instant::now();
    let paper = DmdConfig::default();
    let tc = new_dmd(&paper).collision_time();
    let mut pour = new_dmd(&DmdConfig {
        time_step: tc / 12.0,
        damping: 0.1,
        settle_energy: 1e-4,
        ..paper
    });
    let p = pour.pour().expect("pour");
    let mut sim = new_dmd(&paper);
    let zero = vec![[0.0; 3]; pour.positions().len()];
    sim.set_state(pour.positions(), &zero, &zero)
        .expect("import the poured bed");
    sim.run(SETTLE_STEPS).expect("settle the import");
    let m = sim.measure().expect("bed");
    eprintln!(
        "dmd bed built in {:.1} s: pour {:?} after {} steps, v = {:.4}, {:.2} contacts per particle, \
         kinetic {:.2e} m g d per particle",
        t.elapsed().as_secs_f64(),
        p.outcome,
        p.steps,
        m.bed.bulk_fraction,
        m.contacts_per_particle,
        m.kinetic_per_particle
    );
    sim
}

fn dmd_step(c: &mut Criterion) {
    let mut sim = paper_bed();
    let n = sim.positions().len() as u64;
    let mut g = c.benchmark_group("dmd_step");
    g.throughput(Throughput::Elements(n * STEPS))
        .sample_size(20)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(10));
    g.bench_function("paper", |b| {
        b.iter(|| black_box(sim.run(STEPS).expect("steps")))
    });
    g.finish();
}

fn dmd_step_parallel(c: &mut Criterion) {
    let mut sim = paper_bed();
    let n = sim.positions().len() as u64;
    let mut g = c.benchmark_group("dmd_step_parallel");
    g.throughput(Throughput::Elements(n * STEPS))
        .sample_size(20)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(10));
    for workers in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .build()
            .expect("rayon pool");
        g.bench_function(format!("paper/{workers}"), |b| {
            // The whole iteration inside the pool: the calling thread is a worker, so a join
            // costs a push and a steal, not a wake-up from outside.
            pool.install(|| {
                let mut exec = Rayon { workers };
                b.iter(|| {
                    sim.begin_run(STEPS).expect("run");
                    black_box(sim.advance_on(u64::MAX, &mut exec).expect("steps"))
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, dmd_step, dmd_step_parallel);
criterion_main!(benches);
