//! `coordinator --replay RUN_DIR/bus.rec`: runs the coordinator alone on
//! the vehicle reports of a lockstep recording and checks that every status
//! and setpoint frame it computes equals the recorded one, bit for bit,
//! stopping at the first difference.
//!
//! The coordinator of a lockstep run decides tick k from exactly the
//! reports of tick k (it waits for every live vehicle's), so the recorded
//! reports of tick k, deduplicated per vehicle, are its input. A coordinator
//! restarted mid-run shows as a new sender of the status; the replay then
//! starts a fresh coordinator that rebuilds its state from the reports, as
//! `--resume` does. A coordinator killed between sending its status and
//! its setpoints leaves a tick with a status alone: that status is compared,
//! and the same coordinator deciding again afterwards is an incomplete
//! recording. A restarted coordinator can decide a tick late, after the
//! vehicles stopped waiting for it and the world went on: its status then
//! comes during a later tick (and its setpoints can come after the next
//! truth), and the replay decides it with that tick's reports, in the
//! order the coordinator did. A coordinator stopped (SIGSTOP, shorter than
//! the hang timeout) between deciding a tick and sending it sends it when
//! it goes on, by then too old for the world, which refuses it; it still
//! stepped the coordinator's state, so the replay decides it too: every
//! status and setpoint frame from a node that also sent accepted statuses
//! is a decision of a coordinator, accepted or not (a node id is the
//! sample's, which no message can forge).

use super::{report_of, setpoint_frame, status_msg, step_on_frame};
use crate::links::Links;
use crate::{Coordinator, Status};
use fleet_bus::msg::{SetpointFrame, StatusMsg, TruthFrame};
use fleet_bus::record::{Frame, Payload, Reader, RecordError};
use fleet_common::control::Setpoint;
use fleet_common::scenario::Scenario;
use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::fmt;
use std::path::Path;

/// What a matching replay covered.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Recorded frames read.
    pub frames: u64,
    /// Ticks the coordinator decided, each compared.
    pub ticks: u64,
    pub first_tick: Option<u64>,
    pub last_tick: Option<u64>,
    /// Coordinator restarts seen in the recording (each replayed as a resume).
    pub restarts: u32,
    /// Ticks a coordinator died in between publishing its status and its
    /// setpoints (a kill lands at any instruction): their status is
    /// compared, they have no setpoint frame to compare.
    pub cut_short: u32,
    /// Decisions the world refused as too old (a coordinator stopped
    /// between deciding and sending): decided and compared all the same.
    pub refused: u32,
}

/// Why a replay did not match or could not run.
#[derive(Debug)]
pub enum ReplayError {
    /// The file cannot be read (further); `matched` is what had matched up
    /// to there.
    Record { err: RecordError, matched: Summary },
    /// The recording is readable but cannot be replayed.
    Unusable(String),
    /// The first difference.
    Differs {
        tick: u64,
        field: String,
        recorded: String,
        replayed: String,
    },
}

impl fmt::Display for ReplayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReplayError::Record { err, matched } => {
                write!(f, "{err}")?;
                match matched.last_tick {
                    Some(t) => write!(
                        f,
                        "; the replay matched on every tick up to {t} ({} ticks)",
                        matched.ticks
                    ),
                    None => Ok(()),
                }
            }
            ReplayError::Unusable(why) => f.write_str(why),
            ReplayError::Differs {
                tick,
                field,
                recorded,
                replayed,
            } => write!(
                f,
                "replay differs at tick {tick}: `{field}` recorded {recorded}, replayed {replayed}"
            ),
        }
    }
}

impl std::error::Error for ReplayError {}

/// What the recording holds for one tick (accepted messages only).
#[derive(Default)]
struct Bucket {
    /// The world's truth of the tick (the acoustic links' ranges).
    truth: Option<TruthFrame>,
    reports: BTreeMap<usize, fleet_bus::msg::Report>,
    status: Option<(u128, StatusMsg)>,
    setpoint: Option<SetpointFrame>,
}

struct Replayer {
    sc: Scenario,
    coord: Coordinator,
    /// Acoustic links: the coordinator decides behind them, as in the
    /// process (built at its first decision, again after a restart).
    acoustic: bool,
    links: Option<Links>,
    need_resume: bool,
    coordinator_id: Option<u128>,
    /// The tick and the sender of a status without its setpoint frame: that
    /// coordinator must not decide again.
    cut_short: Option<(u64, u128)>,
    summary: Summary,
}

