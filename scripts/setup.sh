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
echo "setup: installing orthobim and its dependencies into .venv"
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[test]"
.venv/bin/python -c "import open3d, orthobim" 
touch .venv/.installed
echo "setup: done"
