#!/usr/bin/env bash
# What building and running wasn needs, and nothing else: a C++ compiler
# (oxigraph's RocksDB), libclang (bindgen, for RocksDB's bindings) and a Rust
# toolchain. The test suite's outside tools come from scripts/setup-tests.sh.
# Installs only what is missing, says what it does, and names the step that
# failed (exit code non-zero). Safe to run again.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

debs=()
command -v c++ >/dev/null 2>&1 || debs+=(g++)
has_libclang || debs+=(libclang-dev)
step "Debian packages for the build (C++ compiler, libclang)" apt_install "${debs[@]}"

if ! command -v cargo >/dev/null 2>&1 && [ ! -x "$HOME/.cargo/bin/cargo" ]; then
  command -v curl >/dev/null 2>&1 || step "curl, for rustup" apt_install curl
  step "a Rust toolchain (rustup, minimal profile)" \
    sh -c "curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal"
else
  say "a Rust toolchain: present ($(PATH="$HOME/.cargo/bin:$PATH" cargo --version))"
fi

# Fuzzing, optional and not run by CI: `bash scripts/setup.sh --fuzz`
# installs cargo-fuzz (crates.io) for `cargo +nightly fuzz run
# <session|load|query>` (README, "Fuzzing"); nightly comes from rustup.
if [ "${1:-}" = "--fuzz" ]; then
  export PATH="$HOME/.cargo/bin:$PATH"
  rustup toolchain list | grep -q '^nightly' \
    || step "the nightly toolchain" rustup toolchain install nightly --profile minimal
  command -v cargo-fuzz >/dev/null 2>&1 || step "cargo-fuzz" cargo install cargo-fuzz --locked
fi
