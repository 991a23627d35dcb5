#!/usr/bin/env bash
# Tests of the Python agents: makes a venv (default: target/python-venv of the repository, or the
# directory given), installs the package from python/ and pytest, and runs python/tests. Extra
# arguments go to pytest. The co-simulation tests use the Rust binaries of target/release (or
# FORMATION_BIN_DIR) and skip with a reason when they are not built.
#
#   python/run-tests.sh                  # venv in target/python-venv
#   python/run-tests.sh /tmp/venv -k law # another venv, only the law tests
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(dirname "$here")
venv=$(realpath -m "${1:-$repo/target/python-venv}")
[ $# -gt 0 ] && shift
python=${PYTHON:-python3}

if ! "$python" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
  echo "run-tests.sh: $python is $("$python" --version 2>&1); the package needs Python 3.11 or newer (tomllib)" >&2
  exit 1
fi
if [ ! -x "$venv/bin/python" ]; then
  "$python" -m venv "$venv"
fi
# The package with its test dependencies (pytest; eclipse-zenoh for the foreign peer of
# tests/test_trust.py).
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$here[test]"
cd "$here"
exec "$venv/bin/python" -m pytest -p no:cacheprovider "$@" tests
