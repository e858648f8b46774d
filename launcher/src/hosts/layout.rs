//! Which processes run on which host: `--hosts split` or groups such as
//! `world+coordinator/0+1/2/each`.

use crate::fault::Target;
use crate::options::UsageError;

/// Which processes run on which host; host 0 holds the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub hosts: Vec<Vec<Target>>,
}

impl Layout {
    /// Parses `split` or `world+coordinator/0+1/2/each`.
    pub fn parse(spec: &str, vehicles: usize) -> Result<Layout, UsageError> {
        let bad = |why: String| UsageError(format!("--hosts {spec}: {why}"));
        let spec_t = spec.trim();
        let text = if spec_t == "split" {
            "world+coordinator/each"
        } else {
            spec_t
        };
        let mut hosts: Vec<Vec<Target>> = Vec::new();
        let mut each = false;
        for group in text.split('/') {
            let group = group.trim();
            if group == "each" {
                if each {
                    return Err(bad("`each` appears twice".into()));
                }
                each = true;
                hosts.push(Vec::new()); // filled below
                continue;
            }
            let mut members = Vec::new();
            for m in group.split('+').map(str::trim) {
                let t = match m {
                    "world" => Target::World,
                    "coordinator" => Target::Coordinator,
                    "" => return Err(bad("an empty host (two `/` or `+` in a row?)".into())),
                    "each" => return Err(bad("`each` stands alone between `/`".into())),
                    id => {
                        let i: usize = id.parse().map_err(|_| {
                            bad(format!(
                                "`{id}` is not `world`, `coordinator`, a vehicle id or `each`"
                            ))
                        })?;
                        if i >= vehicles {
                            return Err(bad(format!(
                                "vehicle {i} does not exist (the fleet has vehicles 0..{})",
                                vehicles - 1
                            )));
                        }
                        Target::Vehicle(i)
                    }
                };
                if members.contains(&t) || hosts.iter().any(|h| h.contains(&t)) {
                    return Err(bad(format!("{} is placed twice", t.label())));
                }
                members.push(t);
            }
            hosts.push(members);
        }
        if each {
            let at = hosts.iter().position(Vec::is_empty).expect("each slot");
            let rest: Vec<Vec<Target>> = (0..vehicles)
                .map(Target::Vehicle)
                .filter(|t| !hosts.iter().any(|h| h.contains(t)))
                .map(|t| vec![t])
                .collect();
            hosts.splice(at..at + 1, rest);
        }
        let placed = |t: &Target| hosts.iter().any(|h| h.contains(t));
        let mut missing: Vec<String> = [Target::World, Target::Coordinator]
            .into_iter()
            .chain((0..vehicles).map(Target::Vehicle))
            .filter(|t| !placed(t))
            .map(|t| t.label())
            .collect();
        if !missing.is_empty() {
            missing.truncate(6);
            return Err(bad(format!(
                "not placed: {} (name every process, or end with `/each`)",
                missing.join(", ")
            )));
        }
        // The world's host first: it is the hub.
        let w = hosts
            .iter()
            .position(|h| h.contains(&Target::World))
            .expect("placed");
        hosts.swap(0, w);
        if hosts.len() < 2 {
            return Err(bad("only one host; drop --hosts to run on one host".into()));
        }
        if hosts.len() > 200 {
            return Err(bad(format!("{} hosts; at most 200", hosts.len())));
        }
        Ok(Layout { hosts })
    }

    pub fn host_name(k: usize) -> String {
        format!("h{k}")
    }

    pub fn host_of(&self, t: Target) -> usize {
        self.hosts
            .iter()
            .position(|h| h.contains(&t))
            .expect("every process is placed")
    }

