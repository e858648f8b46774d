//! Running the real launcher (and through it the real fleet processes)
//! from tests: a watchdog on every run, a fleet name per test, and checks
//! that nothing is left behind.

use fleet_bus::ipc::Fleet;
use fleet_common::rundir::{RunDir, Summary};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// A finished launcher run.
#[derive(Debug)]
pub struct Finished {
    pub status: ExitStatus,
    pub stdout: String,
    pub stderr: String,
    pub wall: Duration,
}

/// The launcher binary (`fleet`, package `fleet-launcher`). Cargo puts a
/// workspace's binaries one folder above the test executables
/// (`target/<profile>/` against `target/<profile>/deps/`), so the tests
/// find it there rather than through `CARGO_BIN_EXE_*`, which only names
/// binaries of the test's own package. `FLEET_EXE` overrides it.
pub fn fleet_exe() -> &'static str {
    static EXE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    EXE.get_or_init(|| {
        if let Some(p) = std::env::var_os("FLEET_EXE") {
            return p.to_string_lossy().into_owned();
        }
        let exe = std::env::current_exe().expect("the test executable's path");
        let dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("the test executable lives in target/<profile>/deps");
        let fleet = dir.join("fleet");
        assert!(
            fleet.is_file(),
            "{} is missing: run the tests with `cargo test --workspace`, which builds it",
            fleet.display()
        );
        fleet.to_string_lossy().into_owned()
    })
}

/// The wall clock's turn: held by a test for as long as it runs fleets
/// whose checks depend on the wall clock (realtime runs whose tracking,
/// timing or liveness is measured), so that no two such fleets share the
/// cores, whichever file their tests are in. Lockstep and reference runs
/// do not take it: they may run beside it, being deterministic. A test
/// that failed while holding it passes it on all the same.
pub fn wall_clock_turn() -> std::sync::MutexGuard<'static, ()> {
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

/// A fleet name unique to this test process and tag.
pub fn fleet_name(tag: &str) -> String {
    format!("{tag}-{}", std::process::id())
}

/// Runs `exe args...` and waits for it with a watchdog: past `deadline`
/// the launcher gets SIGTERM (it stops its fleet), then SIGKILL, and the
/// test fails.
pub fn run_launcher(exe: &str, args: &[String], deadline: Duration) -> Finished {
    run_launcher_with(exe, args, &[], deadline)
}

/// [`run_launcher`] with extra environment variables.
pub fn run_launcher_with(
    exe: &str,
    args: &[String],
    env: &[(&str, &str)],
    deadline: Duration,
) -> Finished {
    let start = Instant::now();
    let mut cmd = Command::new(exe);
    cmd.envs(env.iter().copied());
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .env("RUST_LOG", "info");
    cmd.process_group(0);
    let child = cmd
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {exe}: {e}"));
    let pid = child.id() as i32;
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let out = child.wait_with_output();
        let _ = tx.send(out);
    });
    match rx.recv_timeout(deadline) {
        Ok(out) => {
            let out = out.expect("wait for the launcher");
            Finished {
                status: out.status,
                stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
                stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
                wall: start.elapsed(),
            }
        }
        Err(_) => {
            // SAFETY: signalling a child we started.
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
            if rx.recv_timeout(Duration::from_secs(10)).is_err() {
                unsafe {
                    libc::kill(pid, libc::SIGKILL);
                }
            }
            panic!(
                "watchdog: `{exe} {}` did not finish within {deadline:?}",
                args.join(" ")
            );
        }
    }
}

/// Builds an argument list from `&str`s.
pub fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// Asserts the fleet left no node and no shared-memory file.
pub fn assert_nothing_left(fleet: &str) {
    let f = Fleet::new(fleet).expect("fleet name");
    let nodes = f.nodes();
    assert!(
        nodes.is_empty(),
        "fleet {fleet} left nodes behind: {nodes:?}"
    );
    let files = f.leftover_files();
    assert!(
        files.is_empty(),
        "fleet {fleet} left files behind: {files:?}"
    );
}

