//! `fleet top`: a terminal monitor of a running fleet. It attaches to the
//! fleet by name (quiet subscribers: nobody waits for it), lists the
//! fleet's processes with their CPU and memory, the tick rate, each
//! vehicle's state, distance to the isocline and last message age, and the
//! rejected messages; it exits when the fleet ends.

use fleet_bus::ipc::{self, Fleet, FleetNode, Sub};
use fleet_bus::msg::{Report, StatusMsg, TruthFrame};
use ratatui::backend::TestBackend;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::widgets::{Block, Paragraph, Row, Table};
use ratatui::{Frame, Terminal};
use std::collections::{HashMap, VecDeque};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// One process of the fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcRow {
    pub name: String,
    pub pid: Option<u32>,
    pub alive: bool,
    /// CPU use since the previous snapshot, % of one core.
    pub cpu_percent: Option<f64>,
    pub rss_kb: Option<u64>,
}

/// One vehicle as the monitor sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleRow {
    pub id: usize,
    /// `active`, `joining` or `lost`.
    pub state: &'static str,
    pub distance: Option<f64>,
    /// Since its last report reached the monitor.
    pub last_message: Option<Duration>,
}

/// What one screen shows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Snapshot {
    pub fleet: String,
    pub tick: Option<u64>,
    pub t: Option<f64>,
    pub ticks_per_s: Option<f64>,
    /// The formation's phase (`forming`, `keeping`, `holding`).
    pub phase: Option<&'static str>,
    pub centre_distance: Option<f64>,
    pub radius: Option<f64>,
    pub processes: Vec<ProcRow>,
    pub vehicles: Vec<VehicleRow>,
    /// Rejected messages per service: what this monitor refused itself
    /// (samples of a foreign layout), plus the processes' own counts once
    /// they wrote them (at exit).
    pub rejected: Vec<(String, u64)>,
    pub ended: bool,
}

/// The monitor's state between snapshots.
#[derive(Debug)]
pub struct Monitor {
    fleet: Fleet,
    node: Option<FleetNode>,
    truth: Option<Sub<TruthFrame>>,
    status: Option<Sub<StatusMsg>>,
    reports: Option<Sub<Report>>,
    newest: Option<TruthFrame>,
    last_status: Option<StatusMsg>,
    last_report: HashMap<usize, Instant>,
    ticks: VecDeque<(Instant, u64)>,
    cpu: HashMap<u32, (Instant, f64)>,
    truth_line: Option<fleet_world::metrics::TrueIsocline>,
    dt: f64,
    run_dir: Option<PathBuf>,
    seen_world: bool,
    stopped: bool,
}

fn proc_cpu_s(pid: u32) -> Option<f64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command's closing parenthesis: utime is the 14th
    // field of the line, stime the 15th.
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    // SAFETY: sysconf only reads a constant of the system.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    Some(ticks / hz)
}

fn proc_rss_kb(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/statm")).ok()?;
    let pages: u64 = s.split_whitespace().nth(1)?.parse().ok()?;
    // SAFETY: sysconf only reads a constant of the system.
    let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) }.max(1) as u64;
    Some(pages * page / 1024)
}

/// `--scenario` and `--out` of a process's command line.
fn world_args(pid: u32) -> (Option<PathBuf>, Option<PathBuf>) {
    let Ok(cmd) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
        return (None, None);
    };
    let a: Vec<String> = cmd
        .split(|b| *b == 0)
        .map(|s| String::from_utf8_lossy(s).into_owned())
        .collect();
    let get = |k: &str| {
        a.windows(2)
            .find(|w| w[0] == k)
            .map(|w| PathBuf::from(&w[1]))
    };
    (get("--scenario"), get("--out"))
}

impl Monitor {
    /// Attaches to fleet `name` (which may not have started yet).
    pub fn new(name: &str) -> Result<Monitor, String> {
        let fleet = Fleet::new(name).map_err(|e| e.to_string())?;
        Ok(Monitor {
            fleet,
            node: None,
            truth: None,
            status: None,
            reports: None,
            newest: None,
            last_status: None,
            last_report: HashMap::new(),
            ticks: VecDeque::new(),
            cpu: HashMap::new(),
            truth_line: None,
            dt: 0.0,
            run_dir: None,
            seen_world: false,
            stopped: false,
        })
    }