    /// Node names of the fleet's processes that are not on host `k`.
    pub fn remote_of(&self, k: usize) -> Vec<String> {
        self.hosts
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != k)
            .flat_map(|(_, h)| h.iter().map(|t| t.label()))
            .collect()
    }

    /// The linked services host `k` reads and writes: (reads, writes).
    fn traffic(&self, k: usize) -> (Vec<&'static str>, Vec<&'static str>) {
        let (mut r, mut w) = (Vec::new(), Vec::new());
        for t in &self.hosts[k] {
            let (reads, writes): (&[&str], &[&str]) = match t {
                // The world reads reports and the status for the run directory.
                Target::World => (&["command", "report", "status"], &["truth"]),
                Target::Coordinator => (&["report", "truth"], &["setpoint", "status"]),
                Target::Vehicle(_) => (&["truth", "setpoint"], &["report", "command"]),
            };
            r.extend_from_slice(reads);
            w.extend_from_slice(writes);
        }
        if k == 0 {
            r.push("status"); // the launcher's progress line
        }
        r.sort();
        r.dedup();
        w.sort();
        w.dedup();
        (r, w)
    }

    /// The services host `k`'s tunnel bridges: those it reads or writes.
    pub fn bridged(&self, k: usize) -> Vec<&'static str> {
        let (mut r, w) = self.traffic(k);
        r.extend(w);
        r.sort();
        r.dedup();
        r
    }

    /// The services host `k` writes that another host reads: its tunnel
    /// wakes on their notifications.
    pub fn outbound(&self, k: usize) -> Vec<&'static str> {
        let (_, w) = self.traffic(k);
        w.into_iter()
            .filter(|s| (0..self.hosts.len()).any(|j| j != k && self.traffic(j).0.contains(s)))
            .collect()
    }

    /// One line per host, for the log and the summary.
    pub fn describe(&self) -> Vec<String> {
        self.hosts
            .iter()
            .enumerate()
            .map(|(k, h)| {
                let m: Vec<String> = h.iter().map(|t| t.label()).collect();
                format!("{}: {}", Self::host_name(k), m.join(" + "))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_puts_the_world_and_coordinator_together_and_each_vehicle_alone() {
        let l = Layout::parse("split", 3).unwrap();
        assert_eq!(
            l.hosts,
            vec![
                vec![Target::World, Target::Coordinator],
                vec![Target::Vehicle(0)],
                vec![Target::Vehicle(1)],
                vec![Target::Vehicle(2)],
            ]
        );
        assert_eq!(l.remote_of(0), ["vehicle-0", "vehicle-1", "vehicle-2"]);
        assert_eq!(
            l.remote_of(2),
            ["world", "coordinator", "vehicle-0", "vehicle-2"]
        );
        // The hub reads reports, commands and the status; it sends truth
        // and setpoints out; a vehicle host sends reports and commands.
        assert_eq!(l.outbound(0), ["setpoint", "truth"]);
        assert_eq!(l.outbound(1), ["command", "report"]);
        assert_eq!(l.bridged(1), ["command", "report", "setpoint", "truth"]);
        assert_eq!(
            l.bridged(0),
            ["command", "report", "setpoint", "status", "truth"]
        );
    }
    #[test]
    fn explicit_groups_and_each_and_the_world_host_first() {
        let l = Layout::parse("0+1/coordinator/world/each", 4).unwrap();
        assert_eq!(l.hosts[0], vec![Target::World]);
        assert_eq!(l.hosts.len(), 5);
        assert_eq!(l.host_of(Target::Vehicle(3)), 4);
        // A coordinator away from the world sends its status to the hub.
        let c = l.host_of(Target::Coordinator);
        assert!(l.outbound(c).contains(&"status"));
    }
    #[test]
    fn bad_layouts_say_what_is_wrong() {
        let err = |s: &str| Layout::parse(s, 3).unwrap_err().0;
        assert!(err("world/coordinator").contains("not placed: vehicle-0"));
        assert!(err("world+coordinator/0/0/each").contains("placed twice"));
        assert!(err("world+coordinator/7/each").contains("vehicle 7 does not exist"));
        assert!(err("world+coordinator//each").contains("empty host"));
        assert!(err("world+coordinator/x/each").contains("`x` is not"));
        assert!(err("world+coordinator+0+1+2").contains("only one host"));
        assert!(err("each/each").contains("twice"));
    }
}
