//! One file per subcommand: each reads its arguments, calls its library
//! and turns the outcome into the exit status (docs/architecture.md, "How
//! a run ends").

pub(crate) mod bench;
pub(crate) mod campaign;
pub(crate) mod run;
pub(crate) mod survey;
pub(crate) mod watch;

/// Parses the command line; `--help` and `--version` print and exit 0, a
/// bad option prints one line naming it and exits 2.
pub(crate) fn parse<T: clap::Parser>() -> T {
    T::try_parse().unwrap_or_else(|e| {
        use clap::error::ErrorKind;
        if matches!(
            e.kind(),
            ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
        ) {
            e.exit();
        }
        eprintln!("{}", one_line(&e));
        std::process::exit(2);
    })
}

/// A clap error in one line: `error: --mode warp: expected lockstep,
/// realtime or reference` for a value outside a fixed set, otherwise clap's
/// own first line with its tip.
pub(crate) fn one_line(e: &clap::Error) -> String {
    use clap::error::{ContextKind, ContextValue};
    use std::error::Error as _;
    let get = |k| e.get(k);
    if let (Some(ContextValue::String(arg)), Some(ContextValue::String(value))) =
        (get(ContextKind::InvalidArg), get(ContextKind::InvalidValue))
    {
        let flag = arg.split_whitespace().next().unwrap_or(arg);
        let expected = match get(ContextKind::ValidValue) {
            Some(ContextValue::Strings(v)) if !v.is_empty() => match v.split_last() {
                Some((last, [])) => format!("expected {last}"),
                Some((last, rest)) => format!("expected {} or {last}", rest.join(", ")),
                None => String::new(),
            },
            _ => String::new(),
        };
        let why = e
            .source()
            .map(|s| s.to_string())
            .filter(|s| !s.is_empty())
            .unwrap_or(expected);
        return match why.is_empty() {
            true => format!("error: {flag} {value}: not a valid value"),
            false => format!("error: {flag} {value}: {why}"),
        };
    }
    let text = e.render().to_string();
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let first = lines
        .next()
        .unwrap_or("error: bad command line")
        .to_string();
    match lines.find(|l| l.starts_with("tip:")) {
        Some(tip) => format!("{first} ({tip})"),
        None => first,
    }
}
