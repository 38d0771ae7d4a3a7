#!/usr/bin/env bash
# The SUMO bridge as a package users install, in fresh venvs (part of scripts/test.sh):
#   debian: /usr/bin/python3 -m venv --system-site-packages (Debian's SUMO 1.15, grpcio, protobuf)
#   pypi:   /usr/bin/python3 -m venv, SUMO from PyPI (eclipse-sumo, libsumo, traci, sumolib
#           $SUMO_PYPI_VERSION, default 1.28.0) with grpcio and protobuf from PyPI
# In each: `pip install ./sumo_scenarios` (the pypi one with its [sumo] extra), then, outside the
# repository and without PYTHONPATH, `platoon-bridge --help`, `platoon-bridge replay` of the
# i80-lane2 windows (its metrics.json must name the expected SUMO), the shipped ring scenario
# with --fail-on all, and the exactness proof
# (tests/sumo/test_replay_exact.py) against the installed copy.
#
# Environment: PLATOON_BIN (the server binary; default: scripts/sumo_tests.sh's choice),
# PLATOON_DATA_DIR, PLATOON_VENV_DIR (default /var/tmp/platoon-venvs), SUMO_PYPI_VERSION.
# Needs PyPI (pip downloads about 240 MB for the pypi venv, cached after the first run).
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$PWD
export PLATOON_DATA_DIR="${PLATOON_DATA_DIR:-$(cd .. && pwd)/shared/data}"
VENVS="${PLATOON_VENV_DIR:-/var/tmp/platoon-venvs}"
SUMO_PYPI="${SUMO_PYPI_VERSION:-1.28.0}"
if [ -z "${PLATOON_BIN:-}" ]; then
    PLATOON_BIN=$(PYTHONPATH=sumo_scenarios /usr/bin/python3 -c \
        'from platoon_bridge.server import find_binary; print(find_binary())')
fi
export PLATOON_BIN
bash scripts/install_deps.sh
mkdir -p "$VENVS"

for kind in debian pypi; do
    v="$VENVS/$kind"
    echo "== package_tests: $kind venv at $v"
    rm -rf "$v"
    if [ "$kind" = debian ]; then
        /usr/bin/python3 -m venv --system-site-packages "$v"
        "$v/bin/pip" install --quiet --disable-pip-version-check "$REPO/sumo_scenarios"
        want="SUMO 1.15"
    else
        /usr/bin/python3 -m venv "$v"
        "$v/bin/pip" install --quiet --disable-pip-version-check "$REPO/sumo_scenarios[sumo]" \
            "eclipse-sumo==$SUMO_PYPI" "libsumo==$SUMO_PYPI" "traci==$SUMO_PYPI" "sumolib==$SUMO_PYPI"
        want="SUMO $SUMO_PYPI"
    fi
    work=$(mktemp -d)
    # Outside the repository, no PYTHONPATH: only the installed copy can be imported.
    (cd "$work" && env -u PYTHONPATH "$v/bin/platoon-bridge" --help >/dev/null)
    (cd "$work" && env -u PYTHONPATH "$v/bin/platoon-bridge" replay --spawn-server int-lstm \
        --out "$work/replay")
    got=$("$v/bin/python" -c 'import json, sys; print(json.load(open(sys.argv[1]))["sumo_version"])' \
        "$work/replay/metrics.json")
    case "$got" in
        "$want"*) echo "package_tests: $kind replay ran on $got" ;;
        *) echo "package_tests: $kind replay ran on '$got', expected '$want'" >&2; exit 1 ;;
    esac
    # A shipped scenario from the installed copy's data, every drop-in check hard.
    (cd "$work" && env -u PYTHONPATH "$v/bin/platoon-bridge" scenario --spawn-server int-lstm \
        --config ring --end 120 --fail-on all --out "$work/ring")
    (cd tests/sumo && env -u PYTHONPATH PLATOON_BRIDGE_INSTALLED=1 "$v/bin/python" -m unittest -v \
        test_replay_exact)
    rm -rf "$work"
done
echo "package_tests: ok (debian and pypi)"