    /// True once the fleet's world was seen alive.
    pub fn attached(&self) -> bool {
        self.seen_world
    }

    fn open(&mut self) {
        if self.node.is_some() {
            return;
        }
        let name = format!("top-{}", std::process::id());
        let Ok(node) = self.fleet.node(&name) else {
            return;
        };
        self.truth = node.quiet_subscriber(&ipc::TRUTH).ok();
        self.status = node.quiet_subscriber(&ipc::STATUS).ok();
        self.reports = node.quiet_subscriber(&ipc::REPORT).ok();
        self.node = Some(node);
    }

    fn load_truth(&mut self, world_pid: u32) {
        if self.truth_line.is_some() {
            return;
        }
        let (scenario, out) = world_args(world_pid);
        self.run_dir = out;
        let Some(sc) = scenario
            .and_then(|p| std::fs::read_to_string(p).ok())
            .and_then(|t| fleet_common::scenario::Scenario::from_toml(&t).ok())
        else {
            return;
        };
        self.dt = sc.dt;
        if let Ok(terrain) =
            fleet_world::terrain::load_terrain(&sc.terrain, std::path::Path::new("."))
        {
            self.truth_line = Some(fleet_world::metrics::TrueIsocline::extract(
                &terrain, sc.level,
            ));
        }
    }

    /// Reads what arrived and takes a snapshot.
    pub fn poll(&mut self) -> Snapshot {
        let now = Instant::now();
        let nodes = self.fleet.nodes();
        let world = nodes
            .iter()
            .find(|n| n.name == fleet_bus::process::WORLD_NODE);
        let world_alive = world.is_some_and(|w| w.alive);
        if world_alive {
            self.seen_world = true;
            self.open();
            if let Some(pid) = world.and_then(|w| w.pid) {
                self.load_truth(pid);
            }
        }
        self.drain(now);
        let ticks_per_s = self.tick_rate(now);
        let processes = self.processes(&nodes, now);
        let vehicles = self.vehicles(now);
        let rejected = self.rejected();
        let ended = self.seen_world && (!world_alive || self.stopped);
        let status = self.last_status;
        Snapshot {
            fleet: self.fleet.name().to_string(),
            tick: self.newest.map(|f| f.tick),
            t: self.newest.map(|f| f.tick as f64 * self.dt),
            ticks_per_s,
            phase: status
                .and_then(|s| fleet_common::control::Phase::from_u32(s.phase).map(|p| p.as_str())),
            centre_distance: status.and_then(|s| self.distance(s.centroid[0], s.centroid[1])),
            radius: status
                .map(|s| s.radius)
                .filter(|r| r.is_finite() && *r > 0.0),
            processes,
            vehicles,
            rejected,
            ended,
        }
    }

    /// Takes every sample that arrived: the newest truth frame (and
    /// whether the world said stop), the newest status, and when (`now`)
    /// each vehicle's last report came.
    fn drain(&mut self, now: Instant) {
        if let Some(s) = self.truth.as_mut() {
            let newest = &mut self.newest;
            let stopped = &mut self.stopped;
            let _ = s.drain(|f, _| {
                if f.stop() {
                    *stopped = true;
                }
                if newest.is_none_or(|n| f.tick >= n.tick) {
                    *newest = Some(*f);
                }
            });
        }
        if let Some(s) = self.status.as_mut() {
            let last = &mut self.last_status;
            let _ = s.drain(|m, _| {
                if last.is_none_or(|l| m.tick >= l.tick) {
                    *last = Some(*m);
                }
            });
        }
        if let Some(s) = self.reports.as_mut() {
            let seen = &mut self.last_report;
            let _ = s.drain(|r, _| {
                seen.insert(r.vehicle as usize, now);
            });
        }
    }

