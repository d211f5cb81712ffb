"""Shared fixtures: the repository's files and the `wasn` binary the Rust
tests built (the README's test command builds it before pytest runs)."""

import importlib
import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
EX = "http://example.org/home#"


@pytest.fixture
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture
def milk_kb() -> pathlib.Path:
    return ROOT / "examples" / "milk" / "kb.ttl"


@pytest.fixture(scope="session")
def wasn_bin() -> str:
    """The command-line binary: $WASN_BIN, else the build cache's."""
    candidates = [os.environ.get("WASN_BIN")]
    target = os.environ.get("CARGO_TARGET_DIR", os.path.expanduser("~/.cache/wasn/target"))
    candidates.append(os.path.join(target, "debug", "wasn"))
    candidates.append(shutil.which("wasn"))
    for c in candidates:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    pytest.fail("no wasn binary: run `bash scripts/test.sh`, which builds it, or set WASN_BIN")


def need(module: str):
    """`module`, or a failure that names the set-up step that installs it
    (a test whose tool is missing fails; none skips)."""
    try:
        return importlib.import_module(module)
    except ImportError:
        pytest.fail(f"{module} is missing: run `bash scripts/setup-tests.sh`", pytrace=False)
