//! `fleet-ros2`: the fleet on ROS 2 (docs/ros2.md). It reads the fleet's
//! truth and status services with quiet subscribers (no publisher ever
//! waits for it or wakes it, as the Foxglove bridge) and publishes every
//! tick it reads as the standard messages of a rosbag2 export, over DDS
//! (RustDDS through `ros2-client`), on a ROS 2 domain. The launcher runs
//! it for `--ros2 [DOMAIN]`.

mod publish;

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "fleet-ros2",
    version,
    about = "Publish a running fleet on ROS 2 (DDS)"
)]
struct Cli {
    #[arg(long)]
    fleet: String,
    /// The run directory (its scenario).
    #[arg(long)]
    run_dir: PathBuf,
    /// The ROS 2 domain id (0-232); default ROS_DOMAIN_ID, else 0.
    #[arg(long)]
    domain: Option<String>,
    /// Exit when this process is gone.
    #[arg(long)]
    parent: Option<u32>,
}

/// The domain: `flag`, else `ROS_DOMAIN_ID`, else 0; 0 to 232 (the
/// domains whose RTPS ports fit in 16 bits).
fn domain_of(flag: Option<&str>, env: Option<&str>) -> Result<u16, String> {
    let (what, s) = match (flag, env) {
        (Some(f), _) => ("--ros2", f),
        (None, Some(e)) if !e.trim().is_empty() => ("ROS_DOMAIN_ID", e),
        _ => return Ok(0),
    };
    match s.trim().parse::<u16>() {
        Ok(d) if d <= 232 => Ok(d),
        _ => Err(format!("{what} {s}: expected a ROS 2 domain id, 0 to 232")),
    }
}

fn main() {
    // ros2-client warns when ROS_DISTRO is unset, which it is without a
    // ROS installation: that is the point, not a fault.
    fleet_bus::process::init_logging_with("warn,ros2_client::distributions=error");
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            // clap's message up to its usage, in one line.
            let text = e.render().to_string();
            let words: Vec<&str> = text
                .lines()
                .map(str::trim)
                .take_while(|l| !l.starts_with("Usage:"))
                .filter(|l| !l.is_empty())
                .collect();
            eprintln!("{}", words.join(" "));
            std::process::exit(2);
        }
    };
    let env = std::env::var("ROS_DOMAIN_ID").ok();
    let domain = match domain_of(cli.domain.as_deref(), env.as_deref()) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let o = publish::Options {
        fleet: cli.fleet,
        run_dir: cli.run_dir,
        domain,
        parent: cli.parent,
    };
    let ready = || {
        use std::io::Write;
        println!("{} {domain}", publish::READY);
        let _ = std::io::stdout().flush();
    };
    let code = match publish::run(&o, ready) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    };
    std::process::exit(code);
}

#[cfg(test)]
mod tests {
    use super::domain_of;

    #[test]
    fn the_domain_comes_from_the_flag_then_the_environment() {
        assert_eq!(domain_of(Some("7"), Some("9")), Ok(7));
        assert_eq!(domain_of(None, Some("9")), Ok(9));
        assert_eq!(domain_of(None, None), Ok(0));
        assert_eq!(domain_of(None, Some("")), Ok(0));
        for bad in ["233", "-1", "x", ""] {
            let e = domain_of(Some(bad), None).unwrap_err();
            assert!(e.contains("0 to 232"), "{e}");
        }
        assert!(domain_of(None, Some("x"))
            .unwrap_err()
            .contains("ROS_DOMAIN_ID"));
    }
}
