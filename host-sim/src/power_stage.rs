//! The joints' power stages and brakes as the plant sees them: the motor torque each joint node
//! last commanded, its brake, and the power stage's own watchdog. One type for the in-process
//! world and the HIL's simulator process, so both apply the nodes' outputs the same way.
//!
//! Brakes are engaged at the start and released together once every joint node has released its
//! brake (every joint enabled). After that a node's brake request (its power stage off: a stop
//! that parked, a fault reaction that ended, disabled) engages that joint's brake, and the
//! watchdog engages a silent joint's brake and cuts its torque (a dead or frozen node, as a motor
//! drive's own watchdog does after `timeout` ticks); neither happens in a fault-free run.

use crate::plant::MotorCommand;

/// The power stage of every joint.
#[derive(Clone, Debug)]
pub struct PowerStage {
    commands: Vec<MotorCommand>,
    brakes: Vec<bool>,
    brakes_on: bool,
    enabled: Vec<bool>,
    silent: Vec<u32>,
    missing: Vec<u64>,
    cut: Vec<Option<u64>>,
    timeout: u32,
}

impl PowerStage {
    /// `n` joints; `brakes`: engaged at the start (released once every joint is enabled);
    /// `timeout`: ticks without a command before a joint's stage cuts its torque and brakes.
    pub fn new(n: usize, brakes: bool, timeout: u32) -> Self {
        Self {
            commands: vec![MotorCommand::default(); n],
            brakes: vec![brakes; n],
            brakes_on: brakes,
            enabled: vec![false; n],
            silent: vec![0; n],
            missing: vec![0; n],
            cut: vec![None; n],
            timeout: timeout.max(1),
        }
    }

    /// Joint `j`'s node commanded `tau_m` this tick and asks for its brake (`brake`: its power
    /// stage is off); `fresh[j]` records that it spoke.
    pub fn take(&mut self, j: usize, tau_m: f64, brake: bool, fresh: &mut [bool]) {
        let (Some(c), Some(e), Some(f)) = (self.commands.get_mut(j), self.enabled.get_mut(j), fresh.get_mut(j)) else {
            return;
        };
        *c = MotorCommand { tau_m };
        *e = !brake;
        if !self.brakes_on
            && let Some(b) = self.brakes.get_mut(j)
        {
            *b = brake;
        }
        *f = true;
    }

    /// Ends tick `k`: joints without a fresh command count towards the watchdog. Returns the
    /// mask of the silent joints.
    pub fn end_tick(&mut self, k: u64, fresh: &[bool]) -> u32 {
        if self.brakes_on && fresh.iter().zip(&self.enabled).all(|(f, e)| *f && *e) {
            self.brakes_on = false;
            self.brakes.iter_mut().for_each(|b| *b = false);
        }
        let mut missing = 0u32;
        for (j, f) in fresh.iter().enumerate().take(self.commands.len()) {
            if *f {
                self.silent[j] = 0;
                continue;
            }
            self.silent[j] = self.silent[j].saturating_add(1);
            self.missing[j] += 1;
            missing |= 1 << j.min(31);
            if self.silent[j] >= self.timeout {
                self.commands[j] = MotorCommand::default();
                self.brakes[j] = true;
                self.cut[j].get_or_insert(k);
            }
        }
        missing
    }

    /// The torques to apply.
    pub fn commands(&self) -> &[MotorCommand] {
        &self.commands
    }

    /// The brakes.
    pub fn brakes(&self) -> &[bool] {
        &self.brakes
    }

    /// The start's brakes are still on (not every joint enabled yet).
    pub fn holding_at_start(&self) -> bool {
        self.brakes_on
    }

    /// Ticks each joint was silent.
    pub fn missing(&self) -> &[u64] {
        &self.missing
    }

    /// The tick each joint's stage cut its torque (watchdog), if it did.
    pub fn cut(&self) -> &[Option<u64>] {
        &self.cut
    }
}
