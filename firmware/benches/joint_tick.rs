//! Host cost of one joint tick (criterion). Each scenario first records 300 ticks (0.1 s) of a
//! closed loop between the controller and a one-joint elastic plant (lwr2 joint 1 parameters,
//! link inertia 2 kg m², RK4), then times the replay of those 300 ticks from the recorded start
//! state; the replay is bit-identical to the recording, so every tick runs the path it ran in the
//! loop. Reported: time per 300 ticks (divide by 300 for one tick; criterion also prints the
//! throughput in ticks/s).
//!
//! Run: `cargo bench -p firmware --bench joint_tick -- --warm-up-time 1 --measurement-time 2`
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use firmware::joint::{
    ControlWord, JointCommand, JointConfig, JointController, JointInput, Mode, NodeState, SensorSample,
};

const TICKS: usize = 300;
const DT: f64 = 1.0 / 3000.0;

struct Joint {
    k: f64,
    b: f64,
    m: f64,
    x: [f64; 4],
}

impl Joint {
    fn rate(&self, x: [f64; 4], tau_m: f64) -> [f64; 4] {
        let tau = self.k * (x[2] - x[0]);
        [x[1], tau / self.m, x[3], (tau_m - tau) / self.b]
    }
    fn step(&mut self, tau_m: f64) {
        let h = DT / 4.0;
        for _ in 0..4 {
            let x = self.x;
            let add = |k: [f64; 4], s: f64| core::array::from_fn::<f64, 4, _>(|i| x[i] + s * k[i]);
            let k1 = self.rate(x, tau_m);
            let k2 = self.rate(add(k1, 0.5 * h), tau_m);
            let k3 = self.rate(add(k2, 0.5 * h), tau_m);
            let k4 = self.rate(add(k3, h), tau_m);
            self.x = core::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }
    }
    fn sample(&self) -> SensorSample {
        SensorSample::valid(self.x[2] as f32, (self.k * (self.x[2] - self.x[0])) as f32)
    }
}

fn config() -> JointConfig {
    let model = shared_model::presets::lwr2().unwrap().cast::<f32>();
    let mut cfg = JointConfig::from_model(&model, 0, 3000.0).unwrap();
    cfg.supervision.stop_delay_s = 0.02;
    cfg
}

fn command(cycle: u16, mode: Mode, enable: bool, t: f64) -> JointCommand {
    JointCommand {
        cycle,
        mode,
        control: ControlWord::empty().with_enable(enable),
        torque_nm: (10.0 * (2.0 * core::f64::consts::PI * 5.0 * t).sin()) as f32,
        theta_d_rad: (0.02 * (2.0 * core::f64::consts::PI * 2.0 * t).sin()) as f32,
        gravity_nm: 0.0,
        stiffness_nm_per_rad: 4000.0,
        damping_nms_per_rad: 50.0,
    }
}

/// Runs the loop to Enabled in `mode`, then records TICKS ticks; `silent_after` stops the
/// commands after that many recorded ticks (watchdog → Hold → controlled stop).
fn record(mode: Mode, silent_after: usize) -> (JointController, Vec<JointInput>, NodeState) {
    let mut ctrl = JointController::new(config()).unwrap();
    let mut plant = Joint {
        k: 8000.0,
        b: 1.836,
        m: 2.0,
        x: [0.0; 4],
    };
    let mut cycle = 0u16;
    let mut now = 0u32;
    let mut tick = |ctrl: &mut JointController, plant: &mut Joint, enable: bool, send: bool| {
        let t = f64::from(now) * DT;
        let cmd = (send && now.is_multiple_of(3)).then(|| {
            cycle = cycle.wrapping_add(1);
            command(cycle, mode, enable, t)
        });
        let input = JointInput {
            now,
            sample: plant.sample(),
            command: cmd,
        };
        let out = ctrl.tick(&input);
        plant.step(f64::from(out.tau_m_nm));
        now += 1;
        (input, out)
    };
    for k in 0..600 {
        tick(&mut ctrl, &mut plant, k >= 12, true);
    }
    assert_eq!(ctrl.node_state(), NodeState::Enabled);
    let start = ctrl.clone();
    let mut inputs = Vec::with_capacity(TICKS);
    let mut last = NodeState::Disabled;
    for k in 0..TICKS {
        let (input, out) = tick(&mut ctrl, &mut plant, true, k < silent_after);
        inputs.push(input);
        last = out.report.node_state;
        assert!(out.report.fault_count == 0, "{:?}", out.report);
    }
    (start, inputs, last)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("joint_tick");
    g.throughput(Throughput::Elements(TICKS as u64));
    let cases = [
        ("torque_mode", Mode::Torque, TICKS, NodeState::Enabled),
        ("impedance_mode", Mode::Impedance, TICKS, NodeState::Enabled),
        ("watchdog_hold_then_stop", Mode::Torque, 30, NodeState::Hold),
    ];
    for (name, mode, silent_after, end_state) in cases {
        let (start, inputs, last) = record(mode, silent_after);
        assert_eq!(last, end_state, "{name}");
        g.bench_function(name, |b| {
            b.iter_batched_ref(
                || start.clone(),
                |ctrl| {
                    for input in &inputs {
                        black_box(ctrl.tick(black_box(input)));
                    }
                },
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
