//! `sweep merge DIR...`: the shards' case directories joined, and the same
//! outputs computed as by one sweep.

use super::*;

/// `launch.sh sweep merge DIR... --out DIR`.
pub(super) fn merge(dirs: &[PathBuf], out: &Path) -> Result<i32, SpecError> {
    let mut infos = Vec::new();
    for d in dirs {
        let p = d.join(SWEEP_JSON);
        let text = std::fs::read_to_string(&p)
            .map_err(|e| SpecError(format!("{}: not a sweep's directory ({e})", d.display())))?;
        let info: SweepInfo = serde_json::from_str(&text).map_err(|e| io_err(&p, e))?;
        infos.push(info);
    }
    let first = &infos[0];
    for (d, i) in dirs.iter().zip(&infos).skip(1) {
        if i.id != first.id {
            return Err(SpecError(format!(
                "{} holds a slice of another sweep (`{}`, id {}) than {} (`{}`, id {}): only slices of one sweep merge",
                d.display(),
                i.name,
                i.id,
                dirs[0].display(),
                first.name,
                first.id
            )));
        }
    }
    let s = spec::load(&dirs[0].join(SPEC))?;
    if s.id != first.id {
        return Err(SpecError(format!(
            "{}: its spec.toml expands to sweep {}, not {} (was it edited?)",
            dirs[0].display(),
            s.id,
            first.id
        )));
    }
    prepare_out(out, &s, None)?;
    let cases_dir = out.join(CASES);
    let mut copied = 0;
    for c in &s.cases {
        let dst = cases_dir.join(&c.hash);
        if dst.is_dir() {
            continue;
        }
        if let Some(src) = dirs
            .iter()
            .map(|d| d.join(CASES).join(&c.hash))
            .find(|p| p.is_dir())
        {
            copy_dir(&src, &dst).map_err(|e| io_err(&src, e))?;
            copied += 1;
        }
    }
    let all: Vec<&Case> = s.cases.iter().collect();
    let missing = write_outputs(out, &s, &all)?;
    println!(
        "sweep merge {}: {} slices, {copied} runs copied, {} of {} runs present; results: {}",
        s.name,
        dirs.len(),
        s.cases.len() - missing,
        s.cases.len(),
        out.display()
    );
    if missing > 0 {
        eprintln!("warning: {missing} runs are missing (a shard not run or not finished?)");
    }
    Ok(0)
}

/// Copies a case directory (hard links where the file system allows).
fn copy_dir(src: &Path, dst: &Path) -> std::io::Result<()> {
    let tmp = dst.with_file_name(format!(
        ".tmp-{}",
        dst.file_name().unwrap_or_default().to_string_lossy()
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp)?;
    for e in std::fs::read_dir(src)? {
        let e = e?;
        let to = tmp.join(e.file_name());
        if std::fs::hard_link(e.path(), &to).is_err() {
            std::fs::copy(e.path(), &to)?;
        }
    }
    std::fs::rename(&tmp, dst)
}
