#!/usr/bin/env bash
# The README's first command: set up, build, load the paper's environment
# into a fresh embedded store, show the weighted neighbours of Milk_1, and
# replay the paper's scenario (Section V) with explanations.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
bash scripts/setup.sh
export PATH="$HOME/.cargo/bin:$PATH"
# The build cache lives outside the clone so CI and later runs reuse it.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/wasn/target}"
cargo build --quiet
wasn="$CARGO_TARGET_DIR/debug/wasn"
store="$(mktemp -d)/store"
trap 'rm -rf "$(dirname "$store")"' EXIT

echo "== load examples/milk/kb.ttl into a fresh store ($store)"
"$wasn" --store "$store" load examples/milk/kb.ttl
echo
echo "== the weighted neighbours of Milk_1 (queries/neighbours.rq style, by hand)"
"$wasn" --store "$store" query @examples/milk/neighbours.rq
echo
echo "== the paper's scenario, as the paper's method runs it: examples/milk/scenario.jsonl"
"$wasn" --store "$store" replay --policy paper examples/milk/scenario.jsonl
echo
echo "== the same under the engine's default policy (robot): straight to where the milk is recorded, then the paper's recommendations"
"$wasn" --memory replay --load examples/milk/kb.ttl examples/milk/scenario.jsonl
