//! The scenario's timeline as the application on the central controller runs it: the first
//! command and the enable once the joints report valid sensors, then the timed commands once
//! every joint is enabled. One implementation for the in-process world and the HIL's Cartesian
//! process, called right before the master's task of each cycle with the feedback that task will
//! see, so both runs give the task the same commands at the same cycles.

use firmware::cartesian::{CartesianTask, JointFeedback, NodeState};

use super::build::{Setup, apply};
use super::run::CommandOutcome;
use crate::scenario::Scenario;

/// How long the task may go without feedback before the first command counts as refused (s).
const START_WINDOW_S: f64 = 0.1;

/// Where the timeline is.
#[derive(Debug, Default)]
pub struct Timeline {
    next: usize,
    started: bool,
    running: bool,
    /// The timed commands applied so far.
    pub commands: Vec<CommandOutcome>,
    /// The first disagreement with the scenario (a command accepted that should be refused, or
    /// the other way round; the first command refused).
    pub error: Option<String>,
    /// The run cannot go on (the first command was refused).
    pub fatal: bool,
}

impl Timeline {
    /// Nothing applied yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Every joint has reported Enabled once (the brakes are off).
    pub fn running(&self) -> bool {
        self.running
    }

    /// Before the task of the cycle at time `t_s` (s) with the feedback `fb` the task will see.
    pub fn before_task<const N: usize>(
        &mut self,
        s: &Scenario,
        setup: &mut Setup<N>,
        task: &mut CartesianTask<N>,
        fb: &[JointFeedback; N],
        t_s: f64,
    ) {
        if self.fatal {
            return;
        }
        self.running |= fb.iter().all(|f| f.health == NodeState::Enabled);
        if !self.started {
            // As soon as the joints report valid sensors the task can take its first command,
            // then it enables them.
            if !task.configuration_known() {
                if t_s >= START_WINDOW_S {
                    self.error = Some("the joints never reported valid sensors".into());
                    self.fatal = true;
                }
                return;
            }
            match task.command(&setup.command) {
                Ok(()) => {
                    task.enable();
                    self.started = true;
                }
                Err(r) => {
                    self.error = Some(format!("initial command rejected: {r:?}"));
                    self.fatal = true;
                    return;
                }
            }
        }
        while let Some(tc) = s
            .commands
            .get(self.next)
            .filter(|c| self.running && c.t_s <= t_s + 1e-9)
        {
            let cmd = apply(&setup.command, tc, &setup.tool0);
            let result = task.command(&cmd);
            let accepted = result.is_ok();
            if accepted {
                setup.command = cmd;
            }
            if accepted == tc.expect_reject {
                self.error.get_or_insert(format!(
                    "command at t = {} s was {} (expected {})",
                    tc.t_s,
                    match &result {
                        Ok(()) => "accepted".to_string(),
                        Err(r) => format!("rejected: {r:?}"),
                    },
                    if tc.expect_reject { "a rejection" } else { "acceptance" }
                ));
            }
            self.commands.push(CommandOutcome {
                t_s: tc.t_s,
                accepted,
                reject: result.err().map(|r| format!("{r:?}")),
                expect_reject: tc.expect_reject,
            });
            self.next += 1;
        }
    }
}
