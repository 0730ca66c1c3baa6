//! Benchmark: the two kernels of a full-order Newmark step on the default
//! model (Δt = 1e-5 s, 100 rad/s): the effective matrix's solve and the
//! product `M u₁ + D u₂`, each by node blocks (src/linalg/nodal.rs) and by
//! the band kernels it replaced (src/linalg/banded.rs), alternating so that
//! the machine's drift hits both alike. Median of the rounds, µs per call.
//! Run: `cargo bench --bench step_kernels [-- ROUNDS]` (default 7).

use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::linalg::banded::DiagonalPair;
use drivetrain::linalg::nodal::{NodalLu, NodalPair};
use drivetrain::model::Model;
use std::hint::black_box;
use std::time::Instant;

/// µs per call of `f`, timed over `reps` calls.
fn time(reps: usize, mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    for _ in 0..reps {
        f();
    }
    t.elapsed().as_secs_f64() / reps as f64 * 1e6
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let rounds: usize = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(7);
    let asm = Assembly::new(&Model::paper_default()).expect("default model");
    for kind in [BearingKind::Roller, BearingKind::Journal] {
        let (sys, f) = asm.linear_system(&OperatingPoint::new(100.0, 100.0, kind)).unwrap();
        let dt = 1e-5;
        let eff = sys.k0.add_scaled(4.0 / (dt * dt), &sys.m).add_scaled(2.0 / dt, &sys.d);
        let (band, nodal) = (eff.lu().unwrap(), NodalLu::new(&eff).expect("the default model has the node-block structure"));
        let (dp, np) = (DiagonalPair::from_bands(&sys.m, &sys.d), NodalPair::new(&sys.m, &sys.d).expect("node blocks"));
        let n = sys.n();
        let (x, z) = (f.clone(), f.iter().map(|v| 0.5 * v).collect::<Vec<_>>());
        let (mut b, mut y, mut work) = (f.clone(), vec![0.0; n], vec![0.0; 2 * n]);
        let reps = 200_000;
        let mut t = [vec![], vec![], vec![], vec![]];
        for _ in 0..rounds {
            // Solving in place repeatedly keeps the values finite (A is
            // dominated by 4M/Δt², so the iterates shrink) but moving.
            t[0].push(time(reps, || {
                b.copy_from_slice(&f);
                band.solve_in_place(black_box(&mut b))
            }));
            t[1].push(time(reps, || {
                b.copy_from_slice(&f);
                nodal.solve_in_place(black_box(&mut b))
            }));
            t[2].push(time(reps, || dp.mul_add2(black_box(&x), black_box(&z), black_box(&mut y), &mut work)));
            t[3].push(time(reps, || np.mul_add2(black_box(&x), black_box(&z), black_box(&mut y))));
            // The copy alone, to take it out of the solves.
            let c = time(reps, || b.copy_from_slice(black_box(&f)));
            t[0].last_mut().map(|v| *v -= c);
            t[1].last_mut().map(|v| *v -= c);
        }
        let [sb, sn, pb, pn] = t.map(median);
        println!("{kind:?}, n = {n}: solve band {sb:.3} µs, nodal {sn:.3} µs; M u1 + D u2 diagonals {pb:.3} µs, nodal {pn:.3} µs");
    }
}