/// Reads a run directory's `summary.json` (panics with the reason if it
/// cannot be read or does not parse).
pub fn summary(dir: &Path) -> Summary {
    RunDir::new(dir)
        .read_summary()
        .unwrap_or_else(|e| panic!("{e}"))
}

/// `dir/name`.
pub fn file(dir: &Path, name: &str) -> PathBuf {
    dir.join(name)
}

/// Waits (on the fleet's status events, with a deadline) until the
/// coordinator of `fleet` has published a status for tick ≥ `tick`.
pub fn wait_for_tick(fleet: &str, tick: u64, deadline: Duration) -> bool {
    wait_for_tick_on(fleet, None, tick, deadline)
}

/// [`wait_for_tick`] in the domain of host `host` of a fleet across hosts
/// (the coordinator's status reaches the world's host, `h0`).
pub fn wait_for_tick_on(fleet: &str, host: Option<&str>, tick: u64, deadline: Duration) -> bool {
    let f = Fleet::in_domain(fleet, host).expect("fleet name");
    let reached = observe_tick(&f, tick, deadline);
    // An observer that outlived the fleet removes what its node kept of the
    // fleet's domain (refused while any other node of the fleet exists).
    f.remove_domain_if_unused();
    reached
}

fn observe_tick(f: &Fleet, tick: u64, deadline: Duration) -> bool {
    let end = Instant::now() + deadline;
    // The fleet may not exist yet: retry the node until its services do.
    let node = loop {
        if let Ok(n) = f.node("observer") {
            break n;
        }
        if Instant::now() > end {
            return false;
        }
    };
    let Ok(mut status) = node.subscriber::<fleet_bus::msg::StatusMsg>(&fleet_bus::ipc::STATUS)
    else {
        return false;
    };
    while Instant::now() < end {
        let mut newest = 0;
        let _ = status.drain(|s, _| newest = newest.max(s.tick));
        if newest >= tick {
            return true;
        }
        let _ = status.wait(Duration::from_millis(100));
    }
    false
}

/// Starts `cmd` (a launcher of the fleet `fleet`) in the background, its
/// output discarded, and waits until the fleet, seen from the domain of
/// `host` (None: the fleet's own), has reached `tick`. Past `deadline` the
/// launcher gets SIGTERM (it stops its fleet) and the test fails.
fn start_cmd_until_tick(
    mut cmd: Command,
    fleet: &str,
    host: Option<&str>,
    tick: u64,
    deadline: Duration,
) -> std::process::Child {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {:?}: {e}", cmd.get_program()));
    if !wait_for_tick_on(fleet, host, tick, deadline) {
        // SAFETY: signalling a child we started.
        unsafe {
            libc::kill(child.id() as i32, libc::SIGTERM);
        }
        let _ = child.wait();
        panic!("the fleet `{fleet}` did not reach tick {tick} within {deadline:?}");
    }
    child
}

/// Ctrl-C for a launcher started in the background: SIGINT, then its exit
/// status, waited for on a thread with a watchdog of `deadline` (past it
/// the test fails).
pub fn interrupt(child: std::process::Child, deadline: Duration) -> std::process::ExitStatus {
    let mut child = child;
    // SAFETY: signalling a child we started.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait());
    });
    rx.recv_timeout(deadline)
        .unwrap_or_else(|_| panic!("watchdog: no exit {deadline:?} after SIGINT"))
        .expect("wait for the launcher")
}

/// Pids of every process whose command line names `--fleet <fleet>`.
pub fn fleet_pids(fleet: &str) -> Vec<i32> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir("/proc") else {
        return out;
    };
    for e in rd.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<&[u8]> = cmd.split(|b| *b == 0).collect();
        if args
            .windows(2)
            .any(|w| w[0] == b"--fleet" && w[1] == fleet.as_bytes())
        {
            out.push(pid);
        }
    }
    out
}

