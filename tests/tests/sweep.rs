//! Campaigns (`fleet sweep`): the rows of runs.csv are the runs a user
//! would get alone, summary.csv's statistics are those of runs.csv, shards
//! merge into the same outputs as one run, an interrupted sweep resumes
//! with only its missing runs, and bad specs exit 2 naming the key.

use fleet_campaign::sweep::metric_columns;
use fleet_common::rundir::{RunDir, Summary};
use fleet_common::stats;
use fleet_tests::harness::{Launch, Ran};
use fleet_tests::scratch::Scratch;
use std::io::BufRead;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

const DEADLINE: Duration = Duration::from_secs(300);

/// A 3 × 3 sweep of fig. 5a, long enough to reach the isocline (first
/// contact is at about 13 s).
fn spec(seeds: usize, duration: f64) -> String {
    format!(
        "name = \"beta-noise\"\nbase = \"paper-fig5a\"\nseeds = {seeds}\n\
         [set]\nduration = {duration:?}\nsensor.noise = \"uniform\"\n\
         [[axis]]\nkey = \"tracking.beta1\"\nvalues = [20.0, 40.0, 80.0]\n\
         [[axis]]\nkey = \"sensor.noise_level\"\nrange = {{ from = 0.0, to = 20.0, step = 10.0 }}\n"
    )
}

