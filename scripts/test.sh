#!/usr/bin/env bash
# The README's second command: installs what the tests need when it is
# missing (scripts/setup-tests.sh), then runs the whole test suite on the
# build cache outside the clone.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-tests.sh
export PATH="$HOME/.cargo/bin:$PATH"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/wasn/target}"
cargo test "$@"
# The Python package (python/): built into the test tools' venv on the
# same build cache, then its pytest suite (which drives the binary the
# Rust tests built).
venv="$HOME/.cache/wasn/venv"
PATH="$venv/bin:$PATH" VIRTUAL_ENV="$venv" "$venv/bin/maturin" develop --quiet --manifest-path python/Cargo.toml
"$venv/bin/python3" -m pytest --quiet -p no:cacheprovider python/tests
