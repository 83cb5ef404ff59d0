#!/usr/bin/env bash
# Re-resolve the locked dependency set: a throwaway venv gets what pyproject.toml asks for, and
# their exact versions become requirements.lock. Packages already locked keep their versions
# (the old lock is the install's constraints), so adding a dependency adds its pins and moves
# nothing else; UPGRADE=1 takes the newest versions pyproject.toml allows instead. Run it
# (`make lock`) when a dependency is added or must move, then `make test` and `make run`, and
# commit the lock with the dvc.lock and metrics it produced: a new numpy or open3d may move a
# point across a cell.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$PYTHON" -m venv "$tmp/venv"
"$tmp/venv/bin/python" -m pip install -q --upgrade pip
constraints=()
if [ -f requirements.lock ] && [ "${UPGRADE:-0}" != "1" ]; then
    constraints=(-c requirements.lock)
fi
"$tmp/venv/bin/python" -m pip install -q ".[test]" "${constraints[@]}"
{
    echo "# The exact dependency set that scripts/setup.sh installs (made by scripts/lock.sh on"
    echo "# $("$tmp/venv/bin/python" -c 'import platform, sys; print(f"{sys.platform} {platform.machine()}, CPython {sys.version_info[0]}.{sys.version_info[1]}")')). Do not edit by hand: run \`make lock\`."
    "$tmp/venv/bin/python" -m pip freeze --exclude-editable | grep -v -i '^orthobim\b'
} > requirements.lock.tmp
mv requirements.lock.tmp requirements.lock
echo "lock: requirements.lock holds $(grep -c '==' requirements.lock) pinned packages"
