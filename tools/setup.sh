#!/usr/bin/env bash
# Set up everything infmcm needs, idempotently (run by `make setup`):
#   (a) Debian packages: libamplsolver-dev (AMPL headers and library), plus cmake, g++,
#       make, python3-dev (headers, for pip's source build of qmctoolscl) and
#       python3-venv where missing;
#   (b) the virtual environment .venv (Python >= 3.11);
#   (c) pip install -e '.[test]' with the pinned versions of tools/constraints.txt
#       (skipped while .venv/.infmcm-installed is newer than pyproject.toml and the
#       constraints);
#   (d) python -m infmcm.toolchain: builds PyNumero's ASL library and infmcm's external
#       function library where missing, then checks that cyipopt solves with them.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

say() { printf '[setup] %s\n' "$*"; }

# ---- pick the Python for the venv --------------------------------------------------
pick_python() {
    local cand
    for cand in python3.11 python3; do
        if command -v "$cand" >/dev/null 2>&1 &&
            "$cand" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' 2>/dev/null; then
            echo "$cand"
            return 0
        fi
    done
    return 1
}
PYTHON="$(pick_python || true)"

# ---- (a) system packages -------------------------------------------------------------
missing=()
[ -f /usr/include/ampl-netlib-solvers/funcadd.h ] || missing+=(libamplsolver-dev)
command -v cmake >/dev/null 2>&1 || missing+=(cmake)
command -v g++ >/dev/null 2>&1 || missing+=(g++)
command -v make >/dev/null 2>&1 || missing+=(make)
# Python's headers: qmcpy's dependency qmctoolscl is built from source by pip
if [ -n "$PYTHON" ] && ! "$PYTHON" -c 'import os, sys, sysconfig; sys.exit(0 if os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")) else 1)' 2>/dev/null; then
    missing+=(python3-dev)
fi
if [ ! -x .venv/bin/python ]; then
    if [ -z "$PYTHON" ]; then
        missing+=(python3 python3-venv)
    elif ! "$PYTHON" -c 'import ensurepip, venv' >/dev/null 2>&1; then
        missing+=(python3-venv)
    fi
fi
if [ "${#missing[@]}" -gt 0 ]; then
    if [ "$(id -u)" -ne 0 ]; then
        echo "sudo apt-get install -y ${missing[*]}"
        exit 1
    fi
    say "(a) apt-get install -y ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq "${missing[@]}" >/dev/null
    [ -n "$PYTHON" ] || PYTHON="$(pick_python)" || {
        echo "[setup] no Python >= 3.11 found after installing python3" >&2
        exit 1
    }
else
    say "(a) system packages present (libamplsolver-dev, cmake, g++, make, Python headers)"
fi

# ---- (b) virtual environment ---------------------------------------------------------
if [ -x .venv/bin/python ] && .venv/bin/python -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' 2>/dev/null; then
    say "(b) .venv exists ($(.venv/bin/python -c 'import platform; print("Python", platform.python_version())'))"
else
    [ -n "$PYTHON" ] || { echo "[setup] no Python >= 3.11 on PATH (python3.11 or python3)" >&2; exit 1; }
    say "(b) creating .venv with $PYTHON ($("$PYTHON" -c 'import platform; print(platform.python_version())'))"
    rm -rf .venv
    "$PYTHON" -m venv .venv
fi

# ---- (c) install the package ---------------------------------------------------------
stamp=.venv/.infmcm-installed
if [ -f "$stamp" ] && [ "$stamp" -nt pyproject.toml ] && [ "$stamp" -nt tools/constraints.txt ]; then
    say "(c) package installed (stamp $stamp newer than pyproject.toml and tools/constraints.txt)"
else
    say "(c) pip install -e '.[test]' -c tools/constraints.txt"
    .venv/bin/python -m pip install --disable-pip-version-check -q -e '.[test]' -c tools/constraints.txt
    touch "$stamp"
fi

# ---- (d) toolchain -------------------------------------------------------------------
say "(d) python -m infmcm.toolchain"
.venv/bin/python -m infmcm.toolchain
