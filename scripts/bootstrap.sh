#!/usr/bin/env bash
# Create (or refresh) .venv with the pinned dependencies of requirements.txt. Idempotent and quick when up to date:
# the venv is rebuilt only when requirements.txt changes. Source it or run it; prints the venv's python path.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${BALLSCREW_VENV:-$root/.venv}"
python="${PYTHON:-python3}"
stamp="$venv/.requirements.sha256"
want="$(sha256sum "$root/requirements.txt" | cut -d' ' -f1)"
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    echo "bootstrap: creating $venv with the pinned dependencies (about a minute) ..." >&2
    "$python" -c 'import sys; assert sys.version_info >= (3, 11), "Python 3.11+ is required"'
    "$python" -m venv "$venv"
    log="$venv/bootstrap.log"
    if ! "$venv/bin/python" -m pip install --disable-pip-version-check -r "$root/requirements.txt" >"$log" 2>&1; then
        grep -v "is ignored: it is neither a file nor a directory" "$log" | tail -n 30 >&2
        echo "bootstrap: pip install failed; full log in $log" >&2
        exit 1
    fi
    echo "$want" > "$stamp"
fi
echo "$venv/bin/python"
