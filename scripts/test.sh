#!/usr/bin/env bash
# The README's second command: installs what the tests need when it is
# missing (scripts/setup-tests.sh), then runs the whole test suite on the
# build cache outside the clone.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-tests.sh
export PATH="$HOME/.cargo/bin:$PATH"
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/wasn/target}" cargo test "$@"