/// The pids of the fleet's live processes whose executable is `bin` (and,
/// for a vehicle, whose `--id` is `id`).
pub fn pids_of(fleet: &str, bin: &str, id: Option<usize>) -> Vec<i32> {
    fleet_pids(fleet)
        .into_iter()
        .filter(|pid| {
            let Ok(cmd) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
                return false;
            };
            let a: Vec<String> = cmd
                .split(|b| *b == 0)
                .map(|s| String::from_utf8_lossy(s).into_owned())
                .collect();
            let is_bin = a.first().is_some_and(|e| e.ends_with(&format!("/{bin}")));
            let id_ok = id.is_none_or(|i| {
                a.windows(2)
                    .any(|w| w[0] == "--id" && w[1] == i.to_string())
            });
            is_bin && id_ok
        })
        .collect()
}

/// [`pids_of`] that must find exactly one.
pub fn pid_of(fleet: &str, bin: &str, id: Option<usize>) -> i32 {
    let found = pids_of(fleet, bin, id);
    assert_eq!(found.len(), 1, "{bin} {id:?} of {fleet}: {found:?}");
    found[0]
}

/// Another binary cargo built next to the launcher (`coordinator`, ...).
pub fn sibling_exe(name: &str) -> String {
    let p = Path::new(fleet_exe()).parent().unwrap().join(name);
    assert!(p.is_file(), "{} is not built", p.display());
    p.to_string_lossy().into_owned()
}

/// Sends `sig` to process `pid` (of a fleet the test started).
pub fn signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) on a pid of a fleet this test started.
    unsafe {
        libc::kill(pid, sig);
    }
}

/// Waits for the exit of a launcher started in the background, failing
/// the test past `deadline` (the launcher then gets SIGTERM).
pub fn wait_exit(child: std::process::Child, deadline: Duration) -> ExitStatus {
    let mut child = child;
    let pid = child.id() as i32;
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait());
    });
    match rx.recv_timeout(deadline) {
        Ok(st) => st.expect("wait for the launcher"),
        Err(_) => {
            signal(pid, libc::SIGTERM);
            panic!("watchdog: the launcher did not finish within {deadline:?}");
        }
    }
}

/// How long process `pid` takes to be gone (reaped by its parent), polled
/// every 10 ms; None if it is still there after `deadline`.
pub fn gone_within(pid: i32, deadline: Duration) -> Option<Duration> {
    let start = Instant::now();
    while start.elapsed() < deadline {
        if !Path::new(&format!("/proc/{pid}")).exists() {
            return Some(start.elapsed());
        }
        std::thread::sleep(Duration::from_millis(10)); // sync-ok: polling for a process's end, bounded by `deadline`
    }
    None
}

/// Asserts that every live vehicle of the run in `dir` read the field at
/// every tick, i.e. was in water and on the grid (a reading is `None` on
/// land or off the grid); returns the number of rows of `vehicles.csv`.
pub fn assert_always_in_water(dir: &Path, tag: &str) -> u64 {
    let mut rows = 0u64;
    RunDir::new(dir)
        .for_each_vehicle(|r| {
            rows += 1;
            assert!(
                !r.row.alive || r.row.true_value.is_some(),
                "{tag}: vehicle {} on land or off the grid at t = {} s: ({}, {})",
                r.row.id,
                r.t,
                r.row.x,
                r.row.y
            );
        })
        .unwrap_or_else(|e| panic!("{tag}: {}: {e}", dir.display()));
    rows
}

/// A launcher run to start from a test: its own fleet name (the tag and
/// this test process's pid, so that tests never see each other's services),
/// its own run directory in a scratch folder, `--quiet`, and a deadline
/// past which the watchdog stops it and the test fails. `run` checks that
/// the fleet left no node and no shared-memory file behind.
///
/// The command line is the arguments given, in order, then `--quiet`,
/// `--fleet NAME` and `--out DIR` (each when it applies).
///
/// ```text
/// let r = Launch::new("kill").scenario("paper-fig5a").args(&["--kill", "2@30"]).run();
/// assert!(r.status.success(), "{}", r.stderr);
/// let s = r.summary();
/// // A subcommand: exactly these words, and what is asked for.
/// let r = Launch::bare(&["sweep", spec]).out(&dir).quiet().run();
/// ```
#[derive(Debug)]
pub struct Launch {
    fleet: String,
    out: PathBuf,
    scratch: Option<crate::scratch::Scratch>,
    args: Vec<String>,
    env: Vec<(String, String)>,
    deadline: Duration,
    quiet: bool,
    fleet_arg: bool,
    out_arg: bool,
    check_left: bool,
}