    /// Ticks per second over the last 2 s of wall-clock time (`now`), from
    /// the ticks of the truth frames seen; `None` until two were.
    fn tick_rate(&mut self, now: Instant) -> Option<f64> {
        if let Some(f) = &self.newest {
            if self.ticks.back().is_none_or(|(_, t)| *t != f.tick) {
                self.ticks.push_back((now, f.tick));
            }
        }
        while self.ticks.len() > 2
            && self
                .ticks
                .front()
                .is_some_and(|(t, _)| now.duration_since(*t) > Duration::from_secs(2))
        {
            self.ticks.pop_front();
        }
        match (self.ticks.front(), self.ticks.back()) {
            (Some((t0, k0)), Some((t1, k1))) if t1 > t0 => {
                Some((k1 - k0) as f64 / t1.duration_since(*t0).as_secs_f64())
            }
            _ => None,
        }
    }

    /// The fleet's processes (other monitors left out) by name, each live
    /// one with its CPU use since the previous snapshot (% of one core)
    /// and its resident memory.
    fn processes(&mut self, nodes: &[ipc::NodeInfo], now: Instant) -> Vec<ProcRow> {
        let mut processes = Vec::new();
        for n in nodes
            .iter()
            .filter(|n| !n.name.is_empty() && !n.name.starts_with("top-"))
        {
            let (cpu_percent, rss_kb) = match n.pid.filter(|_| n.alive) {
                Some(pid) => {
                    let cpu = proc_cpu_s(pid).and_then(|c| {
                        let prev = self.cpu.insert(pid, (now, c));
                        prev.map(|(t, c0)| {
                            100.0 * (c - c0) / now.duration_since(t).as_secs_f64().max(1e-3)
                        })
                    });
                    (cpu, proc_rss_kb(pid))
                }
                None => (None, None),
            };
            processes.push(ProcRow {
                name: n.name.clone(),
                pid: n.pid,
                alive: n.alive,
                cpu_percent,
                rss_kb,
            });
        }
        processes.sort_by(|a, b| a.name.cmp(&b.name));
        processes
    }

    /// Every vehicle of the newest truth frame: lost, active (in the
    /// status's polygon) or joining, its distance to the true isocline and
    /// the age of its last report at `now`.
    fn vehicles(&self, now: Instant) -> Vec<VehicleRow> {
        let active: Vec<u32> = self
            .last_status
            .map(|s| s.active[..(s.n_active as usize).min(s.active.len())].to_vec())
            .unwrap_or_default();
        let mut vehicles = Vec::new();
        if let Some(f) = &self.newest {
            let n = (f.n as usize).min(f.vehicles.len());
            for (id, v) in f.vehicles[..n].iter().enumerate() {
                let state = if !v.alive() {
                    "lost"
                } else if active.contains(&(id as u32)) {
                    "active"
                } else {
                    "joining"
                };
                vehicles.push(VehicleRow {
                    id,
                    state,
                    distance: self.distance(v.x, v.y),
                    last_message: self.last_report.get(&id).map(|t| now.duration_since(*t)),
                });
            }
        }
        vehicles
    }

    /// The distance of (x, y) to the true isocline, if it is known (and
    /// finite).
    fn distance(&self, x: f64, y: f64) -> Option<f64> {
        self.truth_line
            .as_ref()
            .map(|tl| tl.index.distance(fleet_common::geom::v2(x, y)))
            .filter(|d| d.is_finite())
    }

    /// Rejected messages per service: this monitor's own (samples of a
    /// foreign layout), plus the processes' counts from the run
    /// directory's IPC statistics once they wrote them.
    fn rejected(&self) -> Vec<(String, u64)> {
        let mut rejected: Vec<(String, u64)> = Vec::new();
        let mut add = |k: &str, n: u64| match rejected.iter_mut().find(|(s, _)| s == k) {
            Some((_, m)) => *m += n,
            None => rejected.push((k.to_string(), n)),
        };
        for (name, n) in [
            ("truth", self.truth.as_ref().map(|s| s.foreign)),
            ("status", self.status.as_ref().map(|s| s.foreign)),
            ("report", self.reports.as_ref().map(|s| s.foreign)),
        ] {
            add(name, n.unwrap_or(0));
        }
        if let Some(dir) = &self.run_dir {
            if let Ok(stats) = fleet_common::rundir::RunDir::new(dir).read_ipc_stats() {
                for st in stats {
                    for p in st.ports {
                        add(&p.service, p.rejected);
                    }
                }
            }
        }
        rejected
    }

