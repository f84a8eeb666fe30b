//! Harness of the joint-tier system tests: N firmware joint controllers (`f32`) in the loop with
//! host-sim's elastic plant (`f64`, RK4), one tick per plant period (3 kHz), plus a minimal
//! stand-in for the central tier where a test needs the other joints held (joint impedance with
//! the gravity torque of seed 000 Thm. 5.1: θ_d = q_d + K⁻¹g(q_d), gravity g(q_d)).
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use firmware::joint::{
    ControlWord, JointCommand, JointConfig, JointController, JointInput, JointOutput, Mode, NodeState, SensorSample,
};
use host_sim::plant::{MotorCommand, Plant, PlantConfig, PlantState};
use nalgebra::SVector;
use shared_model::{RobotModel, Workspace};

pub const RATE_HZ: f32 = 3000.0;
pub const DT: f64 = 1.0 / 3000.0;

/// The stand-in central tier: the commands of one cycle from the cycle number and the last outputs.
pub type Central<'a, const N: usize> = dyn FnMut(u16, &[JointOutput; N]) -> [Option<JointCommand>; N] + 'a;

/// The plant plus one controller per joint.
pub struct Rig<const N: usize> {
    pub plant: Plant<N>,
    pub ctrls: [JointController; N],
    pub now: u32,
    pub cycle: u16,
    pub out: [JointOutput; N],
    /// The brakes follow the joints' outputs once [`Rig::start`] has released them.
    pub started: bool,
}

/// The controller configuration of every joint of `model`, from the shared-model preset.
pub fn configs<const N: usize>(model: &RobotModel<f64, N>) -> [JointConfig; N] {
    let m32 = model.cast::<f32>();
    core::array::from_fn(|i| JointConfig::from_model(&m32, i, RATE_HZ).unwrap())
}

/// The motor position holding the links at q against gravity, θ = q + K⁻¹g(q), and g(q).
pub fn static_state<const N: usize>(
    model: &RobotModel<f64, N>,
    q: &SVector<f64, N>,
) -> (SVector<f64, N>, SVector<f64, N>) {
    let mut ws = Workspace::<f64, N>::new();
    let g = *shared_model::gravity::gravity(model, &mut ws, q);
    let theta = SVector::from_fn(|i, _| q[i] + g[i] / model.elastic[i].stiffness);
    (theta, g)
}

impl<const N: usize> Rig<N> {
    /// A plant of `model` at rest at q0 with the springs loaded for gravity.
    pub fn new(model: RobotModel<f64, N>, plant_cfg: PlantConfig, q0: SVector<f64, N>, cfgs: [JointConfig; N]) -> Self {
        let (theta0, _) = static_state(&model, &q0);
        let mut initial = PlantState::at_rest(q0);
        initial.theta = theta0;
        let plant = Plant::new(model, plant_cfg, initial).unwrap();
        Self {
            plant,
            ctrls: cfgs.map(|c| JointController::new(c).unwrap()),
            now: 0,
            cycle: 0,
            out: [JointOutput::default(); N],
            started: false,
        }
    }

    /// True when this tick carries a bus command (every third tick).
    pub fn command_tick(&self) -> bool {
        self.now.is_multiple_of(3)
    }

    /// One tick: sample, the controllers, one plant period. `cmds` is used only on command ticks.
    pub fn tick(&mut self, cmds: Option<[Option<JointCommand>; N]>) -> [JointOutput; N] {
        let samples = self.plant.sample();
        let cmds = cmds.unwrap_or([None; N]);
        for i in 0..N {
            let s = samples[i];
            let input = JointInput {
                now: self.now,
                sample: SensorSample {
                    theta_rad: s.theta as f32,
                    tau_nm: s.tau as f32,
                    q_link_rad: s.link_position().map(|q| q as f32),
                    theta_valid: true,
                    tau_valid: true,
                },
                command: cmds[i],
            };
            self.out[i] = self.ctrls[i].tick(&input);
        }
        let motor: [MotorCommand; N] = core::array::from_fn(|i| MotorCommand {
            tau_m: f64::from(self.out[i].tau_m_nm),
        });
        self.plant.set_commands(&motor).unwrap();
        if self.started {
            // The joints' brakes: closed once a joint's power stage is off (a stop that parked,
            // a fault reaction that ended).
            self.plant.set_brakes(core::array::from_fn(|i| {
                self.out[i].brake_engaged && !self.out[i].amplifier_on
            }));
        }
        self.plant.step().unwrap();
        self.now = self.now.wrapping_add(1);
        self.out
    }

    /// Runs `ticks` ticks; on command ticks `central(cycle, &outputs)` gives the commands.
    pub fn run(&mut self, ticks: usize, central: &mut Central<'_, N>) {
        for _ in 0..ticks {
            self.step(central);
        }
    }

