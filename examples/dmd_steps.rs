//! The DMD step on a settled bed, for instruction counts and alternating wall-clock runs
//! (`benches/README.md`, "One bed on several cores"). Positions go through a file, so that two
//! builds (say main's kernel and this one, with this file copied into main's `examples/`) step
//! the very same bed.
//!
//! ```sh
//! cargo run --release --example dmd_steps -- make 3456 12 /tmp/bed.bin   # pour (≈ 25 s)
//! cargo run --release --example dmd_steps -- run 3456 12 /tmp/bed.bin 300 # 300 timed steps
//! valgrind --tool=callgrind --toggle-collect='dmd_steps::timed' \
//!     target/release/examples/dmd_steps run 3456 12 /tmp/bed.bin 30
//! ```
//!
//! `run` imports the bed at rest into the paper preset (N spheres in a SIDE × SIDE box, in d),
//! runs 300 untimed steps, then the timed ones (in `timed`, serial), and prints ns per
//! particle-step and the state hash (equal hashes: the same bits). `run … STEPS WORKERS` also
//! times the same steps from the same import with their parts on WORKERS std threads (one
//! scoped thread per group, started for each phase: an upper bound on a task system's cost;
//! the bench `dmd_step_parallel` uses a rayon pool).

use std::time::Instant;

use tapsim_kernel::dmd::{Dmd, DmdConfig};
use tapsim_kernel::Storage;

fn new_dmd(config: &DmdConfig) -> Dmd<'static> {
    let size = Dmd::storage_size(config).expect("valid config");
    let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
    let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
    Dmd::new(config, Storage { floats, words }).expect("storage")
}

#[inline(never)]
fn timed(sim: &mut Dmd<'static>, steps: u64) {
    sim.run(steps).expect("steps");
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let usage = "usage: dmd_steps make N SIDE FILE | run N SIDE FILE STEPS [WORKERS]";
    let arg = |k: usize| a.get(k).expect(usage);
    let n: u32 = arg(2).parse().expect(usage);
    let side: f64 = arg(3).parse().expect(usage);
    let file = arg(4);
    let config = DmdConfig {
        particles: n,
        box_x: side,
        box_z: side,
        ..DmdConfig::default()
    };
    if arg(1) == "make" {
        // The bench's pour: t_c/12, a dashpot, settled below 10⁻⁴ m g d.
        let tc = new_dmd(&config).collision_time();
        let mut pour = new_dmd(&DmdConfig {
            time_step: tc / 12.0,
            damping: 0.1,
            settle_energy: 1e-4,
            ..config
        });
        pour.pour().expect("pour");
        let bytes: Vec<u8> = pour
            .positions()
            .iter()
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        std::fs::write(file, bytes).expect("write the bed");
        return;
    }
    let steps: u64 = arg(5).parse().expect(usage);
    let bytes = std::fs::read(file).expect("read the bed");
    let pos: Vec<[f64; 3]> = bytes
        .chunks_exact(24)
        .map(|c| {
            core::array::from_fn(|i| f64::from_le_bytes(c[8 * i..8 * i + 8].try_into().unwrap()))
        })
        .collect();
    let zero = vec![[0.0; 3]; pos.len()];
    let bed = || {
        let mut sim = new_dmd(&config);
        sim.set_state(&pos, &zero, &zero).expect("import");
        sim.run(300).expect("settle the import");
        sim
    };
    let per = |t: f64| t * 1e9 / (steps as f64 * f64::from(n));
    let mut sim = bed();
    let t = Instant::now();
    timed(&mut sim, steps);
    println!(
        "serial: {:.1} ns per particle-step, hash {:#018x}",
        per(t.elapsed().as_secs_f64()),
        sim.state_hash()
    );
    if let Some(w) = a.get(6) {
        let workers: usize = w.parse().expect(usage);
        let mut sim = bed();
        sim.begin_run(steps).expect("run");
        let t = Instant::now();
        sim.advance_on(u64::MAX, &mut Threads(workers))
            .expect("steps");
        println!(
            "{workers} workers: {:.1} ns per particle-step, hash {:#018x}",
            per(t.elapsed().as_secs_f64()),
            sim.state_hash()
        );
    }
}

/// `k` scoped std threads, each running one contiguous group of parts.
struct Threads(usize);

impl tapsim_kernel::dmd::Executor for Threads {
    fn run(&mut self, parts: &mut [tapsim_kernel::dmd::Part<'_>]) {
        let per = parts.len().div_ceil(self.0.max(1)).max(1);
        std::thread::scope(|s| {
            let mut groups = parts.chunks_mut(per);
            let own = groups.next();
            for group in groups {
                s.spawn(move || tapsim_kernel::dmd::tasks::run(group));
            }
            if let Some(g) = own {
                tapsim_kernel::dmd::tasks::run(g);
            }
        });
    }
}
