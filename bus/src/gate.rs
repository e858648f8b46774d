//! The one gate every received message goes through, in every process:
//! its fields are validated ([`Validate`]), its tick is checked where a
//! window applies, its sender must be the node entitled to send it
//! ([`Senders`], with the link-tunnel rules for names on other hosts), and
//! every refusal is counted per service with its reason (the first few
//! reasons are kept for `summary.json`).
//!
//! A caller that records the bus (the world's `--record`) passes an
//! observer closure to [`Gate::admit_with`]; [`Gate::admit`] passes none
//! and costs nothing more than the checks.

use crate::ipc::{Fleet, Senders};
use crate::msg::{check_tick, Bounds, Reject, Validate};
use fleet_common::rundir::IpcStats;
use std::fmt;

/// How many refusal reasons a process keeps (as [`IpcStats::note_reject`]).
const MAX_REASONS: usize = 20;

/// How a refusal for the wrong sender reads in the reasons.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum NotFromWording {
    /// "not sent by the {node}'s node".
    NodeName,
    /// [`Reject::Impostor`] with the vehicle the message claims.
    Impostor(u32),
}

/// What a message must satisfy to pass: built per message by the caller
/// from the service, the node it must come from and, where it applies, the
/// window its tick must fall in.
#[derive(Debug, Clone, Copy)]
pub struct Rule<'a> {
    service: &'static str,
    from: &'a str,
    tick: Option<(u64, u64, u64, u64)>,
    sender_first: bool,
    wording: NotFromWording,
    counted: bool,
}

impl<'a> Rule<'a> {
    /// A message of `service` that must come from the node named `from`:
    /// its fields are validated first, then its sender; a wrong sender
    /// reads "not sent by the `from`'s node".
    pub fn new(service: &'static str, from: &'a str) -> Self {
        Rule {
            service,
            from,
            tick: None,
            sender_first: false,
            wording: NotFromWording::NodeName,
            counted: true,
        }
    }

    /// Also checks the message's tick `tick` against `current`: at most
    /// `past` ticks behind, at most `ahead` ticks ahead (after the fields,
    /// before the sender).
    pub fn ticks(mut self, tick: u64, current: u64, past: u64, ahead: u64) -> Self {
        self.tick = Some((tick, current, past, ahead));
        self
    }

    /// Checks the sender before the fields.
    pub fn sender_first(mut self) -> Self {
        self.sender_first = true;
        self
    }

    /// A wrong sender reads as a second publisher claiming vehicle
    /// `claimed` ([`Reject::Impostor`]).
    pub fn impostor(mut self, claimed: u32) -> Self {
        self.wording = NotFromWording::Impostor(claimed);
        self
    }

    /// A refusal is neither counted nor given a reason (for messages read
    /// only to be recorded).
    pub fn uncounted(mut self) -> Self {
        self.counted = false;
        self
    }
}

/// Why the gate refused a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// A field or the tick is implausible.
    Invalid(Reject),
    /// The sender is not the node entitled to send the message.
    NotFrom,
}

/// A refusal as its rule words it.
struct Reason<'r, 'a> {
    refusal: Refusal,
    rule: &'r Rule<'a>,
}

impl fmt::Display for Reason<'_, '_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.refusal, self.rule.wording) {
            (Refusal::Invalid(why), _) => write!(f, "{why}"),
            (Refusal::NotFrom, NotFromWording::NodeName) => {
                write!(f, "not sent by the {}'s node", self.rule.from)
            }
            (Refusal::NotFrom, NotFromWording::Impostor(v)) => {
                write!(f, "{}", Reject::Impostor(v))
            }
        }
    }
}

/// The gate of one process: who sent what, and what was refused.
#[derive(Debug)]
pub struct Gate {
    bounds: Bounds,
    senders: Senders,
    /// Refusals per service, in order of first refusal.
    rejected: Vec<(&'static str, u64)>,
    reasons: Vec<String>,
}

impl Gate {
    /// A gate for a process of `fleet` checking fields against `bounds`.
    pub fn new(fleet: &Fleet, bounds: Bounds) -> Self {
        Gate {
            bounds,
            senders: Senders::new(fleet),
            rejected: Vec::new(),
            reasons: Vec::new(),
        }
    }

    /// The verdict on `m` from node `sender` under `rule`, without counting.
    pub fn check<M: Validate>(
        &mut self,
        m: &M,
        sender: u128,
        rule: &Rule<'_>,
    ) -> Result<(), Refusal> {
        if rule.sender_first && !self.senders.is(sender, rule.from) {
            return Err(Refusal::NotFrom);
        }
        m.validate(&self.bounds).map_err(Refusal::Invalid)?;
        if let Some((tick, current, past, ahead)) = rule.tick {
            check_tick(tick, current, past, ahead).map_err(Refusal::Invalid)?;
        }
        if !rule.sender_first && !self.senders.is(sender, rule.from) {
            return Err(Refusal::NotFrom);
        }
        Ok(())
    }

    /// Whether node `sender` is the one `rule` expects (whatever it sent).
    pub fn sent_by(&mut self, sender: u128, rule: &Rule<'_>) -> bool {
        self.senders.is(sender, rule.from)
    }

    /// True if `m` from node `sender` passes `rule`; a refusal is counted
    /// under the rule's service with its reason.
    pub fn admit<M: Validate>(&mut self, m: &M, sender: u128, rule: &Rule<'_>) -> bool {
        self.admit_with(m, sender, rule, |_| {})
    }

    /// [`Self::admit`], telling `observe` the verdict (true: accepted)
    /// before counting: the recording hook.
    pub fn admit_with<M: Validate>(
        &mut self,
        m: &M,
        sender: u128,
        rule: &Rule<'_>,
        observe: impl FnOnce(bool),
    ) -> bool {
        let verdict = self.check(m, sender, rule);
        observe(verdict.is_ok());
        let Err(refusal) = verdict else {
            return true;
        };
        if rule.counted {
            self.count(rule.service);
            if self.reasons.len() < MAX_REASONS {
                let why = Reason { refusal, rule };
                self.reasons.push(format!("{}: {why}", rule.service));
            }
        }
        false
    }

    fn count(&mut self, service: &'static str) {
        match self.rejected.iter_mut().find(|(s, _)| *s == service) {
            Some((_, n)) => *n += 1,
            None => self.rejected.push((service, 1)),
        }
    }

    /// Messages of `service` refused so far.
    pub fn rejected(&self, service: &str) -> u64 {
        self.rejected
            .iter()
            .find(|(s, _)| *s == service)
            .map_or(0, |(_, n)| *n)
    }

    /// Adds the reasons kept so far to `stats` (before any other note, so
    /// that `reject_reasons` keeps its order).
    pub fn note_reasons(&self, stats: &mut IpcStats) {
        for r in &self.reasons {
            if stats.reject_reasons.len() < MAX_REASONS {
                stats.reject_reasons.push(r.clone());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_read_as_their_rule_words_them() {
        let by_name = Rule::new("truth", "world");
        let r = Reason {
            refusal: Refusal::NotFrom,
            rule: &by_name,
        };
        assert_eq!(r.to_string(), "not sent by the world's node");
        let claimed = Rule::new("report", "vehicle-3").impostor(3);
        let r = Reason {
            refusal: Refusal::NotFrom,
            rule: &claimed,
        };
        assert_eq!(r.to_string(), "a second publisher claims vehicle 3");
        let r = Reason {
            refusal: Refusal::Invalid(Reject::UnknownVehicle(7)),
            rule: &claimed,
        };
        assert_eq!(r.to_string(), "unknown vehicle id 7");
    }
}
