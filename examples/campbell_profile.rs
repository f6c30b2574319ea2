//! Where a Campbell sweep of a model spends its time, point by point: the method of
//! each answer, its time and its verification (for profiling the fast paths).
//!
//! `cargo run --release --example campbell_profile -- MODEL.yaml [FROM TO STEPS MODES]`
//! (defaults 0 6000 21 14: the ROSS comparison's sweep, `Want::Lowest(14)`, one
//! session, load 0); `GRM_REPEAT=N` then times N more sweeps and prints the fastest.
//! The ROSS comparison's models: `tests/data/ross_single_rotor.yaml`,
//! `tests/data/ross_spur_pair.yaml`.
use geared_rotor_monitor::analysis::linspace;
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{verify, ModalSession, Solver, Want};
use geared_rotor_monitor::model::Model;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let model = Model::from_file(std::path::Path::new(&args[1])).expect("model");
    let num = |i: usize, d: f64| args.get(i).map_or(d, |s| s.parse().expect("number"));
    let (from, to, steps, modes) = (num(2, 0.0), num(3, 6000.0), num(4, 21.0), num(5, 14.0));
    let system = System::new(&model).expect("assembly");
    let mut session = ModalSession::new(Solver::Fast).sweeping();
    let want = Want::Lowest(modes as usize);
    let total = Instant::now();
    for n in linspace(from, to, steps as usize) {
        let op = system.operating_point(n, 0.0).expect("op");
        let t = Instant::now();
        let r = session.solve(&system, &op, &want).expect("solve");
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let f = verify::check(&r.modes);
        let c = session.last_choice().expect("choice");
        println!(
            "{n:7.1} rpm {ms:7.2} ms {:<13} verified {} worst {:.2e} inaccurate {:?} same_shape {:?}  ({})",
            c.method.as_str(),
            r.verified,
            f.worst_residual,
            f.inaccurate,
            f.same_shape,
            c.reason
        );
    }
    println!("total {:.1} ms", total.elapsed().as_secs_f64() * 1e3);
    println!("{:?}", session.stats());
    // Then the same sweep again `GRM_REPEAT` times (fresh sessions): the fastest.
    let repeat: usize = std::env::var("GRM_REPEAT").map_or(0, |s| s.parse().expect("count"));
    let mut best = f64::INFINITY;
    for _ in 0..repeat {
        let mut session = ModalSession::new(Solver::Fast).sweeping();
        let t = Instant::now();
        for n in linspace(from, to, steps as usize) {
            let op = system.operating_point(n, 0.0).expect("op");
            session.solve(&system, &op, &want).expect("solve");
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e3);
    }
    if repeat > 0 {
        println!("fastest of {repeat}: {best:.1} ms");
    }
}
