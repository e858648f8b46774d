//! `bench --hosts SPEC`: realtime latency on one host against the fleet
//! split across hosts, for each link tunnel.

use super::*;

/// `bench --hosts SPEC`: sensor-to-command latency of a realtime N = 5
/// fleet on one host, then split across hosts as SPEC over each link
/// tunnel asked for, one after the other in this run; with the tunnels'
/// CPU use.
pub fn run_hosts(quick: bool, check: bool, spec: &str, net: Network, links: &[Link]) -> i32 {
    let dir = std::env::temp_dir().join(format!("isocline-fleet-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("bench: {e}");
        return 2;
    }
    let secs = if quick { 15.0 } else { 60.0 };
    let sc = scenario(5, secs);
    let res = (|| -> Result<(), BenchError> {
        eprintln!("bench: realtime N = 5, {secs} s per run: one host, then --hosts {spec}");
        let one = run_one(&dir, "rt-one-host", &sc, Mode::Realtime, |_| {})?;
        let emit = |s: &Summary, hosts: &str, link: &str| {
            let lat = latency(s);
            let net = s.hosts.as_ref().map(|h| h.net.clone());
            for (v, m) in [
                (lat.map(|l| l.p50_us), "p50"),
                (lat.map(|l| l.p99_us), "p99"),
                (lat.map(|l| l.max_us), "max"),
            ] {
                println!(
                    "{}",
                    json!({"measure": format!("realtime_latency_{m}_us"), "vehicles": 5,
                           "hosts": hosts, "link": link, "net": net,
                           "value": v.unwrap_or(f64::NAN), "unit": "us"})
                );
            }
        };
        emit(&one, "one", "none");
        for l in links {
            let s = run_one(
                &dir,
                &format!("rt-hosts-{}", l.as_str()),
                &sc,
                Mode::Realtime,
                |a| {
                    a.hosts = Some(spec.to_string());
                    a.net = net;
                    a.link = *l;
                },
            )?;
            emit(&s, spec, l.as_str());
            // The target is our own tunnel's (upstream's misses it by
            // design: docs/hosts.md).
            if *l == Link::Isofl {
                if let Some(p99) = latency(&s).map(|x| x.p99_us) {
                    crate::targets::keep("cross_host_latency_p99_us", Some(5), None, p99);
                }
            }
            println!(
                "{}",
                json!({"measure": "link_cpu_percent_of_one_core", "hosts": spec, "link": l.as_str(),
                       "value": s.hosts.as_ref().map(|h| h.link_cpu_percent_of_one_core), "unit": "percent (all tunnels)"})
            );
            let p99 = |v: &Summary| latency(v).map(|l| l.p99_us);
            if let (Some(a), Some(b)) = (p99(&s), p99(&one)) {
                println!(
                    "{}",
                    json!({"measure": "latency_p99_hosts_over_one_host", "hosts": spec, "link": l.as_str(),
                           "value": a / b, "unit": "ratio"})
                );
            }
            println!(
                "{}",
                json!({"measure": "tracking_rms_rel", "hosts": spec, "link": l.as_str(),
                       "value": s.tracking.rms_distance_rel, "one_host": one.tracking.rms_distance_rel, "unit": "r_P"})
            );
        }
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&dir);
    match res {
        Ok(()) if check => crate::targets::check(crate::targets::Run::Hosts),
        Ok(()) => 0,
        Err(e) => {
            eprintln!("bench: {e}");
            1
        }
    }
}
