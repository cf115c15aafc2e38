#!/usr/bin/env bash
# Peak resident memory (VmHWM) of every agent and of world-sim during one urban mission.
# Usage: cargo build --release --bins && scripts/peak-rss.sh [CONFIG] [UAVS]
set -u
cd "$(dirname "$0")/.."
config=${1:-configs/urban.toml}
uavs=${2:-5}
out=$(mktemp -d)
target/release/launcher --uavs "$uavs" "$config" --out "$out" > "$out/summary.txt" 2>/dev/null &
launcher=$!
declare -A peak names
while kill -0 "$launcher" 2>/dev/null; do
  for p in $(pgrep -f "target/release/(agent|world-sim)"); do
    h=$(awk '/VmHWM/ {print $2}' "/proc/$p/status" 2>/dev/null)
    name=$(tr '\0' ' ' < "/proc/$p/cmdline" 2>/dev/null | awk '{print $1 " " $2 " " $3}')
    if [ -n "$h" ] && [ "$h" -gt "${peak[$p]:-0}" ]; then peak[$p]=$h; names[$p]=$name; fi
  done
  sleep 0.02
done
for p in "${!peak[@]}"; do echo "${names[$p]}: peak RSS ${peak[$p]} kB"; done
head -1 "$out/summary.txt"