impl Replayer {
    /// A fresh replay of scenario `sc`: no coordinator decided yet.
    fn new(sc: Scenario) -> Replayer {
        Replayer {
            coord: Coordinator::new(&sc),
            acoustic: sc.comms.model == fleet_common::scenario::LinkModelKind::Acoustic,
            links: None,
            sc,
            need_resume: false,
            coordinator_id: None,
            cut_short: None,
            summary: Summary::default(),
        }
    }

    /// Decides tick `tick` from what the recording holds for it, `b`, and
    /// compares the status and the setpoint frame with the recorded ones.
    fn decide(&mut self, tick: u64, b: Bucket) -> Result<(), ReplayError> {
        let Bucket {
            truth,
            mut reports,
            status,
            setpoint,
        } = b;
        let Some((sender, recorded_status)) = status else {
            return match setpoint {
                Some(_) => Err(ReplayError::Unusable(format!(
                    "tick {tick}: a setpoint frame but no status was recorded \
                     (the recording is incomplete)"
                ))),
                None => Ok(()), // no coordinator decided this tick
            };
        };
        self.take_sender(tick, sender)?;
        self.keep_inputs(tick, recorded_status.inputs, &mut reports)?;
        let (setpoints, status) = self.step(tick, truth, &reports)?;
        if let Some((field, recorded, replayed)) =
            diff_status(&recorded_status, &status_msg(&status))
        {
            return Err(ReplayError::Differs {
                tick,
                field: format!("status.{field}"),
                recorded,
                replayed,
            });
        }
        let Some(recorded_frame) = setpoint else {
            // Died between its two sends, unless it decides again later.
            self.cut_short = Some((tick, sender));
            self.summary.cut_short += 1;
            self.count(tick);
            return Ok(());
        };
        let frame = setpoint_frame(tick, self.sc.vehicles, &setpoints, &status);
        if let Some((field, recorded, replayed)) = diff_setpoints(&recorded_frame, &frame) {
            return Err(ReplayError::Differs {
                tick,
                field: format!("setpoint.{field}"),
                recorded,
                replayed,
            });
        }
        self.count(tick);
        Ok(())
    }

    /// The coordinator `sender` decides tick `tick`: a new sender is a
    /// restarted coordinator (a fresh one replays it, resuming from the
    /// reports); the sender of a status left without its setpoint frame
    /// must not decide again.
    fn take_sender(&mut self, tick: u64, sender: u128) -> Result<(), ReplayError> {
        if let Some((t, _)) = self.cut_short.filter(|&(_, s)| s == sender) {
            return Err(ReplayError::Unusable(format!(
                "tick {t}: a status but no setpoint frame was recorded, and the same \
                 coordinator decided again at tick {tick} (the recording is incomplete)"
            )));
        }
        if self.coordinator_id.is_some_and(|c| c != sender) {
            self.coord = Coordinator::new(&self.sc);
            self.links = None;
            self.need_resume = true;
            self.summary.restarts += 1;
        }
        self.coordinator_id = Some(sender);
        Ok(())
    }

    /// Keeps of `reports` exactly those the coordinator decided on (bit i
    /// of the status's `inputs` for vehicle i): one recorded after its
    /// decision (a restarted vehicle's first, say) was not among them. One
    /// it decided on but the recording lacks is an incomplete recording.
    fn keep_inputs(
        &self,
        tick: u64,
        inputs: u64,
        reports: &mut BTreeMap<usize, fleet_bus::msg::Report>,
    ) -> Result<(), ReplayError> {
        let used = |i: usize| i < 64 && inputs & (1 << i) != 0;
        if let Some(i) =
            (0..self.sc.vehicles.min(64)).find(|&i| used(i) && !reports.contains_key(&i))
        {
            return Err(ReplayError::Unusable(format!(
                "tick {tick}: the coordinator decided on vehicle {i}'s report, which was \
                 not recorded (the recording is incomplete)"
            )));
        }
        reports.retain(|&i, _| used(i));
        Ok(())
    }

    /// Steps the coordinator on tick `tick`'s `reports` (a restarted one
    /// first resumes from them, once it has three), behind the acoustic
    /// links when the run had them (which need the tick's `truth`).
    fn step(
        &mut self,
        tick: u64,
        truth: Option<TruthFrame>,
        recorded: &BTreeMap<usize, fleet_bus::msg::Report>,
    ) -> Result<(Vec<(usize, Setpoint)>, Status), ReplayError> {
        let reports: Vec<_> = recorded.values().map(report_of).collect();
        if self.need_resume && reports.len() >= 3 {
            self.coord.resume_keeping(&reports);
            self.need_resume = false;
        }
        if !self.acoustic {
            return Ok(self.coord.step(tick, &reports));
        }
        let Some(frame) = truth else {
            return Err(ReplayError::Unusable(format!(
                "tick {tick}: no truth frame was recorded, and the acoustic links \
                 need it (the recording is incomplete)"
            )));
        };
        let seen: Vec<_> = (0..self.sc.vehicles)
            .map(|i| recorded.get(&i).map(report_of))
            .collect();
        Ok(step_on_frame(
            &mut self.links,
            &self.sc,
            &mut self.coord,
            tick,
            &frame,
            &seen,
        ))
    }

