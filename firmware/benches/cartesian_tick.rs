//! criterion benchmarks of one full 1 kHz Cartesian tick of the lwr2 (f32): model update at θ
//! (FK, J, M, g), the q̄(θ) iteration (2 steps) and ḡ, the equilibrium ramp, x̃ and J_x, the
//! mobility J_x (M + B_θ)⁻¹ J_xᵀ (Cholesky), the §3.3 damping design (Cholesky + warm-started
//! Jacobi), the impedance law, and (second and third benchmarks) the P3 nullspace projection with
//! the cofactor z and the proposed nullspace controller.
//!
//! Run: `cargo bench -p firmware --bench cartesian_tick -- --warm-up-time 1 --measurement-time 2`.
//! The feedback walks along a smooth trajectory so that the tick never sees the same input twice
//! (the damping design's warm start then does the work it does on the arm).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use firmware::cartesian::command::CartesianTarget;
use firmware::cartesian::{
    CartesianCommand, CartesianConfig, CartesianTask, Command, JointFeedback, NodeState, NullspaceLaw,
};
use nalgebra::SVector;
use shared_model::elastic::static_motor_position;
use shared_model::{Workspace, presets};

const Q0: [f32; 7] = [0.1, 0.8, -0.1, 1.2, 0.1, 1.14, 0.1];
const TICKS: usize = 1000;

fn trajectory() -> Vec<[JointFeedback; 7]> {
    let model = presets::lwr2().expect("preset").cast::<f32>();
    let mut ws = Workspace::new();
    (0..TICKS)
        .map(|k| {
            let t = k as f32 * 1e-3;
            let q = SVector::<f32, 7>::from_fn(|i, _| {
                Q0[i] + 0.05 * (2.0 * core::f32::consts::PI * (0.3 + 0.1 * i as f32) * t).sin()
            });
            let theta = static_motor_position(&model, &mut ws, &q);
            core::array::from_fn(|i| JointFeedback {
                health: NodeState::Enabled,
                theta_rad: theta[i],
                theta_dot_rad_s: 0.01 * (i as f32 + 1.0),
                tau_nm: model.elastic[i].stiffness * (theta[i] - q[i]),
                tau_dot_nm_s: 0.0,
            })
        })
        .collect()
}

fn task(law: NullspaceLaw) -> CartesianTask<7> {
    let model = presets::lwr2().expect("preset").cast::<f32>();
    let mut task = CartesianTask::new(CartesianConfig::from_model(&model)).expect("config");
    let fb = trajectory()[0];
    task.tick(&fb);
    let mut cmd = CartesianCommand::diagonal([800.0, 5000.0, 5000.0, 300.0, 300.0, 300.0]);
    cmd.target = CartesianTarget::Joints { q_rad: Q0 };
    cmd.nullspace.law = law;
    cmd.nullspace.stiffness_nm_per_rad = [10.0; 7];
    cmd.nullspace.damping_nms_per_rad = 3.0;
    cmd.nullspace.equilibrium_rad = Q0;
    task.command(&Command::Cartesian(cmd)).expect("command");
    task.enable();
    task.tick(&fb);
    task
}

fn bench(c: &mut Criterion) {
    let traj = trajectory();
    for (name, law) in [
        ("cartesian_tick_lwr2_passivity_based", NullspaceLaw::Off),
        ("cartesian_tick_lwr2_passivity_based_p3", NullspaceLaw::DynamicP3),
        ("cartesian_tick_lwr2_passivity_based_proposed", NullspaceLaw::Proposed),
    ] {
        let mut t = task(law);
        let mut k = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % TICKS;
                black_box(t.tick(black_box(&traj[k])))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
