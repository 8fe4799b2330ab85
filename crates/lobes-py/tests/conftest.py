"""Shared fixtures: the CLI binary the tests compare against, the repository and the shared data."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
MEASURED = REPO.parent / "shared" / "data" / "measured"


@pytest.fixture(scope="session")
def lobes_bin():
    """The `lobes` binary (LOBES_BIN, or target/debug/lobes as scripts/test.sh builds it)."""
    path = pathlib.Path(os.environ.get("LOBES_BIN", REPO / "target" / "debug" / "lobes"))
    if not path.is_file():
        pytest.fail(f"{path} is missing: build the CLI first (cargo build -p lobes-cli) or set LOBES_BIN")
    return path


@pytest.fixture(scope="session")
def cli(lobes_bin):
    """Runs `lobes ARGS...` and returns its stdout; a failure fails the test."""

    def run(*args):
        out = subprocess.run([str(lobes_bin), *map(str, args)], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return out.stdout

    return run


@pytest.fixture(scope="session")
def measured_files():
    """The shared RGL measurements (never copied into the repository)."""
    files = sorted(MEASURED.glob("*.bsdf"))
    if not files:
        pytest.fail(f"no .bsdf files in {MEASURED}")
    return files