    fn count(&mut self, tick: u64) {
        self.summary.ticks += 1;
        self.summary.first_tick.get_or_insert(tick);
        self.summary.last_tick = Some(tick);
    }
}

/// How many undecided ticks the replay keeps for a late decision.
const UNDECIDED_KEPT: usize = 256;

/// How many ticks a status waits for its setpoint frame (or a setpoint
/// frame for its status) before the replay takes it for a coordinator
/// that died between its two sends (or an incomplete recording).
const LATE_GRACE_TICKS: u64 = 64;

/// The ticks the world left without a decision, kept for a late one: the
/// newest [`UNDECIDED_KEPT`], and every tick a coordinator decided too late
/// for the world (found by [`refused_decisions`]) until its decision comes.
struct Undecided {
    recent: BTreeMap<u64, Bucket>,
    refused_ticks: BTreeSet<u64>,
    refused: BTreeMap<u64, Bucket>,
}

impl Undecided {
    fn insert(&mut self, tick: u64, b: Bucket) {
        self.recent.insert(tick, b);
        while self.recent.len() > UNDECIDED_KEPT {
            if let Some((t, b)) = self.recent.pop_first() {
                if self.refused_ticks.contains(&t) {
                    self.refused.insert(t, b);
                }
            }
        }
    }

    fn take(&mut self, tick: u64) -> Option<Bucket> {
        self.recent
            .remove(&tick)
            .or_else(|| self.refused.remove(&tick))
    }
}

/// The ticks of the recording not decided yet: the open buckets, in order
/// of tick, and the ticks the world left without a decision.
struct Ticks {
    buckets: BTreeMap<u64, Bucket>,
    undecided: Undecided,
}

impl Ticks {
    /// The open bucket of `tick`, reopened from `undecided` when the world
    /// left that tick without a decision.
    fn bucket(&mut self, tick: u64) -> &mut Bucket {
        let undecided = &mut self.undecided;
        self.buckets
            .entry(tick)
            .or_insert_with(|| undecided.take(tick).unwrap_or_default())
    }

    /// Files an accepted frame (or a coordinator's decision) in the bucket
    /// of its tick; the world's truth of a tick closes every earlier one.
    /// Reports of vehicles beyond the scenario's `n` are left out.
    fn file(&mut self, frame: Frame, n: usize, r: &mut Replayer) -> Result<(), ReplayError> {
        match frame.payload {
            // The world starts tick k only when tick k-1 is over: every
            // earlier tick is complete.
            Payload::Truth(t) => {
                self.close_before(t.tick, r)?;
                if !t.stop() {
                    self.buckets
                        .entry(t.tick)
                        .or_default()
                        .truth
                        .get_or_insert(t);
                }
            }
            Payload::Report(rep) if (rep.vehicle as usize) < n => {
                self.bucket(rep.tick)
                    .reports
                    .entry(rep.vehicle as usize)
                    .or_insert(rep);
            }
            Payload::Status(s) => {
                if !frame.accepted {
                    r.summary.refused += 1;
                }
                let b = self.bucket(s.tick);
                b.status.get_or_insert((frame.sender, s));
            }
            Payload::Setpoint(sp) => {
                self.bucket(sp.tick).setpoint.get_or_insert(sp);
            }
            _ => {}
        }
        Ok(())
    }

    /// Decides every tick before `tick` in order, but for half a decision
    /// still within [`LATE_GRACE_TICKS`]; a tick nothing decided is kept
    /// for a late decision.
    fn close_before(&mut self, tick: u64, r: &mut Replayer) -> Result<(), ReplayError> {
        while let Some(entry) = self.buckets.first_entry() {
            // Half a decision: a late decision's status and setpoints
            // can each follow a later truth (and the world can
            // record the setpoints first: it drains the status
            // before them). Later ticks wait behind it, so
            // decisions keep their order.
            let b = entry.get();
            let awaiting = b.status.is_some() != b.setpoint.is_some()
                && tick - *entry.key() <= LATE_GRACE_TICKS;
            if *entry.key() >= tick || awaiting {
                break;
            }
            let (k, b) = entry.remove_entry();
            if b.status.is_none() && b.setpoint.is_none() {
                // Nothing decided (yet): kept for a late decision.
                self.undecided.insert(k, b);
            } else {
                r.decide(k, b)?;
            }
        }
        Ok(())
    }
}

