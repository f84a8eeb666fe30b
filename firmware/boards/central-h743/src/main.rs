//! Central-controller image for the STM32H743 (docs/flashing.md): the bus master running the
//! 1 kHz Cartesian impedance task of the lwr2.
//!
//! | task | trigger | priority | does |
//! |---|---|---|---|
//! | `cartesian_tick` | TIM2 update (cycle start) and compare 1 (700 µs later), 1 kHz | 3 (highest) | at the cycle start queue SYNC(n); at 700 µs, when the joints' STATE(n) are in, take them, run `CartesianTask::tick`, queue the frames tagged n + 1 (before SYNC(n + 1)) |
//! | `can_rx` | FDCAN1 line 0 (RX FIFO 0) | 2 | decode and validate the joints' STATE frames, queue them for the tick |
//! | `can_tx` | FDCAN1 line 1 (TX complete), pended by the tick | 1 | move queued frames into the TX FIFO |
//!
//! Lock-free single-producer single-consumer queues (heapless `spsc`) are the only link between
//! the tasks. The task holds the current pose with a Cartesian impedance (2000 N/m, 200 N m/rad,
//! ξ = 0.7) once all seven joints report Ready; a host link for other commands is not part of
//! this image.
#![no_std]
#![no_main]

mod board;
mod link;
mod panic;

use defmt_rtt as _;

#[rtic::app(device = stm32h7xx_hal::stm32, peripherals = true, dispatchers = [])]
mod app {
    use core::sync::atomic::{AtomicU32, Ordering};

    use fdcan::interrupt::Interrupt;
    use firmware::cartesian::command::{CartesianCommand, Command, NodeState};
    use firmware::cartesian::{CartesianConfig, CartesianTask};
    use heapless::spsc::{Consumer, Producer, Queue};
    use shared_model::wire::CommandTx;
    use shared_model::wire::frame::Frame;
    use shared_model::wire::joint::JointState;

    use crate::board::{self, BusControl, BusRx, BusTx, TICK_HZ, TickTimer};
    use crate::link::{self, JOINTS, JointStates, StateLink};

    /// Joint replies waiting for the tick (7 per cycle, two cycles).
    const STATE_QUEUE: usize = 16;
    /// Frames waiting for the transmitter (SYNC + 1 command or gains frame per cycle).
    const TX_QUEUE: usize = 8;

    /// Ticks since start, for the receive task's clock (written by the tick only).
    static TICKS: AtomicU32 = AtomicU32::new(0);

    #[shared]
    struct Shared {}

    #[local]
    struct Local {
        tick_timer: TickTimer,
        task: CartesianTask<JOINTS>,
        commanded: bool,
        cycle: u16,
        command_tx: CommandTx,
        states: JointStates,
        states_in: Consumer<'static, (u8, JointState)>,
        frames_out: Producer<'static, Frame>,
        bus_control: BusControl,
        bus_rx: BusRx,
        link: StateLink,
        states_out: Producer<'static, (u8, JointState)>,
        bus_tx: BusTx,
        frames_in: Consumer<'static, Frame>,
    }

    #[init(local = [
        state_queue: Queue<(u8, JointState), STATE_QUEUE> = Queue::new(),
        tx_queue: Queue<Frame, TX_QUEUE> = Queue::new(),
    ])]
    fn init(cx: init::Context) -> (Shared, Local) {
        defmt::info!("central controller on STM32H743: bring-up");
        let board::Board {
            tick_timer,
            bus: (bus_control, bus_rx, bus_tx),
        } = board::init(cx.device);
        let task = shared_model::presets::lwr2()
            .ok()
            .and_then(|m| CartesianTask::new(CartesianConfig::from_model(&m.cast::<f32>())).ok());
        let Some(task) = task else {
            defmt::error!("no valid Cartesian configuration; not commanding");
            board::stop_commanding();
            panic!("no Cartesian configuration");
        };
        let (states_out, states_in) = cx.local.state_queue.split();
        let (frames_out, frames_in) = cx.local.tx_queue.split();
        defmt::info!("central controller: running, tick {} Hz", TICK_HZ);
        (
            Shared {},
            Local {
                tick_timer,
                task,
                commanded: false,
                cycle: 0,
                command_tx: CommandTx::new(),
                states: JointStates::new(),
                states_in,
                frames_out,
                bus_control,
                bus_rx,
                link: StateLink::new(),
                states_out,
                bus_tx,
                frames_in,
            },
        )
    }

    /// The 1 kHz cycle (`shared_model::wire::schedule`): SYNC(n) at the cycle start; the
    /// Cartesian task at 700 µs on the STATE(n) the joints sent after their phase-0 tick, its
    /// frames tagged n + 1 on the bus before SYNC(n + 1). Owns the task state: no locks.
    #[task(binds = TIM2, priority = 3, local = [tick_timer, task, commanded, cycle, command_tx, states, states_in, frames_out])]
    fn cartesian_tick(cx: cartesian_tick::Context) {
        let l = cx.local;
        let events = board::take_tick_events(l.tick_timer);
        if events.cycle_start {
            *l.cycle = l.cycle.wrapping_add(1);
            link::queue_sync(*l.cycle, l.frames_out);
            TICKS.store(TICKS.load(Ordering::Relaxed).wrapping_add(1), Ordering::Relaxed);
        }
        if events.task_start {
            let cycle = *l.cycle;
            l.states.update(l.states_in);
            let fb = l.states.feedback(cycle);
            if !*l.commanded && fb.iter().all(|j| j.health == NodeState::Ready) {
                // All joints up: hold the current pose, then enable.
                let cmd = CartesianCommand::diagonal([2000.0, 2000.0, 2000.0, 200.0, 200.0, 200.0]);
                *l.commanded = l.task.command(&Command::Cartesian(cmd)).is_ok();
                if *l.commanded {
                    l.task.enable();
                }
            }
            let out = l.task.tick(&fb);
            link::queue_commands(l.command_tx, cycle.wrapping_add(1), &out, l.frames_out);
        }
        rtic::pend(stm32h7xx_hal::stm32::Interrupt::FDCAN1_IT1);
    }

    /// Frames in: validated joint STATE frames for the tick.
    #[task(binds = FDCAN1_IT0, priority = 2, local = [bus_control, bus_rx, link, states_out])]
    fn can_rx(cx: can_rx::Context) {
        let l = cx.local;
        l.bus_control.clear_interrupt(Interrupt::RxFifo0NewMsg);
        let now_us = u64::from(TICKS.load(Ordering::Relaxed)) * 1_000_000 / u64::from(TICK_HZ);
        link::receive_all(l.link, l.bus_rx, now_us, l.states_out);
    }

    /// Frames out: SYNC and commands, in order, as the TX FIFO has room.
    #[task(binds = FDCAN1_IT1, priority = 1, local = [bus_tx, frames_in])]
    fn can_tx(cx: can_tx::Context) {
        cx.local.bus_tx.clear_transmission_completed_flag();
        link::transmit_queued(cx.local.bus_tx, cx.local.frames_in);
    }
}
