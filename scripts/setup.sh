#!/usr/bin/env bash
# Installs what building and testing wasn needs on Debian/Ubuntu when it is
# missing: a C++ compiler and libclang (bindgen, for oxigraph's RocksDB), a
# Rust toolchain, and the independent RDF readers the interoperability tests
# compare with (Apache Jena, the OWL API with a JDK, Python's rdflib and
# pyshacl). Safe to run again.
set -euo pipefail
sudo_cmd=""
[ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
need=()
command -v c++ >/dev/null 2>&1 || need+=(g++)
command -v clang >/dev/null 2>&1 || need+=(clang)
if ! ls /usr/lib/llvm-*/lib/libclang.so* >/dev/null 2>&1 && ! ls /usr/lib/x86_64-linux-gnu/libclang*.so* >/dev/null 2>&1; then
  need+=(libclang-dev)
fi
command -v javac >/dev/null 2>&1 || need+=(default-jdk-headless)
dpkg -s libowlapi-java >/dev/null 2>&1 || need+=(libowlapi-java)
dpkg -s libapache-jena-java >/dev/null 2>&1 || need+=(libapache-jena-java)
command -v python3 >/dev/null 2>&1 || need+=(python3 python3-pip)
if [ ${#need[@]} -gt 0 ]; then
  echo "setup: installing ${need[*]}" >&2
  $sudo_cmd apt-get update -qq
  $sudo_cmd apt-get install -y -qq "${need[@]}" >/dev/null
fi
if ! python3 -c "import rdflib, pyshacl" 2>/dev/null; then
  echo "setup: installing rdflib and pyshacl" >&2
  python3 -m pip install --quiet rdflib pyshacl 2>/dev/null \
    || python3 -m pip install --quiet --break-system-packages rdflib pyshacl
fi
# `wasn serve`'s tests drive the server with SPARQLWrapper and curl.
command -v curl >/dev/null 2>&1 || { $sudo_cmd apt-get update -qq && $sudo_cmd apt-get install -y -qq curl >/dev/null; }
if ! python3 -c "import SPARQLWrapper" 2>/dev/null; then
  echo "setup: installing SPARQLWrapper" >&2
  python3 -m pip install --quiet sparqlwrapper 2>/dev/null \
    || python3 -m pip install --quiet --break-system-packages sparqlwrapper
fi
if ! command -v cargo >/dev/null 2>&1 && [ ! -x "$HOME/.cargo/bin/cargo" ]; then
  echo "setup: installing Rust with rustup" >&2
  curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal
fi
# --- `wasn explain` (#16): tests/explain.rs opens the episode page in
# headless Chromium (Debian's package) ---
if ! command -v chromium >/dev/null 2>&1 && ! command -v chromium-browser >/dev/null 2>&1; then
  echo "setup: installing chromium" >&2
  $sudo_cmd apt-get update -qq
  $sudo_cmd apt-get install -y -qq chromium >/dev/null
fi
# --- fleet (#14): the reference SPARQL server for tests/remote.rs and
# `wasn bench fleet`: `oxigraph serve` from the oxigraph-cli crate. Its first
# build compiles RocksDB again (69 min measured at nice 10 on the 2 shared,
# loaded cores; 20-30 min expected alone), so it is built into a target dir
# cached outside the clone and skipped when the installed binary already
# has this version ---
OXIGRAPH_CLI_VERSION=0.5.13
if ! "$HOME/.cargo/bin/oxigraph" --version 2>/dev/null | grep -q " $OXIGRAPH_CLI_VERSION\$"; then
  echo "setup: installing oxigraph-cli $OXIGRAPH_CLI_VERSION (first build: 20-30 min)" >&2
  PATH="$HOME/.cargo/bin:$PATH" CARGO_TARGET_DIR="$HOME/.cache/wasn/target-oxigraph-cli" \
    cargo install oxigraph-cli --locked --version "$OXIGRAPH_CLI_VERSION"
fi
# --- Activation peer (#15): `wasn bench activation --peer-scipy` and
# benches/activation_table.rs run benches/scipy_csr.py on the same edge lists ---
if ! python3 -c "import numpy, scipy.sparse" 2>/dev/null; then
  echo "setup: installing scipy and numpy" >&2
  python3 -m pip install --quiet scipy numpy 2>/dev/null \
    || python3 -m pip install --quiet --break-system-packages scipy numpy
fi
# --- Fuzzing (#12), optional and not run by CI: `bash scripts/setup.sh
# --fuzz` installs cargo-fuzz (crates.io) for `cargo +nightly fuzz run
# <session|load|query>` (README, "Fuzzing"); nightly comes from rustup ---
if [ "${1:-}" = "--fuzz" ]; then
  export PATH="$HOME/.cargo/bin:$PATH"
  rustup toolchain list | grep -q '^nightly' || rustup toolchain install nightly --profile minimal
  command -v cargo-fuzz >/dev/null 2>&1 || cargo install cargo-fuzz --locked
fi