/// A first pass over the recording: the nodes that sent accepted statuses
/// (the coordinators), and the ticks of their statuses the world refused.
/// A read error ends the pass; the second pass reports it.
fn refused_decisions(path: &Path) -> (HashSet<u128>, BTreeSet<u64>) {
    let mut coordinators = HashSet::new();
    let mut refused: Vec<(u128, u64)> = Vec::new();
    if let Ok((mut reader, _)) = Reader::open(path) {
        while let Ok(Some(f)) = reader.next_frame() {
            if let Payload::Status(s) = &f.payload {
                if f.accepted {
                    coordinators.insert(f.sender);
                } else {
                    refused.push((f.sender, s.tick));
                }
            }
        }
    }
    let ticks = refused
        .into_iter()
        .filter(|(sender, _)| coordinators.contains(sender))
        .map(|(_, tick)| tick)
        .collect();
    (coordinators, ticks)
}

/// Replays `path`; `Ok` when every decided tick matched.
pub fn replay(path: &Path) -> Result<Summary, ReplayError> {
    let (mut reader, sc) = open(path)?;
    let n = sc.vehicles;
    let mut r = Replayer::new(sc);
    // Recent ticks the world left without a coordinator's decision: a
    // coordinator restarted mid-tick can decide such a tick late, after the
    // vehicles gave up waiting and the world went on; its status and
    // setpoints then come during a later tick and join the tick's reports.
    let (coordinators, refused_ticks) = refused_decisions(path);
    let mut ticks = Ticks {
        buckets: BTreeMap::new(),
        undecided: Undecided {
            recent: BTreeMap::new(),
            refused_ticks,
            refused: BTreeMap::new(),
        },
    };
    loop {
        let frame = match reader.next_frame() {
            Ok(Some(f)) => f,
            Ok(None) => break,
            Err(err) => {
                // Every tick before the last truth frame is whole: check it.
                return Err(ReplayError::Record {
                    err,
                    matched: r.summary,
                });
            }
        };
        r.summary.frames += 1;
        // A coordinator's decision counts refused or not; anything else
        // only if the world accepted it.
        let decision = matches!(frame.payload, Payload::Status(_) | Payload::Setpoint(_))
            && coordinators.contains(&frame.sender);
        if !(frame.accepted || decision) {
            continue;
        }
        ticks.file(frame, n, &mut r)?;
    }
    while let Some((tick, b)) = ticks.buckets.pop_first() {
        r.decide(tick, b)?;
    }
    if r.summary.ticks == 0 {
        return Err(ReplayError::Unusable(format!(
            "{}: no coordinator decision is recorded",
            path.display()
        )));
    }
    Ok(r.summary)
}

/// Opens the recording at `path` and loads its scenario: only a lockstep
/// recording can be replayed.
fn open(path: &Path) -> Result<(Reader, Scenario), ReplayError> {
    let (reader, header) = Reader::open(path).map_err(|err| ReplayError::Record {
        err,
        matched: Summary::default(),
    })?;
    if header.mode != "lockstep" {
        return Err(ReplayError::Unusable(format!(
            "{}: a {} recording; replay checks lockstep recordings only (in realtime the \
             coordinator's decisions depend on when each report arrived)",
            path.display(),
            header.mode
        )));
    }
    let sc = Scenario::from_toml(&header.scenario_toml)
        .map_err(|e| ReplayError::Unusable(format!("the recorded scenario does not load: {e}")))?;
    let every = sc.record_every();
    if every > 1 {
        return Err(ReplayError::Unusable(format!(
            "{}: the recording keeps one tick in {every} only (output.record_period, or the \
             default for a run of {} ticks); replay needs every tick: record with --every-tick",
            path.display(),
            sc.ticks()
        )));
    }
    Ok((reader, sc))
}

/// Equality that sees every bit (NaN equals itself, -0 differs from 0).
trait Same: fmt::Debug {
    fn same(&self, o: &Self) -> bool;
}
impl Same for u32 {
    fn same(&self, o: &Self) -> bool {
        self == o
    }
}
impl Same for u64 {
    fn same(&self, o: &Self) -> bool {
        self == o
    }
}
impl Same for f64 {
    fn same(&self, o: &Self) -> bool {
        self.to_bits() == o.to_bits()
    }
}
impl Same for [f64; 2] {
    fn same(&self, o: &Self) -> bool {
        self[0].same(&o[0]) && self[1].same(&o[1])
    }
}