    /// Lets go of the fleet: the node is dropped, and the fleet's domain
    /// removed if the monitor was the last to use it.
    pub fn detach(mut self) {
        self.truth = None;
        self.status = None;
        self.reports = None;
        self.node = None;
        self.fleet.remove_domain_if_unused();
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "-".into())
}

/// Draws a snapshot.
pub fn draw(f: &mut Frame, s: &Snapshot) {
    let area = f.area();
    let [head, procs, vehs, rej] = Layout::vertical([
        Constraint::Length(3),
        Constraint::Min(4),
        Constraint::Min(4),
        Constraint::Length(3),
    ])
    .areas(area);
    draw_header(f, s, head);
    draw_processes(f, s, procs);
    draw_vehicles(f, s, vehs);
    let rejected = s
        .rejected
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect::<Vec<_>>()
        .join("  ");
    f.render_widget(
        Paragraph::new(rejected).block(Block::bordered().title(" rejected messages ")),
        rej,
    );
}

/// The header line: tick, time, tick rate, phase, the centre's distance
/// to the isocline and the radius.
fn draw_header(f: &mut Frame, s: &Snapshot, area: Rect) {
    let state = if s.ended { "  (ended)" } else { "" };
    let header = format!(
        "tick {}  t = {} s  {} ticks/s  phase {}  centre to isocline {}  radius {}{state}",
        s.tick.map(|t| t.to_string()).unwrap_or_else(|| "-".into()),
        opt(s.t, 2),
        opt(s.ticks_per_s, 1),
        s.phase.unwrap_or("-"),
        opt(s.centre_distance, 1),
        opt(s.radius, 1),
    );
    f.render_widget(
        Paragraph::new(header).block(Block::bordered().title(format!(" fleet {} ", s.fleet))),
        area,
    );
}

/// The table of processes: name, pid, CPU %, memory (MiB) and state.
fn draw_processes(f: &mut Frame, s: &Snapshot, area: Rect) {
    let bold = Style::default().add_modifier(Modifier::BOLD);
    let prow = s.processes.iter().map(|p| {
        Row::new(vec![
            p.name.clone(),
            p.pid.map(|x| x.to_string()).unwrap_or_else(|| "-".into()),
            opt(p.cpu_percent, 1),
            p.rss_kb
                .map(|k| format!("{:.1}", k as f64 / 1024.0))
                .unwrap_or_else(|| "-".into()),
            if p.alive { "alive" } else { "dead" }.to_string(),
        ])
    });
    f.render_widget(
        Table::new(
            prow,
            [
                Constraint::Length(14),
                Constraint::Length(9),
                Constraint::Length(8),
                Constraint::Length(10),
                Constraint::Length(6),
            ],
        )
        .header(Row::new(vec!["process", "pid", "cpu %", "mem MiB", "state"]).style(bold))
        .block(Block::bordered().title(" processes ")),
        area,
    );
}

/// The table of vehicles: id, state, distance to the isocline and the
/// age of the last message (ms).
fn draw_vehicles(f: &mut Frame, s: &Snapshot, area: Rect) {
    let bold = Style::default().add_modifier(Modifier::BOLD);
    let vrow = s.vehicles.iter().map(|v| {
        Row::new(vec![
            format!("vehicle-{}", v.id),
            v.state.to_string(),
            opt(v.distance, 1),
            v.last_message
                .map(|d| format!("{:.0} ms", d.as_secs_f64() * 1e3))
                .unwrap_or_else(|| "-".into()),
        ])
    });
    f.render_widget(
        Table::new(
            vrow,
            [
                Constraint::Length(12),
                Constraint::Length(9),
                Constraint::Length(12),
                Constraint::Length(12),
            ],
        )
        .header(Row::new(vec!["vehicle", "state", "to isocline", "last msg"]).style(bold))
        .block(Block::bordered().title(" vehicles ")),
        area,
    );
}

