//! The deterministic co-simulation of a whole shot: the host's engines (the
//! receive loop, the control loop, the lockstep simulator) and the rig's
//! nodes stepped together in one thread on one simulated clock, over the
//! in-process virtual bus.
//!
//! The model is copper-rs's sim mode: the same code as a real shot runs —
//! [`crate::runner`]'s supervisor, [`Rx`], [`CtlLoop`], [`Lockstep`], the
//! mock rig's tick — and only what touches the OS differs: there is no OS
//! timer and no thread per engine. Where the supervisor of a real shot
//! sleeps, it calls [`HostWorld::advance`], which moves the simulated clock
//! in order through every event due in that span:
//!
//! ```text
//!   for each instant t, in time order (rig ticks, control ticks, the end):
//!     clock := t
//!     every rig node due at t wakes (reads the bus, steps, sends)
//!     the receive loop drains what the bus delivered by t
//!     the control loop runs its period if t is on its tick grid,
//!       and the lockstep simulator takes what it handed over
//! ```
//!
//! The bus itself ([`Vbus::in_process`]) arbitrates by identifier and
//! delivers each frame at the end of its bit time on the simulated clock,
//! so latencies, bus load and the order of frames are those of a real bus.
//! Nothing here reads the OS clock or sleeps: a shot gives the same record,
//! to the bit, on a quiet and on a loaded machine, as fast as it computes.
//! The recorder's writer still runs on its own thread (file I/O only); in a
//! co-simulated shot every producer waits for room instead of dropping, so
//! a slow disk slows the simulation and never changes its result.

use std::sync::Arc;
use std::time::Duration;

use sled_can::clock::{Clock, ManualClock, Timestamp};
use sled_can::sim::SimNode;
use sled_can::vbus::{BusConfig, Vbus};
use sled_can::{OpenOptions, Transport};

use crate::ctl::{CtlIo, CtlLoop, CtlReport, TickGrid};
use crate::error::Result;
use crate::lockstep::{Lockstep, LockstepSummary};
use crate::msg::SimInput;
use crate::rt::{RtGrant, Wake};
use crate::rx::{Rx, RxSummary};

/// The bus name a co-simulated shot reports (its record's bus topic).
pub const BUS_NAME: &str = "vbus:cosim";

/// Where the simulated clock starts: far from zero (no shot time goes
/// negative) and 0.4 ms off the control loop's 1 ms grid, so the rig's
/// ticks fall between the host's, as two free-running boards' would.
pub const CLOCK_START_NS: u64 = 1_000_000_000_000 + 400_000;

/// The world of a co-simulation: its clock, its bus and the rig's nodes.
/// The host's side joins it for one shot at a time ([`crate::runner::run_shot_cosim`]).
#[derive(Debug)]
pub struct CoSim {
    clock: Arc<ManualClock>,
    bus: Arc<Vbus>,
    nodes: Vec<Box<dyn SimNode>>,
    /// Nodes that ended with an error, and why (they are woken no more).
    ended: Vec<Option<String>>,
    /// A stall of the host's control loop (start after the fire, length).
    control_stall: Option<(Duration, Duration)>,
}

impl CoSim {
    /// An empty world on a bus of `config`, its clock at [`CLOCK_START_NS`].
    pub fn new(config: BusConfig) -> Result<CoSim> {
        let clock = Arc::new(ManualClock::new(Timestamp::from_nanos(CLOCK_START_NS)));
        let bus = Vbus::in_process(config, clock.clone())?;
        Ok(CoSim {
            clock,
            bus,
            nodes: Vec::new(),
            ended: Vec::new(),
            control_stall: None,
        })
    }

    /// The simulated clock.
    pub fn clock(&self) -> Arc<dyn Clock> {
        self.clock.clone()
    }

    /// Its reading, ns.
    pub fn now_ns(&self) -> u64 {
        self.clock.now().as_nanos()
    }

    /// The bus (to inject bus faults from a test).
    pub fn bus(&self) -> &Arc<Vbus> {
        &self.bus
    }

    /// A new member of the bus.
    pub fn join(&self) -> Result<Box<dyn Transport>> {
        Ok(Box::new(self.bus.join(OpenOptions::default())?))
    }

    /// Adds a node; it is woken from its [`SimNode::next_wake`] on.
    pub fn add_node(&mut self, node: Box<dyn SimNode>) {
        self.nodes.push(node);
        self.ended.push(None);
    }