/// A finished [`Launch`]: how it ended, what it printed, where its run
/// directory is (kept as long as this value lives).
#[derive(Debug)]
pub struct Ran {
    pub status: ExitStatus,
    pub stdout: String,
    pub stderr: String,
    pub wall: Duration,
    /// The run directory (`--out`); empty for a [`Launch::bare`] run
    /// without one.
    pub out: PathBuf,
    /// The fleet name it ran under (empty for a bare run without one).
    pub fleet: String,
    _scratch: Option<crate::scratch::Scratch>,
}

impl Launch {
    /// The default deadline of a run.
    pub const DEADLINE: Duration = Duration::from_secs(300);

    /// A quiet run named `tag`, into `<scratch>/run`.
    pub fn new(tag: &str) -> Launch {
        let scratch = crate::scratch::Scratch::new(tag);
        Launch {
            fleet: fleet_name(tag),
            out: scratch.join("run"),
            scratch: Some(scratch),
            args: Vec::new(),
            env: Vec::new(),
            deadline: Self::DEADLINE,
            quiet: true,
            fleet_arg: true,
            out_arg: true,
            check_left: true,
        }
    }

    /// The launcher with exactly `args` and nothing added (no `--quiet`,
    /// `--fleet` or `--out` unless [`quiet`](Self::quiet),
    /// [`fleet`](Self::fleet) or [`out`](Self::out) ask for them), no
    /// scratch folder: for subcommands (`sweep`, `compare`,
    /// `export-mcap`, `bench-skeleton`) and command lines without a run
    /// directory.
    pub fn bare(args: &[&str]) -> Launch {
        Launch {
            fleet: String::new(),
            out: PathBuf::new(),
            scratch: None,
            args: Vec::new(),
            env: Vec::new(),
            deadline: Self::DEADLINE,
            quiet: false,
            fleet_arg: false,
            out_arg: false,
            check_left: true,
        }
        .args(args)
    }

    /// `--scenario NAME|FILE`.
    pub fn scenario(self, s: impl AsRef<std::ffi::OsStr>) -> Launch {
        let s = s.as_ref().to_string_lossy().into_owned();
        self.args(&["--scenario", &s])
    }

    /// `--mode MODE`.
    pub fn mode(self, m: &str) -> Launch {
        self.args(&["--mode", m])
    }

    /// More arguments, in order, after those given so far.
    pub fn args(mut self, a: &[&str]) -> Launch {
        self.args.extend(a.iter().map(|s| s.to_string()));
        self
    }

    /// More arguments built at run time.
    pub fn args_owned(mut self, a: impl IntoIterator<Item = String>) -> Launch {
        self.args.extend(a);
        self
    }

    /// The run directory, instead of the scratch folder's `run`, as
    /// `--out DIR` (a bare command line gets it too).
    pub fn out(mut self, dir: &Path) -> Launch {
        self.out = dir.to_path_buf();
        self.out_arg = true;
        self
    }

    /// The fleet name, instead of the tag's, as `--fleet NAME` (a bare
    /// command line gets it too; `no_fleet_arg` after this leaves it off).
    pub fn fleet(mut self, name: &str) -> Launch {
        self.fleet = name.to_string();
        self.fleet_arg = true;
        self
    }

    /// No `--fleet` on the command line (the launcher's default name):
    /// for a subcommand that takes none.
    pub fn no_fleet_arg(mut self) -> Launch {
        self.fleet_arg = false;
        self
    }

    /// The watchdog's deadline.
    pub fn deadline(mut self, d: Duration) -> Launch {
        self.deadline = d;
        self
    }

