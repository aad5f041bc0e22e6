#!/usr/bin/env bash
# Create (or refresh) .venv with the pinned dependencies of requirements.txt, and ballscrew_ros itself installed
# in it in editable mode (pip install -e: this working copy, so `python -m ballscrew_ros` and `import
# ballscrew_ros` work from any folder, and the executables plant, controller, ... are in .venv/bin). Idempotent
# and quick when up to date: the dependencies are installed again only when requirements.txt changes, the package
# only when what its install is made of changes (setup.py, setup.cfg, the command table ballscrew_ros/__main__.py).
# Source it or run it; prints the venv's python path. The editable install writes ballscrew_ros.egg-info/ here
# (git-ignored, and left out of a colcon or pip build's copy); colcon builds from setup.py as before.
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
# the editable install: of this working copy (its path), as setup.py, setup.cfg and the command table make it
pkg_stamp="$venv/.editable.sha256"
pkg_want="$(cd "$root" && { echo "$root"; cat setup.py setup.cfg ballscrew_ros/__main__.py; } | sha256sum)"
pkg_want="${pkg_want%% *}"
editable_ok() {
    [ "$(cat "$pkg_stamp" 2>/dev/null)" = "$pkg_want" ] &&
        compgen -G "$venv/lib/python3*/site-packages/__editable__.ballscrew_ros-*.pth" >/dev/null
}
log="$venv/bootstrap.log"
fail() {
    grep -v "is ignored: it is neither a file nor a directory" "$log" | tail -n 30 >&2
    echo "bootstrap: $1 failed; full log in $log" >&2
    exit 1
}
bootstrap() {
    if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
        echo "bootstrap: creating $venv with the pinned dependencies of ${req#"$root"/} (about a minute) ..." >&2
        "$python" -c 'import sys; assert sys.version_info >= (3, 11), "Python 3.11+ is required"'
        "$python" -m venv "$venv"
        "$venv/bin/python" -m pip install --disable-pip-version-check -r "$req" >"$log" 2>&1 || fail "pip install"
        echo "$want" > "$stamp"
    fi
    if ! editable_ok; then
        echo "bootstrap: installing ballscrew_ros from $root into $venv (pip install -e, a few seconds) ..." >&2
        # --no-deps: the dependencies are requirements.txt's pins, installed above; pip builds the editable wheel
        # with setuptools and wheel in an isolated environment, as any pip install of setup.py
        (cd "$root" && "$venv/bin/python" -m pip install --disable-pip-version-check --no-deps -e . \
            >>"$log" 2>&1) || fail "pip install -e ."
        echo "$pkg_want" > "$pkg_stamp"
    fi
}
if [ -x "$venv/bin/python" ] && [ "$(cat "$stamp" 2>/dev/null)" = "$want" ] && editable_ok; then
    :  # up to date: nothing to lock or install
elif command -v flock >/dev/null 2>&1; then
    # one bootstrap at a time per venv (two test runs starting at once must not pip install into it together)
    mkdir -p "$venv"
    { flock 9; bootstrap; } 9>"$venv/.bootstrap.lock"
else
    bootstrap
fi
echo "$venv/bin/python"