    /// One tick with the central stand-in.
    pub fn step(&mut self, central: &mut Central<'_, N>) -> [JointOutput; N] {
        let cmds = if self.command_tick() {
            self.cycle = self.cycle.wrapping_add(1);
            Some(central(self.cycle, &self.out))
        } else {
            None
        };
        self.tick(cmds)
    }

    /// Seeds the controllers with the brakes on, enables every joint (enable low, then high) with
    /// the commands of `central`, then releases the brakes.
    pub fn start(&mut self, central: &mut Central<'_, N>) {
        self.plant.set_brakes([true; N]);
        let mut low = |c: u16, o: &[JointOutput; N]| {
            central(c, o).map(|x| {
                x.map(|mut x| {
                    x.control = ControlWord::from_bits_truncate(x.control.bits() & !ControlWord::ENABLE.bits());
                    x
                })
            })
        };
        self.run(12, &mut low);
        self.run(6, central);
        for (i, o) in self.out.iter().enumerate() {
            assert!(
                matches!(o.report.node_state, NodeState::Enabled | NodeState::Hold),
                "joint {i} not enabled: {:?}",
                o.report
            );
        }
        self.plant.set_brakes([false; N]);
        self.started = true;
    }
}

/// A command of `mode` with enable set.
pub fn cmd(cycle: u16, mode: Mode, torque_nm: f32) -> JointCommand {
    JointCommand {
        cycle,
        mode,
        control: ControlWord::ENABLE,
        torque_nm,
        ..Default::default()
    }
}

/// Joint impedance holding link position q_d: θ_d = q_d + K⁻¹g(q_d), gravity g(q_d), motor-side
/// stiffness K_θ = K (link side K/2) and half the accepted damping (seed 000 Thm. 5.1).
pub fn hold_at(cycle: u16, cfg: &JointConfig, q_d: f64, g_d: f64) -> JointCommand {
    JointCommand {
        theta_d_rad: (q_d + g_d / f64::from(cfg.stiffness_nm_per_rad)) as f32,
        gravity_nm: g_d as f32,
        stiffness_nm_per_rad: cfg.stiffness_nm_per_rad,
        damping_nms_per_rad: 0.5 * cfg.acceptance.damping_max_nms_per_rad,
        ..cmd(cycle, Mode::Impedance, 0.0)
    }
}

/// Rise time (10 % → 90 % of the final value) and overshoot (fraction of the step) of a recorded
/// step from `y0` to the final value `y1`, sampled every `dt` from the step on.
pub fn step_metrics(y: &[f64], y0: f64, y1: f64, dt: f64) -> (f64, f64) {
    let span = y1 - y0;
    let frac = |v: f64| (v - y0) / span;
    let t10 = y.iter().position(|&v| frac(v) >= 0.1).unwrap() as f64 * dt;
    let t90 = y.iter().position(|&v| frac(v) >= 0.9).unwrap() as f64 * dt;
    let peak = y.iter().map(|&v| frac(v)).fold(f64::MIN, f64::max);
    (t90 - t10, (peak - 1.0).max(0.0))
}

/// Rise time and overshoot of the continuous second-order system with natural frequency ω and
/// damping ratio ζ < 1 (computed by integrating it with a fine step, no approximations).
pub fn second_order_metrics(omega: f64, zeta: f64) -> (f64, f64) {
    let h = 1e-5 / omega * 100.0;
    let (mut x, mut v) = (0.0f64, 0.0f64);
    let mut y = Vec::new();
    for _ in 0..((20.0 / omega) / h) as usize {
        let a = omega * omega * (1.0 - x) - 2.0 * zeta * omega * v;
        v += a * h;
        x += v * h;
        y.push(x);
    }
    step_metrics(&y, 0.0, 1.0, h)
}

/// Least squares for y ≈ Σ c_j x_j (columns `xs`): returns c.
pub fn lstsq(xs: &[Vec<f64>], y: &[f64]) -> Vec<f64> {
    let a = nalgebra::DMatrix::from_fn(y.len(), xs.len(), |i, j| xs[j][i]);
    let b = nalgebra::DVector::from_column_slice(y);
    let c = a.svd(true, true).solve(&b, 1e-12).unwrap();
    c.iter().copied().collect()
}

/// Least squares for y ≈ a x1 + b x2: returns (a, b).
pub fn fit2(x1: &[f64], x2: &[f64], y: &[f64]) -> (f64, f64) {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    let (s11, s12, s22) = (dot(x1, x1), dot(x1, x2), dot(x2, x2));
    let (r1, r2) = (dot(x1, y), dot(x2, y));
    let det = s11 * s22 - s12 * s12;
    ((r1 * s22 - r2 * s12) / det, (s11 * r2 - s12 * r1) / det)
}
