//! `survey`: one run of a survey mission (docs/survey.md). The options are a
//! run's plus the `[survey]` section's most used keys; each becomes a
//! `--set survey.KEY=VALUE` pair after the user's own, so the scenario is
//! checked once, as a file would be.

use fleet_common::rundir::RunDir;
use fleet_launcher::options::RunArgs;
use std::path::{Path, PathBuf};

/// The scenario a bare `survey` runs, relative to the workspace.
const DEFAULT_SCENARIO: &str = "scenarios/survey-auv-hills.toml";

/// `./launch.sh survey [run options] [--pattern ...] [--match-path RUN_DIR]`.
#[derive(clap::Args, Debug)]
pub(crate) struct SurveyArgs {
    #[command(flatten)]
    pub(crate) run: RunArgs,
    /// The survey's pattern: follow each level's isocline, or parallel
    /// transects over the region (default: the scenario's, else isoclines).
    #[arg(long, value_enum)]
    pub(crate) pattern: Option<PatternArg>,
    /// A lawnmower whose lane spacing spends the same path (km, summed over
    /// the vehicles) as the survey in RUN_DIR (its summary.json).
    #[arg(long, value_name = "RUN_DIR")]
    pub(crate) match_path: Option<PathBuf>,
    /// The levels: a list `A,B,C` or a range `FROM:TO:STEP` (field units).
    #[arg(long, value_name = "A,B,C|FROM:TO:STEP", allow_hyphen_values = true)]
    pub(crate) levels: Option<String>,
    /// The levels as every multiple of R inside the field's range.
    #[arg(long, value_name = "R", conflicts_with = "levels")]
    pub(crate) resolution: Option<f64>,
    /// Stop once the vehicles have travelled this far in all, km.
    #[arg(long, value_name = "KM")]
    pub(crate) budget_km: Option<f64>,
    /// Lawnmower: the distance between lanes (field units).
    #[arg(long, value_name = "D", conflicts_with = "match_path")]
    pub(crate) lane_spacing: Option<f64>,
}

/// `--pattern`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PatternArg {
    Isoclines,
    Lawnmower,
}

/// Runs the survey; the exit status of the run.
pub(crate) fn run(a: &SurveyArgs) -> i32 {
    match run_args(a, &fleet_launcher::hosts::project_root()) {
        Ok(run) => super::run::run_survey(&run),
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

/// The run's arguments: the user's, the default scenario when none is
/// given, and the survey options as `--set` pairs.
fn run_args(a: &SurveyArgs, root: &Path) -> Result<RunArgs, String> {
    let mut run = a.run.clone();
    if run.scenario.is_none() && run.terrain.is_none() {
        let file = root.join(DEFAULT_SCENARIO);
        if !file.is_file() {
            return Err(format!(
                "no --scenario and the default {} is missing: give a scenario file with a \
                 [survey] section, or --terrain FILE --levels A,B,C",
                file.display()
            ));
        }
        run.scenario = Some(file.to_string_lossy().into_owned());
    }
    let set = &mut run.set;
    if let Some(levels) = &a.levels {
        set.push(format!("survey.levels={}", levels_value(levels)?));
    }
    if let Some(r) = a.resolution {
        set.push(format!("survey.levels={{ resolution = {r} }}"));
    }
    if let Some(km) = a.budget_km {
        set.push(format!("survey.budget_km={km}"));
    }
    if let Some(d) = a.lane_spacing {
        set.push(format!("survey.lane_spacing={d}"));
    }
    let pattern = match (a.pattern, &a.match_path) {
        (Some(PatternArg::Isoclines), Some(_)) => {
            return Err("--match-path sets a lawnmower's lane spacing: use it with \
                        --pattern lawnmower (or without --pattern)"
                .into())
        }
        (_, Some(dir)) => {
            set.push(format!("survey.match_path_km={}", matched_path_km(dir)?));
            Some(PatternArg::Lawnmower)
        }
        (p, None) => p,
    };
    match pattern {
        Some(PatternArg::Isoclines) => set.push("survey.pattern=\"isoclines\"".into()),
        Some(PatternArg::Lawnmower) => set.push("survey.pattern=\"lawnmower\"".into()),
        None => {}
    }
    Ok(run)
}

/// `--levels` as a TOML value: `[A, B, C]` or `{ from, to, step }`.
fn levels_value(s: &str) -> Result<String, String> {
    let number = |x: &str| {
        x.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("--levels {s}: {:?} is not a number", x.trim()))
    };
    let parts: Vec<&str> = s.split(':').collect();
    match parts.as_slice() {
        [one] => {
            let v: Vec<f64> = one.split(',').map(number).collect::<Result<_, _>>()?;
            let list: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
            Ok(format!("[{}]", list.join(", ")))
        }
        [from, to, step] => Ok(format!(
            "{{ from = {:?}, to = {:?}, step = {:?} }}",
            number(from)?,
            number(to)?,
            number(step)?
        )),
        _ => Err(format!(
            "--levels {s}: expected a list A,B,C or a range FROM:TO:STEP"
        )),
    }
}

/// The path of the survey in `dir`, km.
fn matched_path_km(dir: &Path) -> Result<f64, String> {
    let s = RunDir::new(dir)
        .read_summary()
        .map_err(|e| format!("--match-path {}: {e}", dir.display()))?;
    match s.survey {
        Some(v) if v.path_km.is_finite() && v.path_km > 0.0 => Ok(v.path_km),
        Some(v) => Err(format!(
            "--match-path {}: its survey travelled {} km",
            dir.display(),
            v.path_km
        )),
        None => Err(format!(
            "--match-path {}: not a survey's run directory (summary.json has no survey)",
            dir.display()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::levels_value;

    #[test]
    fn levels_in_both_forms_and_bad_ones_named() {
        assert_eq!(levels_value("-100,-200").unwrap(), "[-100.0, -200.0]");
        assert_eq!(
            levels_value("500:700:50").unwrap(),
            "{ from = 500.0, to = 700.0, step = 50.0 }"
        );
        let e = levels_value("500,x").unwrap_err();
        assert!(e.contains("\"x\" is not a number"), "{e}");
        assert!(levels_value("1:2").unwrap_err().contains("FROM:TO:STEP"));
        assert!(levels_value("1,inf").is_err());
    }
}