fn write_spec(dir: &Scratch, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// `fleet sweep` with `words` (a spec, or `merge` and its folders), into
/// `out`; nothing else on the command line unless asked for (`.quiet()`).
fn sweep(words: &[&str], out: &Path) -> Launch {
    Launch::bare(&["sweep"])
        .args(words)
        .out(out)
        .deadline(DEADLINE)
}

fn ok(f: &Ran) {
    assert!(
        f.status.success(),
        "{:?}\nstdout {}\nstderr {}",
        f.status,
        f.stdout,
        f.stderr
    );
}

/// A CSV file as rows of fields (RFC 4180 quotes).
fn read_csv(p: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    text.lines()
        .map(|line| {
            let mut fields = Vec::new();
            let mut cur = String::new();
            let mut quoted = false;
            let mut chars = line.chars().peekable();
            while let Some(c) = chars.next() {
                match (c, quoted) {
                    ('"', true) if chars.peek() == Some(&'"') => {
                        cur.push('"');
                        chars.next();
                    }
                    ('"', q) => quoted = !q,
                    (',', false) => fields.push(std::mem::take(&mut cur)),
                    (c, _) => cur.push(c),
                }
            }
            fields.push(cur);
            fields
        })
        .collect()
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// runs.csv's lines without the wall-time column (the one figure that
/// differs between two runs of the same case), sorted.
fn runs_without_wall_time(dir: &Path) -> Vec<String> {
    let rows = read_csv(&dir.join("runs.csv"));
    let w = col(&rows[0], "wall_time_s");
    assert_eq!(w, rows[0].len() - 1, "wall time is the last column");
    let text = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let mut lines: Vec<String> = text
        .lines()
        .map(|l| l.rsplit_once(',').expect("a last column").0.to_string())
        .collect();
    lines.sort();
    lines
}

fn sorted_lines(p: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    v.sort();
    v
}

/// A summary without what differs between two runs of the same case: the
/// wall-clock timings, and the command line and date of its provenance.
fn without_timings(mut s: Summary) -> Summary {
    s.wall_time_s = 0.0;
    s.tick_loop_s = None;
    s.ticks_per_s = None;
    if let Some(p) = &mut s.provenance {
        assert!(!p.command_line.is_empty() && !p.date.is_empty());
        p.command_line.clear();
        p.date.clear();
    }
    s
}

fn field(v: &serde_json::Value, dotted: &str) -> String {
    match dotted.split('.').fold(v, |v, k| &v[k]) {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// t(0.975, 19) from the tables.
const T975_19: f64 = 2.093_024_054_408_263;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn a_3x3_sweep_of_20_seeds_gives_180_rows_equal_to_runs_alone_and_statistics_of_them() {
    let dir = Scratch::new("sweep-180");
    let spec = write_spec(&dir, "sweep.toml", &spec(20, 16.0));
    let out = dir.join("out");
    let f = sweep(&[&spec], &out).quiet().run();
    ok(&f);
    let rows = read_csv(&out.join("runs.csv"));
    let header = &rows[0];
    let rows = &rows[1..];
    assert_eq!(rows.len(), 180, "one row per run");
    let (c_case, c_b, c_n, c_seed, c_status) = (
        col(header, "case"),
        col(header, "tracking.beta1"),
        col(header, "sensor.noise_level"),
        col(header, "seed"),
        col(header, "status"),
    );
    assert!(
        rows.iter().all(|r| r[c_status] == "completed"),
        "every run reached the isocline"
    );
    // A few rows: the same case run alone with the launcher.
    let metric_cols = metric_columns();
    for k in [0usize, 67, 179] {
        let r = &rows[k];
        let case = out.join("cases").join(&r[c_case]);
        let alone = dir.join(&format!("alone-{k}"));
        let f = Launch::new(&format!("alone-{k}"))
            .no_fleet_arg()
            .mode("reference")
            .scenario(case.join("scenario.toml"))
            .out(&alone)
            .deadline(DEADLINE)
            .run();
        ok(&f);
        let s_alone = RunDir::new(&alone).read_summary().unwrap();
        let s_case = RunDir::new(&case).read_summary().unwrap();
        assert_eq!(
            without_timings(s_case),
            without_timings(s_alone.clone()),
            "row {k}"
        );
        assert_eq!(s_alone.seed.to_string(), r[c_seed]);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(alone.join("summary.json")).unwrap())
                .unwrap();
        for m in &metric_cols {
            assert_eq!(r[col(header, m)], field(&v, m), "row {k} column {m}");
        }
        let sc = std::fs::read_to_string(case.join("scenario.toml")).unwrap();
        assert!(sc.contains(&format!("beta1 = {}", r[c_b])), "{sc}");
        assert!(sc.contains(&format!("noise_level = {}", r[c_n])), "{sc}");
    }
    // summary.csv: recomputed from runs.csv.
    let sum = read_csv(&out.join("summary.csv"));
    let sh = &sum[0];
    assert_eq!(sum.len() - 1, 9, "one row per setting");
    for s in &sum[1..] {
        let mine: Vec<&Vec<String>> = rows
            .iter()
            .filter(|r| {
                r[c_b] == s[col(sh, "tracking.beta1")] && r[c_n] == s[col(sh, "sensor.noise_level")]
            })
            .collect();
        assert_eq!(s[col(sh, "runs")], "20");
        assert_eq!(s[col(sh, "completed")], "20");
        for f in ["no_contact", "holding", "failed"] {
            assert_eq!(s[col(sh, f)], "0", "{f}");
        }
        for (metric, short) in [
            ("tracking.rms_distance_rel", "rms_distance_rel"),
            ("tracking.p95_distance_rel", "p95_distance_rel"),
            ("tracking.coverage", "coverage"),
        ] {
            let xs: Vec<f64> = mine
                .iter()
                .map(|r| r[col(header, metric)].parse::<f64>().unwrap())
                .collect();
            let n = xs.len() as f64;
            let mean = xs.iter().sum::<f64>() / n;
            let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            let h = T975_19 * sd / n.sqrt();
            let mut sorted = xs.clone();
            sorted.sort_by(f64::total_cmp);
            let median = 0.5 * (sorted[9] + sorted[10]);
            // p95 of 20: position 0.95 · 19 = 18.05.
            let p95 = sorted[18] + 0.05 * (sorted[19] - sorted[18]);
            let got = |st: &str| s[col(sh, &format!("{short}_{st}"))].parse::<f64>().unwrap();
            assert_eq!(s[col(sh, &format!("{short}_n"))], "20");
            for (st, want) in [
                ("mean", mean),
                ("sd", sd),
                ("ci95_lo", mean - h),
                ("ci95_hi", mean + h),
                ("median", median),
                ("p95", p95),
            ] {
                assert!(close(got(st), want), "{short}_{st}: {} vs {want}", got(st));
            }
        }
        // Loop time: no run closes a loop in 16 s; the figure is empty, not 0.
        assert_eq!(s[col(sh, "loop_time_s_n")], "0");
        assert_eq!(s[col(sh, "loop_time_s_mean")], "");
    }
    assert!((stats::t975(19) - T975_19).abs() < 1e-9);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("9 settings × 20 seeds = 180 runs"),
        "{report}"
    );
}

#[test]
fn three_shards_run_apart_and_merged_equal_one_sweep() {
    let dir = Scratch::new("sweep-shards");
    let spec = write_spec(&dir, "sweep.toml", &spec(2, 16.0));
    let whole = dir.join("whole");
    ok(&sweep(&[&spec], &whole).quiet().args(&["--jobs", "2"]).run());
    // Three processes side by side, one shard each.
    let shards: Vec<PathBuf> = (1..=3).map(|k| dir.join(&format!("shard-{k}"))).collect();
    let handles: Vec<_> = shards
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let (spec, d) = (spec.clone(), d.clone());
            std::thread::spawn(move || {
                let shard = format!("{}/3", k + 1);
                sweep(&[&spec], &d)
                    .quiet()
                    .args(&["--jobs", "1", "--shard", &shard])
                    .run()
            })
        })
        .collect();
    for h in handles {
        ok(&h.join().unwrap());
    }
    for d in &shards {
        assert_eq!(
            read_csv(&d.join("runs.csv")).len() - 1,
            6,
            "18 runs in 3 slices"
        );
    }
    let merged = dir.join("merged");
    let mut a = vec!["merge"];
    a.extend(shards.iter().map(|d| d.to_str().unwrap()));
    ok(&sweep(&a, &merged).run());
    assert_eq!(
        runs_without_wall_time(&merged),
        runs_without_wall_time(&whole)
    );
    assert_eq!(
        sorted_lines(&merged.join("summary.csv")),
        sorted_lines(&whole.join("summary.csv"))
    );
    // In fact in the same order: both are written in the sweep's order.
    assert_eq!(
        std::fs::read(merged.join("summary.csv")).unwrap(),
        std::fs::read(whole.join("summary.csv")).unwrap()
    );
}

