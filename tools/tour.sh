#!/usr/bin/env bash
# Runs the README's tour: every command line of the ```sh blocks between
# <!-- tour:begin --> and <!-- tour:end --> in README.md, in order, from
# the repository root, each as written (bash -c) with a timeout.
#
#   tools/tour.sh                  run them all
#   TOUR_DRY=1 tools/tour.sh       print the commands, run nothing
#   TOUR_TIMEOUT=600 tools/tour.sh seconds allowed per command (default 300)
#   TOUR_BUILD=0 tools/tour.sh     skip the release build done first
#
# The release build that ./launch.sh does when needed is done once before
# the first command, without a timeout, so that a fresh clone's build (a
# few minutes) is not charged to the first command.
#
# Inside the blocks, a line whose first non-blank character is `#` is a
# comment, a line ending in `\` continues on the next, and a command right
# after a `# tour:skip` line is listed but not run (a fleet started in the
# background with `&`, an interactive monitor). Each command prints
# `== <command>` before it and `ok (<seconds> s)` or `FAILED (exit N)`
# after; the tour exits 1 if any command failed, 2 if the README has no
# tour.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
readme="${TOUR_README:-$root/README.md}"
timeout_s="${TOUR_TIMEOUT:-300}"
dry="${TOUR_DRY:-0}"
build="${TOUR_BUILD:-1}"

if [ ! -f "$readme" ]; then
  echo "tour: $readme: no such file" >&2
  exit 2
fi
case "$timeout_s" in
  '' | *[!0-9]*) echo "tour: TOUR_TIMEOUT=$timeout_s: expected whole seconds" >&2; exit 2 ;;
esac

# One line per command: `run<TAB>command` or `skip<TAB>command`.
extract() {
  awk '
    function flush() {
      if (cmd != "") { print (skip ? "skip" : "run") "\t" cmd; skip = 0 }
      cmd = ""
    }
    /^<!-- tour:begin -->[[:space:]]*$/ { inside = 1; seen = 1; next }
    /^<!-- tour:end -->[[:space:]]*$/   { flush(); inside = 0; fence = 0; next }
    !inside { next }
    /^```sh[[:space:]]*$/ { if (!fence) { fence = 1; next } }
    /^```[[:space:]]*$/   { if (fence) { flush(); fence = 0; next } }
    !fence { next }
    {
      line = $0
      if (cmd == "") {
        if (line ~ /^[[:space:]]*$/) next
        if (line ~ /^[[:space:]]*#/) {
          if (line ~ /^[[:space:]]*#[[:space:]]*tour:skip[[:space:]]*$/) skip = 1
          next
        }
      }
      if (line ~ /\\$/) { cmd = cmd substr(line, 1, length(line) - 1); next }
      cmd = cmd line
      sub(/[[:space:]]+$/, "", cmd)
      flush()
    }
    END {
      flush()
      if (!seen) exit 3
    }
  ' "$readme"
}

# The command as shown: without a trailing `# comment` when nothing before
# it is quoted (the command itself runs as written).
shown() {
  local c="$1" head
  head="$(printf '%s\n' "$c" | sed -E 's/[[:space:]]+#[[:space:]].*$//')"
  case "$head" in
    *\'* | *\"* | *\`*) printf '%s\n' "$c" ;;
    *) printf '%s\n' "$head" ;;
  esac
}

now() {
  if [ -n "${EPOCHREALTIME:-}" ]; then
    printf '%s\n' "${EPOCHREALTIME/,/.}"
  else
    date +%s.%N
  fi
}

lines=()
if ! out="$(extract)"; then
  echo "tour: $readme has no <!-- tour:begin --> ... <!-- tour:end --> section" >&2
  exit 2
fi
if [ -n "$out" ]; then
  mapfile -t lines <<<"$out"
fi
if [ "${#lines[@]}" -eq 0 ]; then
  echo "tour: no commands in the tour of $readme" >&2
  exit 2
fi

cd "$root"
if [ "$dry" != 1 ] && [ "$build" != 0 ]; then
  echo "== (build) cargo build --release --workspace --bins"
  start="$(now)"
  if ! cargo build --release --workspace --bins --quiet; then
    echo "tour: the release build failed" >&2
    exit 1
  fi
  echo "ok ($(awk -v a="$start" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }') s)"
fi
ok=0
failed=0
skipped=0
failures=()
for entry in "${lines[@]}"; do
  kind="${entry%%$'\t'*}"
  cmd="${entry#*$'\t'}"
  echo "== $(shown "$cmd")"
  if [ "$kind" = skip ]; then
    echo "skipped (tour:skip)"
    skipped=$((skipped + 1))
    continue
  fi
  if [ "$dry" = 1 ]; then
    continue
  fi
  start="$(now)"
  if timeout --kill-after=10 "$timeout_s" bash -c "$cmd" </dev/null; then
    rc=0
  else
    rc=$?
  fi
  secs="$(awk -v a="$start" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }')"
  if [ "$rc" -eq 0 ]; then
    echo "ok ($secs s)"
    ok=$((ok + 1))
  else
    echo "FAILED (exit $rc)"
    if [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then
      echo "  (timed out after $timeout_s s)"
    fi
    failed=$((failed + 1))
    failures+=("$(shown "$cmd")")
  fi
done

total="${#lines[@]}"
if [ "$dry" = 1 ]; then
  echo "tour: $total commands ($skipped marked tour:skip); TOUR_DRY=1: none run"
  exit 0
fi
echo "tour: $total commands: $ok ok, $failed failed, $skipped skipped"
if [ "$failed" -gt 0 ]; then
  for f in "${failures[@]}"; do
    echo "  FAILED: $f"
  done
  exit 1
fi