    /// Stalls the host's control loop for `length`, starting `after` the
    /// fire (a fault-matrix row: the thread descheduled, or the machine
    /// paused): the tick it was asleep for runs late, at the stall's end,
    /// and the next wake-up skips to the last deadline due and counts the
    /// ticks between as missed, as the OS timer (`rt::Periodic`) does.
    /// The receive loop and the rig go on.
    pub fn stall_control_after_fire(&mut self, after: Duration, length: Duration) {
        self.control_stall = Some((after, length));
    }

    /// The nodes, in the order they were added.
    pub fn nodes(&self) -> &[Box<dyn SimNode>] {
        &self.nodes
    }

    /// Why a node ended, for each node that did.
    pub fn node_errors(&self) -> impl Iterator<Item = &str> {
        self.ended.iter().flatten().map(String::as_str)
    }

    /// The earliest wake-up any live node asks for.
    fn next_node_wake(&self) -> Option<u64> {
        self.nodes
            .iter()
            .zip(&self.ended)
            .filter(|(_, e)| e.is_none())
            .map(|(n, _)| n.next_wake().as_nanos())
            .min()
    }

    /// Moves the clock to `t_ns` (never back) and wakes every node due.
    fn wake_nodes_at(&mut self, t_ns: u64) {
        if t_ns > self.now_ns() {
            self.clock.set(Timestamp::from_nanos(t_ns));
        }
        for (node, ended) in self.nodes.iter_mut().zip(self.ended.iter_mut()) {
            if ended.is_some() {
                continue;
            }
            // A node that asks for a time already past is woken now, once.
            if node.next_wake().as_nanos() <= t_ns {
                if let Err(e) = node.wake(Timestamp::from_nanos(t_ns)) {
                    *ended = Some(e);
                } else if node.next_wake().as_nanos() <= t_ns {
                    // A node that does not move its next wake-up on would
                    // stop simulated time: it is ended, and says why.
                    *ended = Some(format!(
                        "the node asked to be woken at {} ns again after running then: it would stop simulated time",
                        node.next_wake().as_nanos()
                    ));
                }
            }
        }
    }

    /// Advances a world with no host in it (a test's rig on its own).
    pub fn run_for(&mut self, d: Duration) {
        let until = self.now_ns() + d.as_nanos() as u64;
        while let Some(t) = self.next_node_wake().filter(|t| *t <= until) {
            self.wake_nodes_at(t);
        }
        self.wake_nodes_at(until);
    }
}

/// The host's engines of one shot on a [`CoSim`]: what the threads of a
/// real shot run, stepped by [`HostWorld::advance`].
pub struct HostWorld<'w> {
    world: &'w mut CoSim,
    rx: Option<Rx>,
    rx_sum: Option<RxSummary>,
    ctl: Option<(CtlLoop, CtlIo)>,
    ctl_report: Option<CtlReport>,
    lockstep: Option<(Lockstep, rtrb::Consumer<SimInput>)>,
    grid: TickGrid,
    /// The next control tick, counted like the OS timer's (1 at one period
    /// after the grid's start).
    next_tick: u64,
    /// A wake-up that runs late (after a control stall), when it is due.
    late_wake: Option<Wake>,
    /// The control loop is asked to stop (its worker's stop request on a
    /// thread).
    stopping: bool,
}

impl std::fmt::Debug for HostWorld<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HostWorld")
            .field("now_ns", &self.world.now_ns())
            .field("next_tick", &self.next_tick)
            .finish_non_exhaustive()
    }
}

impl<'w> HostWorld<'w> {
    pub fn new(
        world: &'w mut CoSim,
        rx: Rx,
        ctl: (CtlLoop, CtlIo),
        lockstep: (Lockstep, rtrb::Consumer<SimInput>),
        grid: TickGrid,
    ) -> Self {
        HostWorld {
            world,
            rx: Some(rx),
            rx_sum: None,
            ctl: Some(ctl),
            ctl_report: None,
            lockstep: Some(lockstep),
            grid,
            next_tick: 1,
            late_wake: None,
            stopping: false,
        }
    }

    /// The simulated clock's reading, ns.
    pub fn now_ns(&self) -> u64 {
        self.world.now_ns()
    }

    fn next_ctl_ns(&self) -> Option<u64> {
        self.ctl.as_ref()?;
        Some(match self.late_wake {
            Some(w) => w.woke_ns,
            None => self.grid.start_ns + self.next_tick * self.grid.period_ns,
        })
    }

