//! QEMU timing image, Cortex-M7 (`mps2-an500`): the 1 kHz Cartesian tick
//! (`firmware::cartesian::CartesianTask::tick`, full lwr2 model) in Cartesian impedance around a
//! non-singular pose. Build and run: `scripts/tick-bench`.
//!
//! Inputs: the seven joints move by up to ±0.05 rad about the bent pose q₀ (each at its own
//! frequency, 0.3–0.9 Hz, as if a hand pushed the arm) in static equilibrium with gravity:
//! τ = g(q), θ = q + K⁻¹τ, θ̇ = q̇, τ̇ from the difference of successive τ (computed with
//! shared-model between the measured ticks). The task gets a passivity-based Cartesian impedance
//! command (diagonal 2000 N/m, 200 N m/rad, ξ = 0.7, elasticity compensated, static nullspace
//! projection towards q₀), is enabled while the joints report Ready (not measured), then runs 200
//! ticks (0.2 s) with the joints Enabled. Every measured tick must be in the Cartesian state.
#![no_std]
#![no_main]
#![allow(unsafe_code)] // `#[unsafe(no_mangle)]` on the tick entry, for the plugin and the stack report

use core::hint::black_box;

use firmware::cartesian::command::{CartesianCommand, Command, JointFeedback, NodeState, NullspaceCommand};
use firmware::cartesian::{CartesianConfig, CartesianOutput, CartesianTask, NullspaceLaw, TaskState};
use nalgebra::SVector;
use qemu_tick::Bench;
use qemu_tick::out::{Line, exit};
use shared_model::{RobotModel, Workspace};

/// Ticks measured (0.2 s at 1 kHz).
const TICKS: u32 = 200;
const DT_S: f32 = 1.0e-3;
const Q0: [f32; 7] = [0.1, 0.6, -0.2, -1.3, 0.3, 0.9, 0.1];

/// The measured call: one tick. Its symbol is the root of the static stack bound and of the
/// call-graph panic check in scripts/size-report.
#[unsafe(no_mangle)]
#[inline(never)]
pub fn cartesian_tick_entry(task: &mut CartesianTask<7>, fb: &[JointFeedback; 7]) -> CartesianOutput<7> {
    #[cfg(feature = "inject-panic")]
    {
        // A deliberate panic path: an index the compiler cannot prove in bounds.
        let k = black_box(fb[0].theta_rad.to_bits() as usize);
        let _ = black_box(fb[k].tau_nm);
    }
    task.tick(fb)
}

/// Link positions and velocities at tick k.
fn motion(k: u32) -> (SVector<f32, 7>, SVector<f32, 7>) {
    let t = k as f32 * DT_S;
    let w = |i: usize| 2.0 * core::f32::consts::PI * (0.3 + 0.1 * i as f32);
    let q = SVector::from_fn(|i, _| Q0.get(i).copied().unwrap_or(0.0) + 0.05 * libm::sinf(w(i) * t));
    let qd = SVector::from_fn(|i, _| 0.05 * w(i) * libm::cosf(w(i) * t));
    (q, qd)
}

/// The joints' reports at tick k (static equilibrium with gravity), and τ for the next τ̇.
fn feedback(
    model: &RobotModel<f32, 7>,
    ws: &mut Workspace<f32, 7>,
    k: u32,
    health: NodeState,
    tau_prev: &mut SVector<f32, 7>,
) -> [JointFeedback; 7] {
    let (q, qd) = motion(k);
    let tau = *shared_model::gravity::gravity(model, ws, &q);
    let stiffness = model.stiffness();
    let fb = core::array::from_fn(|i| {
        let (q, qd, tau, tau_prev, k) = (q[i], qd[i], tau[i], tau_prev[i], stiffness[i]);
        JointFeedback {
            health,
            theta_rad: q + tau / k,
            theta_dot_rad_s: qd,
            tau_nm: tau,
            tau_dot_nm_s: (tau - tau_prev) / DT_S,
        }
    });
    *tau_prev = tau;
    fb
}

fn fail(msg: &str) -> ! {
    Line::new().str("tick-bench FAILED: ").str(msg).emit();
    exit(false)
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let Ok(model) = shared_model::presets::lwr2() else {
        fail("lwr2 preset")
    };
    let model = model.cast::<f32>();
    let Ok(mut task) = CartesianTask::new(CartesianConfig::from_model(&model)) else {
        fail("CartesianTask::new")
    };
    let mut ws = Workspace::<f32, 7>::new();
    let (q0, _) = motion(0);
    let mut tau_prev = *shared_model::gravity::gravity(&model, &mut ws, &q0);

    // Joints Ready; the first tick gives the task q; then the command and the enable request;
    // tick until the task enables the joints (not measured).
    let mut k = 0u32;
    let fb = feedback(&model, &mut ws, k, NodeState::Ready, &mut tau_prev);
    task.tick(&fb);
    k += 1;
    let stiffness = model.stiffness();
    let mut cmd = CartesianCommand::diagonal([2000.0, 2000.0, 2000.0, 200.0, 200.0, 200.0]);
    cmd.nullspace = NullspaceCommand {
        law: NullspaceLaw::StaticP1,
        stiffness_nm_per_rad: [20.0; 7],
        damping_nms_per_rad: 2.0,
        equilibrium_rad: core::array::from_fn(|i| q0[i] + tau_prev[i] / stiffness[i]),
    };
    if task.command(&Command::Cartesian(cmd)).is_err() {
        fail("Cartesian command rejected");
    }
    task.enable();
    let mut enabled = false;
    while !enabled && k < 20 {
        let fb = feedback(&model, &mut ws, k, NodeState::Ready, &mut tau_prev);
        enabled = task.tick(&fb).enable;
        k += 1;
    }
    if !enabled {
        fail("task did not enable the joints");
    }

    let mut bench = Bench::start(
        "cartesian-m7",
        "firmware::cartesian::CartesianTask::tick, lwr2, passivity-based Cartesian impedance + nullspace P1",
    );
    let mut cartesian = 0u32;
    for _ in 0..TICKS {
        let fb = feedback(&model, &mut ws, k, NodeState::Enabled, &mut tau_prev);
        let mut out = None;
        bench.measure(&mut || {
            out = Some(cartesian_tick_entry(black_box(&mut task), black_box(&fb)));
        });
        let finite = out.is_some_and(|o| o.enable && o.joints.iter().all(|j| j.torque_nm.is_finite()));
        if finite && matches!(task.status().state, TaskState::Cartesian(_)) {
            cartesian += 1;
        }
        k += 1;
    }
    bench.check("cartesian-impedance-state", cartesian, TICKS);
    bench.finish()
}
