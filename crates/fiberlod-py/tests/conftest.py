"""Shared fixtures: the ``fiberlod`` command line the package is checked against.

The binary is ``$FIBERLOD_BIN`` if set, else the newer of the repository's
``target/release/fiberlod`` (the demo builds it) and ``target/debug/fiberlod``
(``cargo test --workspace`` builds it; the results do not depend on the
optimisation level, and the tests pass with either). If neither exists, it is
built once with
``cargo build --release -p fiberlod-cli`` (about 10 minutes on two cores); if
that cannot be done, every test that needs it fails with a message saying so.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
"""The repository's root (tests/ → fiberlod-py/ → crates/ → root)."""


def _binary() -> Path:
    env = os.environ.get("FIBERLOD_BIN")
    if env:
        path = Path(env)
        if not path.is_file():
            pytest.fail(f"FIBERLOD_BIN={env} is not a file", pytrace=False)
        return path
    built = [p for p in (REPO / "target" / "release" / "fiberlod", REPO / "target" / "debug" / "fiberlod") if p.is_file()]
    if built:
        return max(built, key=lambda p: p.stat().st_mtime)
    path = REPO / "target" / "release" / "fiberlod"
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.fail(
            f"{path} is missing and cargo is not on PATH: build it with "
            "`cargo build --release -p fiberlod-cli` or set FIBERLOD_BIN",
            pytrace=False,
        )
    print(f"\n{path} is missing: building it (cargo build --release -p fiberlod-cli) ...", flush=True)
    done = subprocess.run([cargo, "build", "--release", "-p", "fiberlod-cli"], cwd=REPO)
    if done.returncode != 0 or not path.is_file():
        pytest.fail(
            f"`cargo build --release -p fiberlod-cli` failed (exit {done.returncode}); "
            "set FIBERLOD_BIN to a built fiberlod binary",
            pytrace=False,
        )
    return path


class Cli:
    """Runs the ``fiberlod`` binary in a folder."""

    def __init__(self, binary: Path) -> None:
        self.binary = binary

    def run(self, *args: object, cwd: Path) -> subprocess.CompletedProcess[str]:
        """Runs ``fiberlod ARGS`` and returns it; fails the test if it exits non-zero."""
        done = subprocess.run(
            [str(self.binary), *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=600
        )
        if done.returncode != 0:
            pytest.fail(f"fiberlod {' '.join(map(str, args))} failed: {done.stderr.strip()}", pytrace=False)
        return done

    def error(self, *args: object, cwd: Path) -> str:
        """Runs ``fiberlod ARGS``, which must fail, and returns its one-line message without ``error: ``."""
        done = subprocess.run(
            [str(self.binary), *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=600
        )
        assert done.returncode != 0, f"fiberlod {' '.join(map(str, args))} succeeded; expected an error"
        lines = [l for l in done.stderr.splitlines() if l.startswith("error: ")]
        assert len(lines) == 1, f"expected one error line, got: {done.stderr!r}"
        return lines[0][len("error: ") :]


@pytest.fixture(scope="session")
def cli() -> Cli:
    """The ``fiberlod`` command line."""
    return Cli(_binary())


def rust_e(x: float, digits: int) -> str:
    """``x`` as Rust's ``{:.Ne}`` writes it (``6.4519e-7``, not Python's ``6.4519e-07``)."""
    mantissa, exp = f"{x:.{digits}e}".split("e")
    return f"{mantissa}e{int(exp)}"


def clap_tail(message: str) -> str:
    """A clap ``invalid value 'X' for '--flag <FLAG>': MSG`` message's MSG (others unchanged)."""
    m = re.match(r"invalid value '.*?' for '.*?': (.*)$", message)
    return m.group(1) if m else message
