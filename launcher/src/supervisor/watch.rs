//! Watching the processes: the watchdog that finds one that neither
//! answers nor dies, the deaths nobody asked for, and the restarts the
//! policy schedules for both.

use super::policy::{Gone, Verdict};
use super::{ipc_err, Supervisor};
use crate::error::RunError;
use crate::fault::{Fault, FaultKind, Target};
use crate::procs::{failure_note, kill_now};
use fleet_bus::process;
use std::time::{Duration, Instant};

impl Supervisor<'_> {
    /// New processes in, heartbeats in (the world's carries its tick, by
    /// which realtime faults fall due when no coordinator's status comes),
    /// hung processes killed and, but for the world, restarted if the
    /// policy says so.
    pub(super) fn watch(&mut self) -> Result<(), RunError> {
        // The watchdog watches the processes of this host (across hosts,
        // those of the others are judged by their link).
        let layout = self.plan.layout.as_ref();
        for p in &self.procs[self.watched..] {
            if layout.is_none_or(|l| l.host_of(p.target) == 0) {
                self.watchdog.started(&p.target.label());
            }
        }
        self.watched = self.procs.len();
        let (senders, watchdog, newest) = (
            &mut self.ports.senders,
            &mut self.watchdog,
            &mut self.newest_tick,
        );
        // The world at its last tick measures the whole run before it
        // exits: it has a grace that grows with the run.
        let ticks = self.plan.sc.ticks();
        let finishing = super::watchdog::FINISH_GRACE
            + super::watchdog::FINISH_GRACE_PER_TICK
                .saturating_mul(ticks.min(u32::MAX as u64) as u32);
        self.ports
            .heartbeats
            .drain(|hb, sender| {
                if let Some(name) = senders.name_of(sender) {
                    if name == process::WORLD_NODE {
                        *newest = (*newest).max(hb.tick);
                        if hb.tick + 1 >= ticks {
                            watchdog.heard_finishing(&name, finishing);
                            return;
                        }
                    }
                    watchdog.heard(&name);
                }
            })
            .map_err(ipc_err)?;
        self.watchdog.poll();
        for (name, silence) in self.watchdog.hung() {
            self.hung(&name, silence);
        }
        Ok(())
    }

    /// Kills process `name`, found hung after `silence`.
    fn hung(&mut self, name: &str, silence: Duration) {
        let Some(p) = self
            .procs
            .iter_mut()
            .find(|p| p.exit.is_none() && p.target.label() == name)
        else {
            return;
        };
        let target = p.target;
        p.expected_death = true;
        kill_now(p);
        let fault = Fault::at_tick(target, FaultKind::Hung, self.newest_tick, self.plan.sc.dt);
        let at = fault.at_s;
        tracing::warn!(
            process = name,
            silence_s = silence.as_secs_f64(),
            at_s = at,
            "hung: no heartbeat within --hang-timeout; killed"
        );
        if self.show {
            eprintln!(
                "\n{name} hung (no heartbeat for {:.1} s): killed at t = {at:.2} s",
                silence.as_secs_f64()
            );
        }
        self.unplanned.push(fault);
        if target == Target::World {
            self.world_hung = Some(silence.as_secs_f64());
        } else if let Verdict::Restart { after, n } =
            self.restarts.failed(name, Instant::now(), Gone::Hung)
        {
            note_restart(self.show, name, n, after, "hung");
            self.due.push((Instant::now() + after, target));
        }
    }

    /// A vehicle or the coordinator that died unasked: restarted if the
    /// policy says so; otherwise killed from outside (`kill -9` by hand) is
    /// a fault the fleet survives, like `--kill`, and an exit with an error
    /// fails the run (the first such error).
    pub(super) fn deaths(&mut self) -> Option<RunError> {
        use std::os::unix::process::ExitStatusExt;
        let mut failed: Option<RunError> = None;
        let (dt, tick) = (self.plan.sc.dt, self.newest_tick);
        for p in self
            .procs
            .iter_mut()
            .filter(|p| p.exit.is_some() && !p.expected_death && p.target != Target::World)
        {
            let st = p.exit.expect("exited");
            if st.success() {
                continue;
            }
            let name = p.target.label();
            p.expected_death = true;
            self.unplanned
                .push(Fault::at_tick(p.target, FaultKind::Died, tick, dt));
            let verdict = self.restarts.failed(&name, Instant::now(), Gone::Died);
            tracing::warn!(process = name, status = %st, ?verdict, "died unasked");
            match verdict {
                Verdict::Restart { after, n } => {
                    note_restart(self.show, &name, n, after, &st.to_string());
                    self.due.push((Instant::now() + after, p.target));
                }
                _ if st.signal().is_some() => {
                    if self.show {
                        eprintln!("\n{name} was killed ({st}); the fleet goes on without it");
                    }
                }
                Verdict::LimitReached { n } => {
                    failed.get_or_insert(RunError::GaveUp {
                        name,
                        status: st,
                        restarts: n,
                        policy: self.plan.restart_policy.describe(),
                        note: failure_note(&p.tail, &p.log),
                    });
                }
                Verdict::No => {
                    failed.get_or_insert(RunError::ProcessFailed {
                        name,
                        status: st,
                        note: failure_note(&p.tail, &p.log),
                    });
                }
            }
        }
        failed
    }

    /// Starts the restarts whose backoff is over.
    pub(super) fn restart_due(&mut self) -> Result<(), RunError> {
        let now = Instant::now();
        let ready: Vec<Target> = self
            .due
            .iter()
            .filter(|(t, _)| *t <= now)
            .map(|(_, target)| *target)
            .collect();
        for target in ready {
            // What the dead one left, before its successor's node.
            self.fleet.cleanup_dead_nodes();
            self.spawn(target, target == Target::Coordinator)?;
            self.unplanned.push(Fault::at_tick(
                target,
                FaultKind::Restart,
                self.newest_tick,
                self.plan.sc.dt,
            ));
        }
        self.due.retain(|(t, _)| *t > now);
        Ok(())
    }
}

/// Says that the restart policy restarts `name` (its `n`-th restart in the
/// window) after `after`, because of `why`.
pub(super) fn note_restart(show: bool, name: &str, n: u32, after: Duration, why: &str) {
    tracing::warn!(
        process = name,
        n,
        backoff_ms = after.as_millis() as u64,
        why,
        "restarting"
    );
    if show {
        eprintln!(
            "\n{name} {why}: restart {n} in {} ms (--restart-policy)",
            after.as_millis()
        );
    }
}