    /// An environment variable of the launcher.
    pub fn env(mut self, key: &str, value: &str) -> Launch {
        self.env.push((key.to_string(), value.to_string()));
        self
    }

    /// Without `--quiet` (the progress line and the table on stderr).
    pub fn loud(mut self) -> Launch {
        self.quiet = false;
        self
    }

    /// With `--quiet` (for a [`bare`](Self::bare) command line; a
    /// [`new`](Self::new) one has it already).
    pub fn quiet(mut self) -> Launch {
        self.quiet = true;
        self
    }

    /// `run` does not check that nothing of the fleet is left: for a run
    /// while another process of its fleet name lives on (a fleet already
    /// running under it, a rogue publisher), which the test checks itself
    /// once that is gone.
    pub fn no_leftover_check(mut self) -> Launch {
        self.check_left = false;
        self
    }

    /// The fleet name this run uses.
    pub fn fleet_name(&self) -> &str {
        &self.fleet
    }

    /// The run directory this run writes.
    pub fn out_dir(&self) -> &Path {
        &self.out
    }

    /// The whole command line after the executable.
    pub fn command_line(&self) -> Vec<String> {
        let mut a = self.args.clone();
        if self.quiet {
            a.push("--quiet".into());
        }
        if self.fleet_arg {
            a.extend(["--fleet".to_string(), self.fleet.clone()]);
        }
        if self.out_arg {
            a.extend(["--out".to_string(), self.out.to_string_lossy().into_owned()]);
        }
        a
    }

    /// The launcher with this command line and environment, for a test
    /// that starts it its own way (its stdio, its process group). Keep
    /// the `Launch` alive while it runs: its scratch folder goes with it.
    pub fn command(&self) -> Command {
        let mut cmd = Command::new(fleet_exe());
        cmd.args(self.command_line())
            .envs(self.env.iter().map(|(k, v)| (k, v)));
        cmd
    }

    /// Runs it to the end (or the deadline) and checks that nothing of the
    /// fleet is left behind.
    pub fn run(self) -> Ran {
        let a = self.command_line();
        let env: Vec<(&str, &str)> = self
            .env
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        let f = run_launcher_with(fleet_exe(), &a, &env, self.deadline);
        if self.fleet_arg && self.check_left {
            assert_nothing_left(&self.fleet);
        }
        Ran {
            status: f.status,
            stdout: f.stdout,
            stderr: f.stderr,
            wall: f.wall,
            out: self.out,
            fleet: self.fleet,
            _scratch: self.scratch,
        }
    }

    /// Starts it in the background (output discarded) and returns once the
    /// fleet has reached `tick`, for a test that then signals or kills it.
    /// Past the deadline the launcher gets SIGTERM and the test fails.
    pub fn start_until_tick(self, tick: u64) -> (std::process::Child, Ran) {
        self.start_until_tick_on(None, tick)
    }

    /// [`start_until_tick`](Self::start_until_tick) watching the domain of
    /// host `host` of a fleet across hosts (the coordinator's status
    /// reaches the world's host, `h0`).
    pub fn start_until_tick_on(self, host: Option<&str>, tick: u64) -> (std::process::Child, Ran) {
        let child = start_cmd_until_tick(self.command(), &self.fleet, host, tick, self.deadline);
        let ran = Ran {
            status: ExitStatus::default(),
            stdout: String::new(),
            stderr: String::new(),
            wall: Duration::ZERO,
            out: self.out,
            fleet: self.fleet,
            _scratch: self.scratch,
        };
        (child, ran)
    }
}

impl Ran {
    /// Its `summary.json`.
    pub fn summary(&self) -> Summary {
        summary(&self.out)
    }

    /// `out/name`.
    pub fn file(&self, name: &str) -> PathBuf {
        self.out.join(name)
    }

    /// Asserts the exit code, showing stderr when it differs.
    pub fn expect_code(&self, code: i32) -> &Ran {
        assert_eq!(self.status.code(), Some(code), "{}", self.stderr);
        self
    }
}
