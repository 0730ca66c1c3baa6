//! Benchmark: Campbell diagram of the default model, 101 speeds, 30 modes,
//! on one core (issue 2 target: under 5 s). Run: `cargo bench --bench campbell`.

use drivetrain::analysis::campbell::linspace;
use drivetrain::analysis::modal::{ModalOptions, Solver};
use drivetrain::assembly::Assembly;
use drivetrain::model::Model;
use std::time::Instant;

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let asm = Assembly::new(&Model::paper_default()).expect("default model");
    let speeds = linspace(0.0, 1000.0, 101);
    let opts = ModalOptions::default();
    // Warm-up, then the best of three runs.
    asm.campbell(&speeds[..3], &opts).unwrap();
    let mut best = f64::INFINITY;
    let mut tracks = 0;
    for _ in 0..3 {
        let t = Instant::now();
        let c = asm.campbell(&speeds, &opts).unwrap();
        best = best.min(t.elapsed().as_secs_f64());
        tracks = c.tracks.len();
    }
    println!(
        "campbell: 101 speeds x {} modes, {tracks} tracks: {best:.3} s ({:.1} ms per speed), target < 5 s",
        opts.n_modes,
        best * 1e3 / 101.0
    );
    let t = Instant::now();
    for &w in &speeds[..5] {
        asm.modal(w, &ModalOptions { solver: Solver::Dense, ..opts }).unwrap();
    }
    println!("dense oracle: {:.1} ms per speed", t.elapsed().as_secs_f64() * 1e3 / 5.0);
}
