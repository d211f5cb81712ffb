#!/usr/bin/env bash
# What the test suite needs beyond the build (scripts/setup.sh, run first):
# the independent readers the interoperability tests compare with (Apache
# Jena and the OWL API with a JDK, from Debian), Chromium for the episode
# page, curl, Virtuoso (a second SPARQL server), and in a virtual environment in the cache (the user's own
# Python is left alone) rdflib, pyshacl, SPARQLWrapper, scipy and the
# Oxigraph server (PyPI's `oxigraph` wheel ships the `oxigraph` binary; no
# second RocksDB build). Installs only what is missing, says what it does,
# and names the step that failed (exit code non-zero). Safe to run again.
set -euo pipefail
here="$(dirname "$0")"
bash "$here/setup.sh"
source "$here/lib.sh"

debs=()
command -v javac >/dev/null 2>&1 || debs+=(default-jdk-headless)
dpkg -s libowlapi-java >/dev/null 2>&1 || debs+=(libowlapi-java)
dpkg -s libapache-jena-java >/dev/null 2>&1 || debs+=(libapache-jena-java)
command -v curl >/dev/null 2>&1 || debs+=(curl)
command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || debs+=(chromium)
command -v python3 >/dev/null 2>&1 || debs+=(python3)
python3 -c "import venv, ensurepip" >/dev/null 2>&1 || debs+=(python3-venv)
# Virtuoso 7.2, the second SPARQL server the fleet is tested on
# (tests/remote_reification.rs starts its own on loopback ports).
{ command -v virtuoso-t && command -v isql-vt; } >/dev/null 2>&1 || debs+=(virtuoso-opensource)
step "Debian packages for the tests (JDK, OWL API, Jena, curl, Chromium, Python, Virtuoso)" apt_install "${debs[@]}"

# The tools' virtual environment: the tests and `wasn bench` look here
# first (src/workload/tools.rs), before the PATH.
venv="$HOME/.cache/wasn/venv"
OXIGRAPH_VERSION=0.5.13
if [ ! -x "$venv/bin/python3" ]; then
  step "a Python virtual environment for the test tools ($venv)" python3 -m venv "$venv"
else
  say "the test tools' virtual environment: present ($venv)"
fi
pkgs=()
"$venv/bin/python3" -c "import rdflib, pyshacl" 2>/dev/null || pkgs+=(rdflib pyshacl)
"$venv/bin/python3" -c "import SPARQLWrapper" 2>/dev/null || pkgs+=(sparqlwrapper)
"$venv/bin/python3" -c "import numpy, scipy.sparse" 2>/dev/null || pkgs+=(numpy scipy)
# The Python package's build (maturin, patchelf) and its tests (pytest).
"$venv/bin/python3" -c "import pytest" 2>/dev/null || pkgs+=(pytest)
"$venv/bin/python3" -c "import gymnasium" 2>/dev/null || pkgs+=(gymnasium)
# The POUCT peer (benches/pomdp_search.py), which a test runs on wasn.sim.
"$venv/bin/python3" -c "import pomdp_py" 2>/dev/null || pkgs+=("pomdp-py==1.3.5.1")
[ -x "$venv/bin/maturin" ] || pkgs+=("maturin>=1.5,<2")
[ -x "$venv/bin/patchelf" ] || pkgs+=(patchelf)
"$venv/bin/oxigraph" --version 2>/dev/null | grep -q " $OXIGRAPH_VERSION\$" || pkgs+=("oxigraph==$OXIGRAPH_VERSION")
if [ ${#pkgs[@]} -gt 0 ]; then
  step "Python packages: ${pkgs[*]}" "$venv/bin/python3" -m pip install --quiet --disable-pip-version-check "${pkgs[@]}"
else
  say "Python packages (rdflib, pyshacl, SPARQLWrapper, scipy, pytest, gymnasium, pomdp-py, maturin, oxigraph $OXIGRAPH_VERSION): present"
fi
step "the Oxigraph server answers --version" sh -c "'$venv/bin/oxigraph' --version >/dev/null"
