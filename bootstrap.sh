#!/usr/bin/env bash
# One entry point for a fresh checkout:
#   bash bootstrap.sh demo [rev demo options]   set up .venv (idempotent) and run the closed-loop demo
#   bash bootstrap.sh test [pytest options]     set up .venv (idempotent) and run the whole test suite
#   bash bootstrap.sh rev <command> ...         set up .venv and run any `rev` command
set -euo pipefail
cd "$(dirname "$0")"
ROOT="$(pwd)"
PY="${PYTHON:-python3}"
VENV="$ROOT/.venv"

# DDS discovery stays on this machine unless the user chose otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export PYTHONUNBUFFERED=1

setup_venv() {
  if [ ! -x "$VENV/bin/python" ]; then
    echo "[bootstrap] creating $VENV with $("$PY" --version)"
    "$PY" -m venv "$VENV"
  fi
  local stamp="$VENV/.rev_ros_installed"
  local want
  want="$(cat requirements.txt setup.py setup.cfg | sha256sum | cut -d' ' -f1)"
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    return 0
  fi
  local log="$VENV/install.log"
  echo "[bootstrap] installing pinned dependencies (requirements.txt); log in $log"
  if ! { "$VENV/bin/python" -m pip install --disable-pip-version-check --upgrade pip \
         && "$VENV/bin/python" -m pip install --disable-pip-version-check -r requirements.txt \
         && "$VENV/bin/python" -m pip install --disable-pip-version-check --no-deps --no-build-isolation -e .; \
       } > "$log" 2>&1; then
    tail -n 30 "$log"
    echo "[bootstrap] installation failed; see $log" >&2
    exit 1
  fi
  echo "$want" > "$stamp"
  echo "[bootstrap] environment ready"
}

cmd="${1:-demo}"
shift || true
setup_venv
case "$cmd" in
  demo)
    exec "$VENV/bin/rev" demo "$@" ;;
  test)
    set +e
    "$VENV/bin/python" -m pytest test "$@"
    rc=$?
    set -e
    if [ "$rc" -eq 5 ]; then echo "[bootstrap] no tests were collected: failing"; exit 1; fi
    exit "$rc" ;;
  rev)
    exec "$VENV/bin/rev" "$@" ;;
  *)
    echo "usage: bash bootstrap.sh {demo|test|rev} [args...]" >&2; exit 2 ;;
esac
