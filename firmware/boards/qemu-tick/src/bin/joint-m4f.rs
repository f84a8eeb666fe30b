//! QEMU timing image, Cortex-M4F (`mps2-an386`): the 3 kHz joint tick
//! (`firmware::joint::JointController::tick`) in closed loop with a simulated elastic joint.
//! Build and run: `scripts/tick-bench`.
//!
//! Inputs: joint 2 of the lwr2 (K, B and the link inertia M₂₂ at the bench pose from the model);
//! the plant is seed 002 eq. 2.35 without gravity, M q̈ = τ + τ_ext, B θ̈ = τ_m − τ, τ = K(θ − q),
//! integrated with RK4 (10 substeps per tick) between the measured ticks. The controller is seeded
//! and enabled first (not measured), then runs 300 ticks (0.1 s) in Torque mode on a 2 Hz, 20 N m
//! input u with a 1 kHz command every third tick and a 5 N m external torque step half way: the
//! normal path. Every measured tick must be in state Enabled, else the run fails.
#![no_std]
#![no_main]
#![allow(unsafe_code)] // `#[unsafe(no_mangle)]` on the tick entry, for the plugin and the stack report

use core::hint::black_box;

use firmware::joint::{
    ControlWord, JointCommand, JointConfig, JointController, JointInput, JointOutput, Mode, NodeState, SensorSample,
};
use qemu_tick::Bench;
use qemu_tick::out::{Line, exit};

/// Ticks measured (0.1 s at 3 kHz).
const TICKS: u32 = 300;
const RATE_HZ: f32 = 3000.0;
/// The lwr2 joint whose parameters the plant and the controller use (0-based).
const JOINT: usize = 1;

/// The measured call: one tick. Its symbol is the root of the static stack bound and of the
/// call-graph panic check in scripts/size-report.
#[unsafe(no_mangle)]
#[inline(never)]
pub fn joint_tick_entry(ctrl: &mut JointController, input: &JointInput) -> JointOutput {
    #[cfg(feature = "inject-panic")]
    {
        // A deliberate panic path: an index the compiler cannot prove in bounds.
        let table = [1.0f32, 2.0, 3.0];
        let k = black_box(input.now as usize);
        let _ = black_box(table[k]);
    }
    ctrl.tick(input)
}

/// The reduced elastic joint, f32 (the QEMU boards have only the M4F's single-precision FPU).
#[derive(Clone, Copy)]
struct Plant {
    k: f32,
    b: f32,
    m: f32,
    tau_ext: f32,
    q: f32,
    qd: f32,
    theta: f32,
    thetad: f32,
}

impl Plant {
    fn tau(&self) -> f32 {
        self.k * (self.theta - self.q)
    }

    fn sample(&self) -> SensorSample {
        SensorSample::valid(self.theta, self.tau())
    }

    fn rate(&self, (q, qd, th, thd): (f32, f32, f32, f32), tau_m: f32) -> (f32, f32, f32, f32) {
        let tau = self.k * (th - q);
        (qd, (tau + self.tau_ext) / self.m, thd, (tau_m - tau) / self.b)
    }

    /// One tick period with τ_m held.
    fn step(&mut self, tau_m: f32) {
        const N: u32 = 10;
        let h = 1.0 / RATE_HZ / N as f32;
        let add = |x: (f32, f32, f32, f32), k: (f32, f32, f32, f32), s: f32| {
            (x.0 + s * k.0, x.1 + s * k.1, x.2 + s * k.2, x.3 + s * k.3)
        };
        let mut x = (self.q, self.qd, self.theta, self.thetad);
        for _ in 0..N {
            let k1 = self.rate(x, tau_m);
            let k2 = self.rate(add(x, k1, 0.5 * h), tau_m);
            let k3 = self.rate(add(x, k2, 0.5 * h), tau_m);
            let k4 = self.rate(add(x, k3, h), tau_m);
            let sum = add(add(add(k1, k2, 2.0), k3, 2.0), k4, 1.0); // k1 + 2 k2 + 2 k3 + k4
            x = add(x, sum, h / 6.0);
        }
        (self.q, self.qd, self.theta, self.thetad) = x;
    }
}

fn command(cycle: u16, enable: bool, u_nm: f32) -> JointCommand {
    JointCommand {
        cycle,
        mode: Mode::Torque,
        control: ControlWord::empty().with_enable(enable),
        torque_nm: u_nm,
        ..JointCommand::default()
    }
}

/// The test input u at tick `now`.
fn u_at(now: u32) -> f32 {
    20.0 * libm::sinf(2.0 * core::f32::consts::PI * 2.0 * now as f32 / RATE_HZ)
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
    let Ok(cfg) = JointConfig::from_model(&model, JOINT, RATE_HZ) else {
        fail("JointConfig::from_model")
    };
    let Ok(mut ctrl) = JointController::new(cfg) else {
        fail("JointController::new")
    };
    let mut ws = shared_model::Workspace::<f32, 7>::new();
    let q0 = nalgebra::SVector::<f32, 7>::from_column_slice(&[0.1, 0.6, -0.2, -1.3, 0.3, 0.9, 0.1]);
    let m22 = shared_model::crba::crba(&model, &mut ws, &q0)
        .get((JOINT, JOINT))
        .copied()
        .unwrap_or(1.0);
    let mut plant = Plant {
        k: cfg.stiffness_nm_per_rad,
        b: cfg.rotor_inertia_kg_m2,
        m: m22,
        tau_ext: 0.0,
        q: 0.0,
        qd: 0.0,
        theta: 0.0,
        thetad: 0.0,
    };

    // Seed and enable (not measured): enable low for 12 cycles, then high.
    let mut now = 0u32;
    let mut cycle = 0u16;
    let step = |ctrl: &mut JointController, plant: &mut Plant, now: &mut u32, cmd: Option<JointCommand>| {
        let out = ctrl.tick(&JointInput {
            now: *now,
            sample: plant.sample(),
            command: cmd,
        });
        plant.step(out.tau_m_nm);
        *now = now.wrapping_add(1);
    };
    for i in 0..45u32 {
        let cmd = if now.is_multiple_of(3) {
            cycle = cycle.wrapping_add(1);
            Some(command(cycle, i >= 36, 0.0))
        } else {
            None
        };
        step(&mut ctrl, &mut plant, &mut now, cmd);
    }
    if ctrl.node_state() != NodeState::Enabled {
        fail("controller not Enabled after the enable sequence");
    }

    let mut bench = Bench::start(
        "joint-m4f",
        "firmware::joint::JointController::tick, lwr2 joint 2, Torque mode, closed loop",
    );
    let mut enabled = 0u32;
    for i in 0..TICKS {
        let command = if now.is_multiple_of(3) {
            cycle = cycle.wrapping_add(1);
            Some(command(cycle, true, u_at(now)))
        } else {
            None
        };
        plant.tau_ext = if i >= TICKS / 2 { 5.0 } else { 0.0 };
        let input = JointInput {
            now,
            sample: plant.sample(),
            command,
        };
        let mut out = JointOutput::default();
        bench.measure(&mut || {
            out = joint_tick_entry(black_box(&mut ctrl), black_box(&input));
        });
        if out.report.node_state == NodeState::Enabled && out.tau_m_nm.is_finite() {
            enabled += 1;
        }
        plant.step(out.tau_m_nm);
        now = now.wrapping_add(1);
    }
    bench.check("enabled-torque-mode", enabled, TICKS);
    bench.finish()
}
