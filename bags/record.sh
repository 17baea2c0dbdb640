#!/usr/bin/env bash
# Record one bag per paper scenario with the ROS 2 graph (make bags). Each run goes to
# runs/bags/<scenario>/; its bag and result.json are copied to bags/paper_<scenario>/.
# Usage: bags/record.sh [RATE] [SCENARIO ...]     (default rate x1.5, every paper scenario)
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
rate="${1:-1.5}"; shift || true
scenarios=("$@")
[ ${#scenarios[@]} -gt 0 ] || scenarios=(6.1ccw 6.1cw 6.2a 6.2b 6.3a 6.3b 6.4)
for s in "${scenarios[@]}"; do
  name="paper_${s//./_}"
  run="runs/bags/$s"
  rm -rf "$run"
  los_graph "$s" --rate "$rate" --free-running --quiet --run-dir "$run" || { echo "record.sh: $s did not capture" >&2; exit 1; }
  rm -rf "bags/$name"
  mkdir -p "bags/$name"
  cp "$run"/bag/* "bags/$name/"
  cp "$run/result.json" "bags/$name/result.json"
done
