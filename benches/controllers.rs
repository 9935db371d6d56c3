//! One control step of each controller alone, apart from the plant: the IBVS law of
//! (eq:IBVS_control) with its V_v for m = 4 points, one DMP acceleration
//! (eq:Combined_DMP_dynamics) with the fitted forcing term, and the resolved-rate solve of the
//! arm's camera Jacobian, on both shipped arms (Baxter's 7 joints, the UR5e's 6). Run:
//! `cargo bench --bench controllers`.

use dmp_ibvs::closed_loop::Simulation;
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::features::FeatureVector;
use nalgebra::Vector6;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

const STEPS: u32 = 200_000;

fn time_per_call(mut call: impl FnMut(u32)) -> f64 {
    let started = Instant::now();
    for k in 0..STEPS {
        call(k);
    }
    started.elapsed().as_secs_f64() / f64::from(STEPS)
}

fn main() -> anyhow::Result<()> {
    for name in ["exp1", "ur5e"] {
        bench(name)?;
    }
    Ok(())
}

fn bench(name: &str) -> anyhow::Result<()> {
    let scene = dmp_ibvs::scene::load(Path::new(&format!("scenes/{name}.toml")))?;
    let sim = Simulation::new(scene, Controller::Switched)?;
    let ibvs = sim.controller().ibvs().clone();
    let weights = sim.controller().weights().clone();
    let s = ibvs.s_star + FeatureVector::from_element(0.01);
    let rate = FeatureVector::from_element(0.001);
    let ibvs_s = time_per_call(|k| {
        let offset = f64::from(k % 7) * 1e-6;
        black_box(ibvs.law(black_box(&(s.add_scalar(offset))), black_box(&rate)));
    });
    let e_p = Vector6::new(0.1, -0.05, 0.2, 0.05, 0.1, -0.02);
    let xi = Vector6::from_element(0.01);
    let dmp_s = time_per_call(|k| {
        let z = 1.0 - f64::from(k % 1000) * 1e-3;
        black_box(dmp_ibvs_control::dmp::acceleration(
            &weights,
            black_box(&e_p),
            black_box(&xi),
            &dmp_ibvs_control::dmp::Phase { z_p: z, z_o: z },
            &Vector6::repeat(1.0),
        ));
    });
    let jacobian = sim.world().arm_state().jacobian;
    let twist = Vector6::new(0.01, -0.02, 0.005, 0.01, 0.0, -0.01);
    let resolved_s = time_per_call(|k| {
        let scaled = twist * (1.0 + f64::from(k % 5) * 1e-3);
        black_box(dmp_ibvs::resolved_rate::solve(
            black_box(&jacobian),
            &scaled,
            &sim.scene().resolved_rate,
        ));
    });
    println!(
        "{name} ({} joints): IBVS law + V_v (m = 4): {:.2} µs per step; DMP acceleration (N = {} + {} basis functions): {:.2} µs per step; resolved rate (6×{} DLS): {:.2} µs per step",
        jacobian.ncols(),
        1e6 * ibvs_s,
        sim.scene().dmp.basis_p,
        sim.scene().dmp.basis_o,
        1e6 * dmp_s,
        jacobian.ncols(),
        1e6 * resolved_s
    );
    Ok(())
}
