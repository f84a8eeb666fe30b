//! A tiny, deterministic one-joint plant for the firmware's own tests (the system tests in
//! `tests/tests/joint_tier.rs` use host-sim's plant): the reduced elastic joint of seed 002
//! eq. 2.35,
//!
//! M q̈ = τ + τ_ext,   B θ̈ = τ_m − τ − τ_f(θ̇),   τ = K(θ − q),
//!
//! integrated with RK4 (10 substeps per 1/3 ms tick, τ_m held), with the parameters of the
//! `one_link_elastic` preset (K = 100 N m/rad, B = 0.45 kg m², M = 7.1764 kg m²).
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use firmware::joint::{
    ControlWord, JointCommand, JointConfig, JointController, JointInput, JointOutput, Mode, SensorSample,
};

pub const RATE_HZ: f32 = 3000.0;

/// The one_link_elastic preset as the firmware sees it.
pub fn one_link_config() -> JointConfig {
    let model = shared_model::presets::one_link_elastic().unwrap().cast::<f32>();
    JointConfig::from_model(&model, 0, RATE_HZ).unwrap()
}

#[derive(Clone, Copy, Debug)]
pub struct TinyJoint {
    pub k: f64,
    pub b: f64,
    pub m: f64,
    pub coulomb: f64,
    pub viscous: f64,
    pub q: f64,
    pub qd: f64,
    pub theta: f64,
    pub thetad: f64,
    /// External link torque.
    pub tau_ext: f64,
    /// Link locked (q̇ = 0 forced).
    pub locked: bool,
    /// The motor's holding brake is engaged (θ̇ = 0 forced), as the controller commands it.
    pub brake: bool,
}

impl TinyJoint {
    pub fn one_link() -> Self {
        Self {
            k: 100.0,
            b: 0.45,
            m: 0.6864 + 6.49,
            coulomb: 0.0,
            viscous: 0.0,
            q: 0.0,
            qd: 0.0,
            theta: 0.0,
            thetad: 0.0,
            tau_ext: 0.0,
            locked: false,
            brake: false,
        }
    }

    pub fn tau(&self) -> f64 {
        self.k * (self.theta - self.q)
    }

    pub fn sample(&self) -> SensorSample {
        SensorSample::valid(self.theta as f32, self.tau() as f32)
    }

    fn rate(&self, x: [f64; 4], tau_m: f64) -> [f64; 4] {
        let [q, qd, th, thd] = x;
        let tau = self.k * (th - q);
        let f = self.viscous * thd + self.coulomb * (thd / 1e-3).tanh();
        let qdd = if self.locked {
            0.0
        } else {
            (tau + self.tau_ext) / self.m
        };
        let qd = if self.locked { 0.0 } else { qd };
        if self.brake {
            return [qd, qdd, 0.0, 0.0];
        }
        [qd, qdd, thd, (tau_m - tau - f) / self.b]
    }

    /// One 1/3 ms period with τ_m held.
    pub fn step(&mut self, tau_m: f64) {
        let n = 10;
        let h = 1.0 / f64::from(RATE_HZ) / n as f64;
        let mut x = [self.q, self.qd, self.theta, self.thetad];
        for _ in 0..n {
            let k1 = self.rate(x, tau_m);
            let a = |x: [f64; 4], k: [f64; 4], s: f64| core::array::from_fn::<f64, 4, _>(|i| x[i] + s * k[i]);
            let k2 = self.rate(a(x, k1, 0.5 * h), tau_m);
            let k3 = self.rate(a(x, k2, 0.5 * h), tau_m);
            let k4 = self.rate(a(x, k3, h), tau_m);
            x = core::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }
        [self.q, self.qd, self.theta, self.thetad] = x;
        if self.brake {
            self.thetad = 0.0;
        }
    }
}

pub fn command(cycle: u16, mode: Mode, enable: bool, torque_nm: f32) -> JointCommand {
    JointCommand {
        cycle,
        mode,
        control: ControlWord::empty().with_enable(enable),
        torque_nm,
        ..Default::default()
    }
}

/// Drives a controller and a tiny joint tick by tick; `cmd(tick)` gives the command of a tick.
pub struct Rig {
    pub ctrl: JointController,
    pub plant: TinyJoint,
    pub now: u32,
    pub cycle: u16,
    pub last: JointOutput,
}

impl Rig {
    pub fn new(cfg: JointConfig, plant: TinyJoint) -> Self {
        Self {
            ctrl: JointController::new(cfg).unwrap(),
            plant,
            now: 0,
            cycle: 0,
            last: JointOutput::default(),
        }
    }

    /// One tick with an explicit (possibly absent) command and sample.
    pub fn tick_with(&mut self, sample: SensorSample, command: Option<JointCommand>) -> JointOutput {
        let out = self.ctrl.tick(&JointInput {
            now: self.now,
            sample,
            command,
        });
        assert!(out.tau_m_nm.is_finite());
        assert!(
            out.amplifier_on || out.tau_m_nm == 0.0,
            "torque with the power stage off"
        );
        // A spring-applied brake closes within its closing time, while the motor still holds: it
        // has closed by the time the power stage goes off.
        self.plant.brake = out.brake_engaged && !out.amplifier_on;
        self.plant.step(f64::from(out.tau_m_nm));
        self.now = self.now.wrapping_add(1);
        self.last = out;
        out
    }

    /// One tick; a command (with the next cycle number) every third tick if `f` gives one.
    pub fn tick(&mut self, f: &mut dyn FnMut(u16) -> Option<JointCommand>) -> JointOutput {
        let cmd = if self.now.is_multiple_of(3) {
            self.cycle = self.cycle.wrapping_add(1);
            f(self.cycle)
        } else {
            None
        };
        let s = self.plant.sample();
        self.tick_with(s, cmd)
    }

    pub fn run(&mut self, ticks: u32, f: &mut dyn FnMut(u16) -> Option<JointCommand>) -> JointOutput {
        for _ in 0..ticks {
            self.tick(f);
        }
        self.last
    }

    /// Seeds, then enables in `mode` with torque `u` (enable low for a few cycles first).
    pub fn enable(&mut self, mode: Mode, u: f32) {
        self.run(12, &mut |c| Some(command(c, mode, false, u)));
        self.run(3, &mut |c| Some(command(c, mode, true, u)));
        assert_eq!(self.ctrl.node_state(), firmware::joint::NodeState::Enabled);
    }
}
