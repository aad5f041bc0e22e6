#!/usr/bin/env bash
# Create (or refresh) .venv with the pinned dependencies of requirements.txt. Idempotent and quick when up to date:
# the venv is rebuilt only when requirements.txt changes. Source it or run it; prints the venv's python path.
# BALLSCREW_REQUIREMENTS=FILE pins from another file (requirements-jazzy.txt: a ROS 2 Jazzy install's numpy, scipy,
# matplotlib and numba) and BALLSCREW_VENV=DIR puts the venv elsewhere; relative paths are from the repo root.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${BALLSCREW_VENV:-.venv}"
req="${BALLSCREW_REQUIREMENTS:-requirements.txt}"
case "$venv" in /*) ;; *) venv="$root/$venv" ;; esac
case "$req" in /*) ;; *) req="$root/$req" ;; esac
python="${PYTHON:-python3}"
stamp="$venv/.requirements.sha256"
want="$(sha256sum "$req" | cut -d' ' -f1)"
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    echo "bootstrap: creating $venv with the pinned dependencies of ${req#"$root"/} (about a minute) ..." >&2
    "$python" -c 'import sys; assert sys.version_info >= (3, 11), "Python 3.11+ is required"'
    "$python" -m venv "$venv"
    log="$venv/bootstrap.log"
    if ! "$venv/bin/python" -m pip install --disable-pip-version-check -r "$req" >"$log" 2>&1; then
        grep -v "is ignored: it is neither a file nor a directory" "$log" | tail -n 30 >&2
        echo "bootstrap: pip install failed; full log in $log" >&2
        exit 1
    fi
    echo "$want" > "$stamp"
fi
echo "$venv/bin/python"