type Diff = Option<(String, String, String)>;

fn field<T: Same>(name: impl Into<String>, a: &T, b: &T) -> Diff {
    (!a.same(b)).then(|| (name.into(), format!("{a:?}"), format!("{b:?}")))
}

/// The first field in which two statuses differ.
fn diff_status(a: &StatusMsg, b: &StatusMsg) -> Diff {
    field("tick", &a.tick, &b.tick)
        .or_else(|| field("phase", &a.phase, &b.phase))
        .or_else(|| field("n_active", &a.n_active, &b.n_active))
        .or_else(|| {
            let n = a.n_active.min(b.n_active) as usize;
            (0..n).find_map(|k| field(format!("active[{k}]"), &a.active[k], &b.active[k]))
        })
        .or_else(|| field("n_joining", &a.n_joining, &b.n_joining))
        .or_else(|| field("flags", &a.flags, &b.flags))
        .or_else(|| field("pieces", &a.pieces, &b.pieces))
        .or_else(|| field("centroid", &a.centroid, &b.centroid))
        .or_else(|| field("desired", &a.desired, &b.desired))
        .or_else(|| field("radius_error", &a.radius_error, &b.radius_error))
        .or_else(|| field("angle_error", &a.angle_error, &b.angle_error))
        .or_else(|| field("field_at_centre", &a.field_at_centre, &b.field_at_centre))
        .or_else(|| field("radius", &a.radius, &b.radius))
        .or_else(|| field("curve_len", &a.curve_len, &b.curve_len))
        .or_else(|| {
            let n = a.curve_len.min(b.curve_len) as usize;
            (0..n).find_map(|k| field(format!("curve[{k}]"), &a.curve[k], &b.curve[k]))
        })
}

/// The first field in which two setpoint frames differ.
fn diff_setpoints(a: &SetpointFrame, b: &SetpointFrame) -> Diff {
    field("tick", &a.tick, &b.tick)
        .or_else(|| field("phase", &a.phase, &b.phase))
        .or_else(|| field("n", &a.n, &b.n))
        .or_else(|| {
            let n = (a.n.min(b.n) as usize).min(a.entries.len());
            (0..n).find_map(|k| {
                let (x, y) = (&a.entries[k], &b.entries[k]);
                field(format!("vehicle[{k}].kind"), &x.kind, &y.kind)
                    .or_else(|| field(format!("vehicle[{k}].a"), &x.a, &y.a))
                    .or_else(|| field(format!("vehicle[{k}].b"), &x.b, &y.b))
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_tick_is_kept_past_the_recent_window_until_its_decision() {
        let mut u = Undecided {
            recent: BTreeMap::new(),
            refused_ticks: BTreeSet::from([5]),
            refused: BTreeMap::new(),
        };
        let total = UNDECIDED_KEPT as u64 + 100;
        for t in 0..total {
            let mut b = Bucket::default();
            let report = fleet_bus::msg::Report {
                tick: t,
                vehicle: 0,
                flags: 0,
                x: 0.0,
                y: 0.0,
                theta: 0.0,
                measurement: 0.0,
            };
            b.reports.insert(0, report);
            u.insert(t, b);
        }
        assert_eq!(u.recent.len(), UNDECIDED_KEPT);
        assert!(
            u.take(6).is_none(),
            "an old tick without a refused decision is gone"
        );
        let kept = u.take(5).expect("the refused decision's tick is kept");
        assert_eq!(kept.reports.len(), 1, "with its reports");
        assert!(u.take(5).is_none(), "taken once");
        assert!(u.take(total - 1).is_some(), "a recent tick is kept");
    }

    #[test]
    fn the_first_differing_field_is_named() {
        let a = StatusMsg::empty();
        let mut b = a;
        assert!(diff_status(&a, &b).is_none());
        b.centroid[1] = 1.0;
        b.curve_len = 3;
        let (f, rec, rep) = diff_status(&a, &b).unwrap();
        assert_eq!(f, "centroid");
        assert_eq!(rec, "[0.0, 0.0]");
        assert_eq!(rep, "[0.0, 1.0]");
        let mut c = a;
        c.radius_error = -0.0;
        assert_eq!(diff_status(&a, &c).unwrap().0, "radius_error");
        let s = SetpointFrame::new(3, 2, 5);
        let mut t = s;
        t.entries[4].b[0] = f64::NAN;
        assert_eq!(diff_setpoints(&s, &t).unwrap().0, "vehicle[4].b");
        assert!(
            diff_setpoints(&t, &t).is_none(),
            "NaN equals itself bit for bit"
        );
    }
}
