//! The faults of the command line, injected at their tick: in lockstep when
//! the world holds for them (its fault signal, acknowledged once done), in
//! realtime when the fleet's tick passes theirs.

use super::policy::{Gone, Verdict};
use super::watch::note_restart;
use super::{ipc_err, Supervisor};
use crate::error::RunError;
use crate::fault::{Fault, FaultKind, Target};
use crate::procs::{kill_now, wait_node};
use fleet_bus::msg::FaultSignal;
use fleet_bus::process;
use std::time::{Duration, Instant};

/// A fault of the command line, and whether it was injected.
pub(super) struct Injected {
    pub(super) fault: Fault,
    pub(super) done: bool,
}

impl Injected {
    pub(super) fn new(fault: Fault) -> Self {
        Injected { fault, done: false }
    }
}

impl Supervisor<'_> {
    /// Injects what is due: lockstep on the world's hold signal (every
    /// signal acknowledged, even a repeated one: the world is waiting),
    /// realtime by the newest tick.
    pub(super) fn inject_due(&mut self) -> Result<(), RunError> {
        let mut holds: Vec<FaultSignal> = Vec::new();
        let senders = &mut self.ports.senders;
        self.ports
            .fault
            .drain(|f, sender| {
                if senders.is(sender, process::WORLD_NODE) {
                    holds.push(*f)
                }
            })
            .map_err(ipc_err)?;
        for h in holds {
            let due = self
                .injected
                .get(h.index as usize)
                .filter(|i| !i.done && i.fault.tick == h.tick)
                .map(|i| i.fault);
            if let Some(f) = due {
                self.inject(&f)?;
                self.injected[h.index as usize].done = true;
            }
            self.ports.fault_ack.send(&h).map_err(ipc_err)?;
        }
        if !self.lockstep {
            for k in 0..self.injected.len() {
                let i = &self.injected[k];
                if !i.done && self.newest_tick >= i.fault.tick {
                    let f = i.fault;
                    self.inject(&f)?;
                    self.injected[k].done = true;
                }
            }
        }
        Ok(())
    }

    /// SIGKILLs or restarts a process now, or cuts or reconnects its host.
    fn inject(&mut self, f: &Fault) -> Result<(), RunError> {
        tracing::info!(
            target = f.target.label(),
            kind = f.kind.as_str(),
            at = f.at_s,
            "injecting fault"
        );
        match f.kind {
            FaultKind::Cut | FaultKind::Reconnect => {
                let r = self.host_run.as_mut().ok_or(RunError::CutWithoutHosts)?;
                let k = r.layout.host_of(f.target);
                match f.kind {
                    FaultKind::Cut => Ok(r.cut(k)?),
                    _ => Ok(r.reconnect(k)?),
                }
            }
            // Found, never scheduled.
            FaultKind::Hung | FaultKind::Died => Ok(()),
            FaultKind::Kill => {
                match self.kill(f.target) {
                    true => self.restart_killed(f),
                    // Gone already (its own death, which the watch judges).
                    false => Ok(()),
                }
            }
            FaultKind::Restart => self.restart(f),
        }
    }

    /// SIGKILLs every live process of `target`; whether there was one.
    fn kill(&mut self, target: Target) -> bool {
        let mut killed = false;
        for p in self
            .procs
            .iter_mut()
            .filter(|p| p.target == target && p.exit.is_none())
        {
            // Dead already but not yet reaped (killed from outside a
            // moment ago): that death is its own, recorded as `died` by
            // the watch; the scheduled kill finds no one.
            if let Ok(Some(st)) = p.child.try_wait() {
                p.exit = Some(st);
                continue;
            }
            p.expected_death = true;
            kill_now(p);
            killed = true;
        }
        killed
    }

    /// `--restart-policy on-failure` restarts a process `--kill` killed, as
    /// any other death: that is how a user tries the policy. The restart is
    /// made at once, within the fault's hold in lockstep, so the run stays
    /// deterministic (a `--restart` at the same tick does the same). The
    /// world is never restarted: its kill ends the run.
    fn restart_killed(&mut self, f: &Fault) -> Result<(), RunError> {
        if f.target == Target::World {
            return Ok(());
        }
        let name = f.target.label();
        if let Verdict::Restart { n, .. } =
            self.restarts.failed(&name, Instant::now(), Gone::Killed)
        {
            note_restart(self.show, &name, n, Duration::ZERO, "killed by --kill");
            self.fleet.cleanup_dead_nodes();
            let again = Fault {
                kind: FaultKind::Restart,
                ..*f
            };
            self.restart(&again)?;
            self.unplanned.push(again);
        }
        Ok(())
    }

    /// Starts a fresh process for the target of `f`, and waits for its node.
    fn restart(&mut self, f: &Fault) -> Result<(), RunError> {
        if self
            .procs
            .iter()
            .any(|p| p.target == f.target && p.exit.is_none())
        {
            // Scheduled for a process that was to die first (killed from
            // outside, say) but did not: nothing to restart.
            tracing::warn!(
                target = f.target.label(),
                at = f.at_s,
                "restart: the process is still running; nothing to restart"
            );
            return Ok(());
        }
        let name = match f.target {
            Target::Vehicle(i) => process::vehicle_node(i),
            Target::Coordinator => process::COORDINATOR_NODE.to_string(),
            Target::World => unreachable!("refused by the command line"),
        };
        self.spawn(f.target, f.target == Target::Coordinator)?;
        if !wait_node(self.fleet, &name, Duration::from_secs(20)) {
            return Err(RunError::RestartTimeout(name));
        }
        Ok(())
    }
}
