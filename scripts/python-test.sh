#!/usr/bin/env bash
# Builds the Python package `fiberlod` (crates/fiberlod-py) in a virtual
# environment and runs its tests against the `fiberlod` command line.
#
#   bash scripts/python-test.sh [VENV]      # VENV defaults to target/py-venv
#
# Needs python3 (≥ 3.9, with its venv module) and a Rust toolchain. It
# creates VENV if missing, installs maturin, numpy and pytest into it, builds
# and installs ./crates/fiberlod-py (release, in crates/fiberlod-py/target),
# then runs pytest on crates/fiberlod-py/tests. The tests use
# $FIBERLOD_BIN, else the newer of target/release/fiberlod and
# target/debug/fiberlod, and build the release one when neither exists.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
venv="${1:-target/py-venv}"
python="${PYTHON:-python3}"
start=$SECONDS

command -v "$python" >/dev/null || { echo "python-test: $python not found (set PYTHON to a Python ≥ 3.9)" >&2; exit 1; }
"$python" -c 'import sys; sys.exit(sys.version_info < (3, 9))' \
  || { echo "python-test: $("$python" --version 2>&1) is older than 3.9" >&2; exit 1; }
command -v cargo >/dev/null || { echo "python-test: cargo not found: the package is built from Rust source (rustup.rs)" >&2; exit 1; }

if [ ! -x "$venv/bin/python" ]; then
  echo "python-test: creating the virtual environment $venv"
  mkdir -p "$(dirname "$venv")"
  "$python" -m venv "$venv" || {
    echo "python-test: '$python -m venv' failed; on Debian/Ubuntu: apt-get install python3-venv" >&2
    exit 1
  }
fi
# maturin's build hook runs `maturin` from PATH: the environment's own.
venv="$(cd "$venv" && pwd)"
export PATH="$venv/bin:$PATH"
py="$venv/bin/python"

echo "python-test: installing maturin, numpy, pytest"
"$py" -m pip install --quiet --disable-pip-version-check "maturin>=1.16,<2" "numpy>=1.21" "pytest>=7"
echo "python-test: building and installing ./crates/fiberlod-py (the first build takes ~5 minutes on two cores)"
"$py" -m pip install --quiet --disable-pip-version-check --no-build-isolation ./crates/fiberlod-py
"$py" -c 'import fiberlod; print(f"python-test: fiberlod {fiberlod.__version__} from {fiberlod.__file__}")'

set +e
"$py" -m pytest crates/fiberlod-py/tests -q -p no:cacheprovider
status=$?
set -e
echo "python-test: done in $((SECONDS - start)) s (exit $status)"
exit $status