/// Renders a snapshot into an off-screen buffer of `w × h` cells; returns
/// its text, one line per row.
pub fn render_to_string(s: &Snapshot, w: u16, h: u16) -> String {
    let mut term = Terminal::new(TestBackend::new(w, h)).expect("a test backend never fails");
    term.draw(|f| draw(f, s))
        .expect("a test backend never fails");
    let buf = term.backend().buffer();
    let mut out = String::new();
    for y in 0..buf.area.height {
        for x in 0..buf.area.width {
            out.push_str(buf[(x, y)].symbol());
        }
        out.push('\n');
    }
    out
}

/// `fleet top`: until the fleet ends (exit 0), `q` or Ctrl-C. Waits up to
/// `wait` for the fleet to appear (then exit 2). On a terminal it draws
/// full screen; otherwise it prints a snapshot every `every` and the last
/// one at the end.
pub fn run(fleet: &str, wait: Duration, every: Duration) -> i32 {
    let mut m = match Monitor::new(fleet) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let start = Instant::now();
    let tty = std::io::IsTerminal::is_terminal(&std::io::stdout());
    let mut term = tty.then(ratatui::init);
    let mut last_print: Option<Instant> = None;
    let code = loop {
        let s = m.poll();
        if !m.attached() && start.elapsed() > wait {
            break None;
        }
        match term.as_mut() {
            Some(t) => {
                let _ = t.draw(|f| draw(f, &s));
            }
            None if m.attached()
                && (s.ended || last_print.is_none_or(|p| p.elapsed() >= every)) =>
            {
                let h = 12 + s.processes.len() as u16 + s.vehicles.len() as u16;
                print!("{}", render_to_string(&s, 100, h));
                last_print = Some(Instant::now());
            }
            None => {}
        }
        if s.ended {
            break Some(0);
        }
        if ipc::termination_requested() {
            break Some(0);
        }
        if term.is_some() {
            use ratatui::crossterm::event::{self, Event, KeyCode, KeyModifiers};
            if event::poll(Duration::from_millis(250)).unwrap_or(false) {
                if let Ok(Event::Key(k)) = event::read() {
                    let ctrl_c =
                        k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
                    if k.code == KeyCode::Char('q') || k.code == KeyCode::Esc || ctrl_c {
                        break Some(0);
                    }
                }
            }
        } else {
            std::thread::sleep(Duration::from_millis(250)); // sync-ok: the monitor's refresh period
        }
    };
    if term.is_some() {
        ratatui::restore();
    }
    m.detach();
    match code {
        Some(c) => c,
        None => {
            eprintln!("error: no fleet `{fleet}` is running (waited {wait:?} for its world)");
            2
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_snapshot_renders_its_vehicles_and_processes() {
        let s = Snapshot {
            fleet: "demo".into(),
            tick: Some(120),
            t: Some(1.2),
            ticks_per_s: Some(99.5),
            phase: Some("forming"),
            processes: vec![ProcRow {
                name: "world".into(),
                pid: Some(42),
                alive: true,
                cpu_percent: Some(12.5),
                rss_kb: Some(2048),
            }],
            vehicles: (0..3)
                .map(|id| VehicleRow {
                    id,
                    state: if id == 1 { "lost" } else { "active" },
                    distance: Some(10.0 * id as f64),
                    last_message: Some(Duration::from_millis(7)),
                })
                .collect(),
            rejected: vec![("report".into(), 3)],
            ..Default::default()
        };
        let text = render_to_string(&s, 100, 20);
        for want in [
            "fleet demo",
            "99.5 ticks/s",
            "forming",
            "world",
            "42",
            "12.5",
            "2.0",
            "vehicle-2",
            "lost",
            "7 ms",
            "report 3",
        ] {
            assert!(text.contains(want), "{want} missing from\n{text}");
        }
    }
}
