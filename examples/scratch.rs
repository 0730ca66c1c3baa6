use drivetrain::{assembly::Assembly, model::Model, analysis::modal::{ModalOptions, Solver}};
fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let asm = Assembly::new(&Model::paper_default()).unwrap();
    let m = &asm.meshes[0];
    let st = m.cai.statistics(20000);
    println!("kp {:.4e} mean {:.4e} min {:.4e} max {:.4e} ea {} eb {} eg {} Ca {}", m.cai.k_peak, st.mean, st.min, st.max, m.geometry.contact_ratio_transverse, m.geometry.contact_ratio_overlap, m.geometry.contact_ratio_total, m.cai.c_a);
    for w in [0.0, 100.0, 1000.0] {
        let t = std::time::Instant::now();
        let a = asm.modal(w, &ModalOptions{n_modes: 30, solver: Solver::Arnoldi}).unwrap();
        let ta = t.elapsed();
        let t = std::time::Instant::now();
        let d = asm.modal(w, &ModalOptions{n_modes: 30, solver: Solver::Dense}).unwrap();
        let td = t.elapsed();
        println!("speed {w}: arnoldi {:?} dense {:?} overdamped {:?}", ta, td, a.overdamped_eigenvalues_1_s);
        for (x, y) in a.modes.iter().zip(&d.modes).take(30) {
            println!("{:3} {:10.4} {:10.4} rel {:.2e} z {:.2e} {:?} I {:.3} tors {:.2} sh {:?}", x.number, x.damped_frequency_hz, y.damped_frequency_hz, (x.damped_frequency_hz/y.damped_frequency_hz-1.0).abs(), x.damping_ratio, x.whirl, x.whirl_index, x.torsional_energy_fraction, x.shaft_energy_fraction.iter().map(|v| (v*100.0).round()/100.0).collect::<Vec<_>>());
        }
    }
}
