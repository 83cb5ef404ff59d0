#!/usr/bin/env bash
# One-time set-up of a fresh machine: the system library open3d needs, a .venv, the package.
# Called by `make setup` (and so by `make run` and `make test`); a second call does nothing
# unless pyproject.toml changed.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}

have_libusb() { ldconfig -p 2>/dev/null | grep -q 'libusb-1\.0\.so\.0'; }

if [ "$(uname -s)" = "Linux" ] && ! have_libusb; then
    if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
        echo "setup: installing libusb-1.0-0 (open3d needs it)"
        apt-get update -qq >/dev/null
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null
    else
        echo "setup: error: open3d needs the system library libusb-1.0 (libusb-1.0.so.0); install it," >&2
        echo "       for example 'sudo apt-get install libusb-1.0-0', then run make again" >&2
        exit 1
    fi
fi

if [ ! -x .venv/bin/python ]; then
    echo "setup: creating .venv with $($PYTHON --version)"
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
# The locked set where it was made for this platform, so every machine runs the same numpy,
# open3d and scikit-learn and reproduces the committed dvc.lock and metrics; elsewhere the
# ranges of pyproject.toml (and a warning: results may then differ in the last digits).
lock_platform=$(sed -n 's/^# \([a-z]* [a-z0-9_]*, CPython [0-9.]*\)).*/\1/p' requirements.lock)
this_platform=$(.venv/bin/python -c 'import platform, sys; print(f"{sys.platform} {platform.machine()}, CPython {sys.version_info[0]}.{sys.version_info[1]}")')
if [ "$lock_platform" = "$this_platform" ]; then
    echo "setup: installing the locked dependencies (requirements.lock) and orthobim into .venv"
    .venv/bin/python -m pip install -q -r requirements.lock
    .venv/bin/python -m pip install -q --no-deps -e .
    # a dependency added to pyproject.toml but not yet to the lock would otherwise go missing
    if ! .venv/bin/python -m pip check >/dev/null; then
        .venv/bin/python -m pip check >&2 || true
        echo "setup: error: requirements.lock does not satisfy pyproject.toml: run 'make lock'" >&2
        exit 1
    fi
else
    echo "setup: warning: requirements.lock is for $lock_platform, this is $this_platform;" >&2
    echo "       installing the newest versions pyproject.toml allows (run 'make lock' to pin them)" >&2
    .venv/bin/python -m pip install -q -e ".[test]"
fi
.venv/bin/python -c "import open3d, orthobim" 
touch .venv/.installed
echo "setup: done"
