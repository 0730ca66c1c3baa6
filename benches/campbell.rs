//! Benchmark: Campbell diagram of the default model, 101 speeds, 30 modes,
//! critical speeds refined; wall time on the threads the library uses (every
//! available core) and on one (issue 22 target: at most 1 s). faer itself
//! runs sequentially, as in the CLI. Run: `cargo bench --bench campbell`.

use drivetrain::analysis::campbell::linspace;
use drivetrain::analysis::modal::{ModalOptions, Solver};
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::model::Model;
use std::time::Instant;

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let asm = Assembly::new(&Model::paper_default()).expect("default model");
    let speeds = linspace(0.0, 1000.0, 101);
    let opts = ModalOptions::default();
    let base = OperatingPoint::roller(0.0);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    // Warm-up, then the best of three runs.
    asm.campbell(&speeds[..3], &opts).unwrap();
    let best = |threads: usize| {
        let mut best = f64::INFINITY;
        let mut counts = (0, 0);
        for _ in 0..3 {
            let t = Instant::now();
            let c = asm.campbell_at_threads(&base, &speeds, &opts, threads).unwrap();
            best = best.min(t.elapsed().as_secs_f64());
            counts = (c.tracks.len(), c.critical_speeds.len());
        }
        (best, counts)
    };
    let (wall, (tracks, criticals)) = best(threads);
    let (one, _) = best(1);
    println!(
        "campbell: 101 speeds x {} modes, {tracks} tracks, {criticals} critical speeds: {wall:.3} s on {threads} threads, {one:.3} s on 1; target <= 1 s",
        opts.n_modes
    );
    let t = Instant::now();
    for &w in &speeds[..5] {
        asm.modal(w, &ModalOptions { solver: Solver::Dense, ..opts }).unwrap();
    }
    println!("dense oracle: {:.1} ms per speed", t.elapsed().as_secs_f64() * 1e3 / 5.0);
}