    /// Runs every event of the next `d` of simulated time, in order (the
    /// module's doc), and leaves the clock at its end.
    pub fn advance(&mut self, d: Duration) {
        let until = self.now_ns() + d.as_nanos() as u64;
        loop {
            let next = [self.world.next_node_wake(), self.next_ctl_ns()]
                .into_iter()
                .flatten()
                .filter(|t| *t <= until)
                .min();
            let Some(t) = next else { break };
            self.step_at(t);
        }
        self.step_at(until);
    }

    fn step_at(&mut self, t_ns: u64) {
        self.world.wake_nodes_at(t_ns);
        self.drain_rx();
        if self.next_ctl_ns().is_some_and(|due| due <= t_ns) {
            let wake = match self.late_wake.take() {
                Some(w) => w,
                None => {
                    let period = self.grid.period_ns;
                    let now_ns = self.world.now_ns();
                    let mut tick = self.next_tick;
                    let mut deadline_ns = self.grid.start_ns + tick * period;
                    if let Some((from, to)) = self.stall_window()
                        && (from..to).contains(&deadline_ns)
                    {
                        // Stalled while asleep for this tick: the thread
                        // wakes at the stall's end, late for it, and runs it
                        // then (as `Periodic::wait` returns it); the next
                        // wake-up finds the ticks since missed.
                        self.late_wake = Some(Wake {
                            tick,
                            deadline_ns,
                            woke_ns: to,
                            missed: 0,
                        });
                        self.next_tick = tick + 1;
                        return;
                    }
                    // Past more than one deadline (after a stall): skip to
                    // the last one due and count the rest missed, keeping
                    // the phase, as `Periodic::wait` does.
                    let mut missed = 0;
                    if now_ns > deadline_ns + period {
                        missed = (now_ns - deadline_ns) / period;
                        tick += missed;
                        deadline_ns = self.grid.start_ns + tick * period;
                    }
                    self.next_tick = tick + 1;
                    Wake {
                        tick,
                        deadline_ns,
                        woke_ns: deadline_ns.max(now_ns),
                        missed,
                    }
                }
            };
            if let Some((lp, io)) = self.ctl.as_mut() {
                let now = self.world.now_ns();
                if !lp.period(io, &wake, || now, self.stopping) {
                    self.end_ctl();
                }
            }
            if let Some((sim, input)) = self.lockstep.as_mut() {
                sim.drain(input);
            }
        }
    }

    /// The control stall's span on the clock, once the fire is known.
    fn stall_window(&self) -> Option<(u64, u64)> {
        let (after, length) = self.world.control_stall?;
        let (lp, _) = self.ctl.as_ref()?;
        match lp.controller().phase() {
            crate::ctl::Phase::Flying { t0_ns, .. } => {
                let from = t0_ns + after.as_nanos() as u64;
                Some((from, from + length.as_nanos() as u64))
            }
            _ => None,
        }
    }

    fn drain_rx(&mut self) {
        if let Some(rx) = self.rx.as_mut()
            && !rx.drain_now()
            && let Some(rx) = self.rx.take()
        {
            self.rx_sum = Some(rx.finish());
        }
    }

    fn end_ctl(&mut self) {
        if let Some((lp, _io)) = self.ctl.take() {
            let mut report = lp.report(RtGrant::default());
            // The allocation counter is per thread, and here the thread runs
            // the whole world: its count would not be the control loop's.
            report.allocations_after_start = None;
            self.ctl_report = Some(report);
        }
    }

    /// Ends the shot's engines (the control loop first: it is asked to
    /// stop and runs its last period; then the receive loop and the
    /// simulator) and returns their reports, as the stops of a real shot's
    /// workers do.
    pub fn finish(&mut self) -> (Option<CtlReport>, RxSummary, LockstepSummary) {
        self.stopping = true;
        // The control loop sees the stop request on its next tick.
        for _ in 0..4 {
            if self.ctl.is_none() {
                break;
            }
            self.advance(Duration::from_nanos(self.grid.period_ns));
        }
        self.end_ctl();
        let rx_sum = match self.rx.take() {
            Some(mut rx) => {
                rx.drain_now();
                rx.finish()
            }
            None => self.rx_sum.take().unwrap_or_default(),
        };
        let sim_sum = match self.lockstep.take() {
            Some((mut sim, mut input)) => {
                sim.drain(&mut input);
                sim.finish()
            }
            None => LockstepSummary::default(),
        };
        (self.ctl_report.take(), rx_sum, sim_sum)
    }
}