/// Case directories present, with their summary's modification time.
fn finished_cases(out: &Path) -> Vec<(String, std::time::SystemTime, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(out.join("cases"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .map(|n| {
            let p = out.join("cases").join(&n).join("summary.json");
            let meta = std::fs::metadata(&p).unwrap();
            (n, meta.modified().unwrap(), std::fs::read(&p).unwrap())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn an_interrupted_sweep_resumes_with_only_the_missing_runs() {
    let dir = Scratch::new("sweep-resume");
    let spec = write_spec(&dir, "sweep.toml", &spec(3, 40.0));
    let out = dir.join("out");
    // Started in the background; the first progress line says a run ended.
    let mut child = sweep(&[&spec], &out)
        .args(&["--jobs", "1"])
        .command()
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send(line);
        }
    });
    let mut seen = Vec::new();
    loop {
        let line = rx
            .recv_timeout(DEADLINE)
            .unwrap_or_else(|_| panic!("no progress line; saw {seen:?}"));
        let first_run_done = line.contains("1/27 runs");
        seen.push(line);
        if first_run_done {
            break;
        }
    }
    let status = fleet_tests::harness::interrupt(child, DEADLINE);
    assert_eq!(status.code(), Some(130), "{seen:?}");
    let before = finished_cases(&out);
    assert!(
        !before.is_empty() && before.len() < 27,
        "interrupted in the middle: {} of 27 done",
        before.len()
    );
    assert!(
        !out.join("runs.csv").exists(),
        "no outputs from an unfinished sweep"
    );
    // Resumed: only the missing runs run, the finished ones stay untouched.
    let f = sweep(&[&spec], &out).quiet().run();
    ok(&f);
    let n = before.len();
    assert!(
        f.stderr
            .contains(&format!("{n} already done, {} to run", 27 - n)),
        "{}",
        f.stderr
    );
    assert!(
        f.stdout.contains(&format!("ran {} runs", 27 - n)),
        "{}",
        f.stdout
    );
    let after = finished_cases(&out);
    assert_eq!(after.len(), 27);
    for b in &before {
        assert!(after.contains(b), "case {} was run again", b.0);
    }
    // Equal to an uninterrupted sweep.
    let whole = dir.join("whole");
    ok(&sweep(&[&spec], &whole).quiet().run());
    assert_eq!(runs_without_wall_time(&out), runs_without_wall_time(&whole));
    assert_eq!(
        std::fs::read(out.join("summary.csv")).unwrap(),
        std::fs::read(whole.join("summary.csv")).unwrap()
    );
    // A third start has nothing left to do.
    let f = sweep(&[&spec], &out).quiet().run();
    ok(&f);
    assert!(f.stdout.contains("ran 0 runs"), "{}", f.stdout);
}

#[test]
fn bad_specs_and_options_exit_2_naming_what_is_wrong() {
    let dir = Scratch::new("sweep-bad");
    let base = "base = \"paper-fig5a\"\nseeds = 2\n[set]\nduration = 1.0\n";
    let cases: Vec<(&str, String, Vec<&str>, &str)> = vec![
        (
            "unknown spec key",
            format!("{base}seedz = 3\n"),
            vec![],
            "seedz",
        ),
        (
            "unknown scenario key",
            format!("{base}[[axis]]\nkey = \"tracking.betaX\"\nvalues = [1.0]\n"),
            vec![],
            "betaX",
        ),
        (
            "empty axis",
            format!("{base}[[axis]]\nkey = \"tracking.beta1\"\nvalues = []\n"),
            vec![],
            "empty",
        ),
        (
            "wrong type",
            format!("{base}[[axis]]\nkey = \"vehicles\"\nvalues = [\"five\"]\n"),
            vec![],
            "invalid type",
        ),
        (
            "out of range",
            format!("{base}[[axis]]\nkey = \"vehicles\"\nvalues = [2]\n"),
            vec![],
            "vehicles",
        ),
        (
            "shard 0/0",
            base.to_string(),
            vec!["--shard", "0/0"],
            "--shard 0/0",
        ),
        (
            "shard 4/3",
            base.to_string(),
            vec!["--shard", "4/3"],
            "--shard 4/3",
        ),
        (
            "keep",
            base.to_string(),
            vec!["--keep", "rows"],
            "--keep rows",
        ),
        (
            "cpus",
            base.to_string(),
            vec!["--mode", "lockstep", "--cpus", "one"],
            "--cpus",
        ),
        (
            "a cpu this process may not use",
            base.to_string(),
            vec!["--mode", "lockstep", "--cpus", "4095"],
            "--cpus 4095: CPU 4095 is not available",
        ),
    ];
    for (what, text, extra, needle) in cases {
        let spec = write_spec(&dir, "bad.toml", &text);
        let out = dir.join("bad-out");
        let f = sweep(&[&spec], &out).quiet().args(&extra).run();
        assert_eq!(f.status.code(), Some(2), "{what}: {}", f.stderr);
        let lines: Vec<&str> = f.stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{what}: one line: {}", f.stderr);
        assert!(
            lines[0].starts_with("error: ") && lines[0].contains(needle),
            "{what}: {}",
            f.stderr
        );
        assert!(!out.exists(), "{what}: nothing written");
    }
    // Slices of two different sweeps do not merge.
    let a_spec = write_spec(
        &dir,
        "a.toml",
        &format!("{base}[[axis]]\nkey = \"tracking.beta1\"\nvalues = [30.0]\n"),
    );
    let b_spec = write_spec(
        &dir,
        "b.toml",
        &format!("{base}[[axis]]\nkey = \"tracking.beta1\"\nvalues = [50.0]\n"),
    );
    let (a_out, b_out) = (dir.join("a"), dir.join("b"));
    ok(&sweep(&[&a_spec], &a_out)
        .quiet()
        .args(&["--shard", "1/2"])
        .run());
    ok(&sweep(&[&b_spec], &b_out)
        .quiet()
        .args(&["--shard", "2/2"])
        .run());
    let merged = dir.join("m");
    let f = sweep(
        &["merge", a_out.to_str().unwrap(), b_out.to_str().unwrap()],
        &merged,
    )
    .run();
    assert_eq!(f.status.code(), Some(2), "{}", f.stderr);
    assert!(f.stderr.contains("another sweep"), "{}", f.stderr);
    assert!(!merged.exists());
    // Nor does another sweep resume in a sweep's directory.
    let f = sweep(&[&b_spec], &a_out).quiet().run();
    assert_eq!(f.status.code(), Some(2), "{}", f.stderr);
    assert!(f.stderr.contains("another sweep"), "{}", f.stderr);
}

#[test]
fn compare_with_seeds_gives_each_methods_mean_and_interval_and_a_verdict() {
    let dir = Scratch::new("compare-seeds");
    let file = dir.join("short.toml");
    let mut sc = fleet_common::scenario::Scenario::builtin("paper-fig5a").unwrap();
    sc.name = "short-fig5a".into();
    sc.duration = 16.0;
    std::fs::write(&file, sc.to_toml()).unwrap();
    let out = dir.join("out");
    let f = Launch::bare(&[
        "compare",
        "--scenario",
        file.to_str().unwrap(),
        "--seeds",
        "3",
        "--only",
        "normal-tangent,bias-corrected",
    ])
    .out(&out)
    .deadline(DEADLINE)
    .run();
    ok(&f);
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    for m in ["normal-tangent", "bias-corrected"] {
        let rms: Vec<f64> = (1..=3)
            .map(|s| {
                let d = out.join("short-fig5a").join(m).join(format!("seed-{s}"));
                let sum = RunDir::new(&d).read_summary().unwrap();
                assert_eq!(sum.seed, s);
                sum.tracking.rms_distance_rel.unwrap()
            })
            .collect();
        let st = stats::stats(&rms);
        let (lo, hi) = st.ci95.unwrap();
        let cell = format!(
            "| `short-fig5a` | {m} | 3 | 0 | 0 | 0 | {:.2} ± {:.2} % |",
            100.0 * st.mean.unwrap(),
            100.0 * (hi - lo) / 2.0
        );
        assert!(md.contains(&cell), "{cell} not in\n{md}");
    }
    assert!(md.contains("- `short-fig5a`: lowest mean RMS **"), "{md}");
    assert!(md.contains("the lead is"), "{md}");
    // Seeds need the reference mode and two runs at least.
    for bad in [
        vec!["--seeds", "1"],
        vec!["--seeds", "3", "--mode", "lockstep"],
    ] {
        let f = Launch::bare(&["compare", "--scenario", file.to_str().unwrap()])
            .out(&dir.join("bad"))
            .args(&bad)
            .deadline(DEADLINE)
            .run();
        assert_eq!(f.status.code(), Some(2), "{bad:?}: {}", f.stderr);
        assert!(f.stderr.contains("--seeds"), "{}", f.stderr);
    }
}

#[test]
fn a_lockstep_sweep_runs_real_fleets_and_leaves_nothing_behind() {
    let dir = Scratch::new("sweep-lockstep");
    let text = "base = \"paper-fig5a\"\nseeds = 2\n[set]\nduration = 16.0\n\
                [[axis]]\nkey = \"tracking.beta1\"\nvalues = [20.0, 30.0, 40.0, 50.0, 60.0]\n";
    let spec = write_spec(&dir, "sweep.toml", text);
    let prefix = fleet_tests::harness::fleet_name("sweep-lock");
    let out = dir.join("lockstep");
    // Its fleets are PREFIX-0 to PREFIX-9, each checked below.
    ok(&sweep(&[&spec, "--mode", "lockstep", "--jobs", "2"], &out)
        .fleet(&prefix)
        .quiet()
        .no_leftover_check()
        .run());
    let rows = read_csv(&out.join("runs.csv"));
    assert_eq!(rows.len() - 1, 10);
    let st = col(&rows[0], "status");
    assert!(rows[1..].iter().all(|r| r[st] == "completed"), "{rows:?}");
    for r in &rows[1..] {
        let s = RunDir::new(out.join("cases").join(&r[0]))
            .read_summary()
            .unwrap();
        assert_eq!(s.mode, "lockstep");
        // The sweep placed its fleets once: no case probed for itself.
        let pl = s.placement.expect("placement");
        assert!(pl.probe.is_none(), "{pl:?}");
        assert!(
            pl.requested == "all" || pl.requested.parse::<usize>().is_ok(),
            "{pl:?}"
        );
    }
    for i in 0..10 {
        let fleet = format!("{prefix}-{i}");
        fleet_tests::harness::assert_nothing_left(&fleet);
        assert!(
            fleet_tests::harness::fleet_pids(&fleet).is_empty(),
            "{fleet}"
        );
    }
    // The fleets measured what the reference loop measures.
    let reference = dir.join("reference");
    ok(&sweep(&[&spec], &reference).quiet().run());
    assert_eq!(
        runs_without_wall_time(&out),
        runs_without_wall_time(&reference)
    );
}
