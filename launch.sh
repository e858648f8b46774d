#!/usr/bin/env bash
# Runs an isocline-tracking fleet: one world, one coordinator and one process
# per vehicle, talking over iceoryx2 shared memory on one host.
#
#   ./launch.sh                      the paper's figure 5a run, five vehicles
#   ./launch.sh --help               every option
#   ./launch.sh --kill 2@30          SIGKILL vehicle 2 at t = 30 s
#   ./launch.sh bench [--quick]      throughput and latency, JSON lines
#   ./launch.sh --mode realtime --hosts split
#                                    world + coordinator on one host, each
#                                    vehicle on its own (network namespaces,
#                                    bridged by the iceoryx2 link over Zenoh;
#                                    the link tunnel is built into .tools/ on
#                                    first use)
#
# Builds the workspace in release mode first when needed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if ! command -v cargo >/dev/null 2>&1; then
  echo "error: cargo is not on PATH; install the Rust toolchain (https://rustup.rs)" >&2
  exit 2
fi
if [ ! -x "$here/target/release/fleet" ]; then
  echo "building the fleet (release; the first build takes a few minutes)..." >&2
fi
(cd "$here" && cargo build --release --workspace --bins --quiet)
export ISOFL_ROOT="$here"
exec "$here/target/release/fleet" "$@"
