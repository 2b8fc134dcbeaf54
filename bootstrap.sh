#!/usr/bin/env bash
# StackMold set-up and jobs on Debian 12. Idempotent: run it as often as you like.
#
#   ./bootstrap.sh demo    set up, then build the built-in example mold into ./stackmold-demo
#   ./bootstrap.sh test    set up, then run the whole test suite (core, FreeCAD document, GUI)
#   ./bootstrap.sh bench   set up, then print the benchmark tables
#   ./bootstrap.sh setup   set up only
#
# Set-up: FreeCAD from Debian (freecad-python3) and the other system packages
# when missing (installed if you are root, otherwise the exact command is
# printed), a virtual environment .venv made from the Python FreeCAD uses
# (/usr/bin/python3, with --system-site-packages so FreeCAD's modules are
# visible), and the pinned Python dependencies from pyproject.toml.
set -euo pipefail

job=${1:-}
case "$job" in
  demo|test|bench|setup) shift ;;
  *) echo "usage: ./bootstrap.sh demo|test|bench|setup [args...]" >&2; exit 2 ;;
esac

cd "$(dirname "${BASH_SOURCE[0]}")"
root=$PWD
venv=${STACKMOLD_VENV:-$root/.venv}
py=/usr/bin/python3

# --- system packages -------------------------------------------------------
need=()
[ -x /usr/bin/freecadcmd ] || need+=(freecad-python3)
$py -c 'import ensurepip, venv' 2>/dev/null || need+=(python3-venv)
if [ "$job" = test ]; then
  command -v xvfb-run >/dev/null || need+=(xvfb)
  command -v chromium >/dev/null || need+=(chromium)
fi
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    echo "== installing Debian packages: ${need[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q
    apt-get install -y -q "${need[@]}"
  else
    echo "StackMold needs Debian packages that are not installed: ${need[*]}" >&2
    echo "Install them with:" >&2
    echo "  sudo apt-get update && sudo apt-get install -y ${need[*]}" >&2
    exit 1
  fi
fi

# --- virtual environment ---------------------------------------------------
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import sys; sys.exit(sys.base_prefix != "/usr")' 2>/dev/null; then
  echo "== creating $venv from $py (--system-site-packages, so FreeCAD is visible)"
  rm -rf "$venv"
  $py -m venv --system-site-packages "$venv"
fi
stamp="$venv/.stackmold-installed"
want=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "== installing StackMold and its pinned Python dependencies into $venv"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -e ".[test]"
  echo "$want" > "$stamp"
fi

# FreeCAD's modules live outside the default search path.
export PYTHONPATH="/usr/lib/freecad-python3/lib${PYTHONPATH:+:$PYTHONPATH}"

case "$job" in
  setup)
    echo "StackMold is set up: $venv/bin/stackmold --help" ;;
  demo)
    "$venv/bin/stackmold" demo --out "$root/stackmold-demo" "$@" ;;
  test)
    # In this command the FreeCAD, GUI and browser tests must run, never skip.
    export STACKMOLD_REQUIRE_FREECAD=1 STACKMOLD_REQUIRE_GUI=1 STACKMOLD_REQUIRE_BROWSER=1
    "$venv/bin/python" -m pytest "$@" ;;
  bench)
    "$venv/bin/python" tests/benchmarks/run_all.py "$@" ;;
esac
