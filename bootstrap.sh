#!/usr/bin/env bash
# StackMold set-up and jobs on Debian 12 or 13. Idempotent: run it as often as you like.
#
#   ./bootstrap.sh demo    set up, then build the built-in example mold into ./stackmold-demo
#   ./bootstrap.sh test    set up, then run the whole test suite (core, FreeCAD document, GUI)
#   ./bootstrap.sh bench   set up, then print the benchmark tables
#   ./bootstrap.sh setup   set up only
#   ./bootstrap.sh test-freecad1
#                          (root, not CI) the whole suite against Debian 13's FreeCAD 1.0,
#                          in a debootstrap chroot of trixie kept in /var/tmp/stackmold-trixie
#
# Set-up: FreeCAD from Debian (freecad-python3) and the other system packages
# when missing (installed if you are root, otherwise the exact command is
# printed), a virtual environment .venv made from the Python FreeCAD runs
# (with --system-site-packages so FreeCAD's modules are visible), and the
# pinned Python dependencies from pyproject.toml.
#
# FreeCAD is found, not assumed: freecadcmd on PATH, or the one named by
# STACKMOLD_FREECAD=/path/to/freecadcmd. It is asked for its library folder
# and its Python; the tests and benchmarks ask it the same way.
set -euo pipefail

job=${1:-}
case "$job" in
  demo|test|bench|setup|test-freecad1) shift ;;
  *) echo "usage: ./bootstrap.sh demo|test|bench|setup|test-freecad1 [args...]" >&2; exit 2 ;;
esac

cd "$(dirname "${BASH_SOURCE[0]}")"
root=$PWD
venv=${STACKMOLD_VENV:-$root/.venv}

# --- test-freecad1: the suite in a Debian 13 chroot --------------------------
apt_mirror() {
  # The first Debian archive this machine's apt uses (one-line or deb822 sources).
  local m
  m=$(cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources 2>/dev/null \
      | grep -v '^\s*#' | grep -oE '(https?|file)://[^ ]+' | grep -v -- '-security' | head -n1 || true)
  echo "${m:-http://deb.debian.org/debian}"
}

test_freecad1() {
  if [ "$(id -u)" != 0 ]; then
    echo "test-freecad1 needs root (debootstrap, chroot and mount): sudo ./bootstrap.sh test-freecad1" >&2
    exit 1
  fi
  local dir=${STACKMOLD_TRIXIE:-/var/tmp/stackmold-trixie} mirror
  mirror=$(apt_mirror)
  export DEBIAN_FRONTEND=noninteractive
  if [ ! -f "$dir/.stackmold-base" ]; then
    command -v debootstrap >/dev/null || { apt-get update -q; apt-get install -y -q debootstrap; }
    echo "== debootstrap trixie from $mirror into $dir"
    # A half-made chroot from an interrupted run: never follow its mounts of /dev, /proc, /sys.
    for m in dev/shm dev/pts dev sys proc; do mountpoint -q "$dir/$m" 2>/dev/null && umount -l "$dir/$m"; done
    rm -rf --one-file-system "$dir"
    debootstrap --variant=minbase --include=ca-certificates trixie "$dir" "$mirror"
    touch "$dir/.stackmold-base"
  fi
  mounted=()    # global: the EXIT trap runs after this function has returned
  undo_mounts() { local m; for m in "${mounted[@]}"; do umount -l "$m" 2>/dev/null || true; done; mounted=(); }
  trap undo_mounts EXIT
  local m
  for m in proc sys dev dev/pts dev/shm; do
    mkdir -p "$dir/$m"
    if ! mountpoint -q "$dir/$m"; then
      mount --bind "/$m" "$dir/$m"
      mounted=("$dir/$m" "${mounted[@]}")
    fi
  done
  cp /etc/resolv.conf "$dir/etc/resolv.conf"
  # pip in the chroot must trust what the host trusts (a proxy may re-sign TLS).
  local ca
  for ca in "${SSL_CERT_FILE:-}" /etc/ssl/certs/ca-certificates.crt; do
    [ -n "$ca" ] && [ -f "$ca" ] && break
  done
  cp "$ca" "$dir/etc/stackmold-host-ca.crt"
  printf '[global]\ncert = /etc/stackmold-host-ca.crt\n' > "$dir/etc/pip.conf"
  # The worktree as it is (committed or not), keeping the chroot's .venv.
  local dest="$dir/root/StackMold"
  mkdir -p "$dest"
  find "$dest" -mindepth 1 -maxdepth 1 ! -name .venv -exec rm -rf {} +
  if git -C "$root" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    (cd "$root" && git ls-files -z -co --exclude-standard | tar --null -T - -cf - ) | tar -xf - -C "$dest"
  else
    (cd "$root" && tar --exclude=./.venv -cf - .) | tar -xf - -C "$dest"
  fi
  local start=$SECONDS log="$dir/root/stackmold-test.log" rc=0
  set +e
  chroot "$dir" /usr/bin/env -i HOME=/root LANG=C.UTF-8 TERM=dumb \
      PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
      /bin/bash -c 'cd /root/StackMold && ./bootstrap.sh test "$@"' bash "$@" 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  set -e
  local versions
  versions=$(chroot "$dir" /usr/bin/env -i HOME=/root PATH=/usr/bin:/bin /bin/bash -c \
    'freecadcmd -c "import FreeCAD, sys; print(\"FreeCAD\", \".\".join(FreeCAD.Version()[:3]) + \", Python\", sys.version.split()[0])" 2>/dev/null | grep ^FreeCAD;
     python3 -c "import PySide2, PySide2.QtCore as c; print(\"PySide2\", PySide2.__version__ + \", Qt\", c.qVersion())" 2>/dev/null;
     echo "Debian $(cat /etc/debian_version)"' | paste -sd';' - | sed 's/;/; /g' || true)
  undo_mounts
  echo "== test-freecad1: $versions; exit $rc after $((SECONDS - start)) s; log $log"
  echo "== $(grep -E '[0-9]+ (passed|failed|errors?)' "$log" | tail -n1)"
  return "$rc"
}

if [ "$job" = test-freecad1 ]; then
  test_freecad1 "$@"
  exit $?
fi

# --- FreeCAD: found, then asked for its library folder and its Python --------
fc=${STACKMOLD_FREECAD:-}
if [ -n "$fc" ] && [ ! -x "$fc" ]; then
  echo "STACKMOLD_FREECAD=$fc is not an executable freecadcmd; point it at one or unset it" >&2
  exit 1
fi
[ -n "$fc" ] || fc=$(command -v freecadcmd || command -v FreeCADCmd || true)

need=()
[ -n "$fc" ] || need+=(freecad-python3)
if [ "$job" = test ]; then
  command -v xvfb-run >/dev/null || need+=(xvfb xauth)
  command -v chromium >/dev/null || need+=(chromium)
fi
install_debian() {
  if [ "$(id -u)" = 0 ]; then
    echo "== installing Debian packages: $*"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q
    apt-get install -y -q "$@"
  else
    echo "StackMold needs Debian packages that are not installed: $*" >&2
    echo "Install them with:" >&2
    echo "  sudo apt-get update && sudo apt-get install -y $*" >&2
    exit 1
  fi
}
[ ${#need[@]} -eq 0 ] || install_debian "${need[@]}"
[ -n "$fc" ] || fc=$(command -v freecadcmd || command -v FreeCADCmd)

probe=$("$fc" -c "$(cat <<'EOF'
import os, sys, shutil, FreeCAD, Part
home = FreeCAD.getHomePath()
v = f"{sys.version_info[0]}.{sys.version_info[1]}"
cands = [os.path.join(sys.base_prefix, "bin", "python" + v), os.path.join(home, "bin", "python3"),
         shutil.which("python" + v) or ""]
py = next((c for c in cands if c and os.access(c, os.X_OK)), "")
print("STACKMOLD_FC_LIB=" + os.path.dirname(os.path.abspath(Part.__file__)))
print("STACKMOLD_FC_PY=" + py)
print("STACKMOLD_FC_PREFIX=" + sys.base_prefix)
print("STACKMOLD_FC_VERSION=" + ".".join(FreeCAD.Version()[:3]))
EOF
)" 2>/dev/null | grep '^STACKMOLD_FC_' || true)
fclib=$(sed -n 's/^STACKMOLD_FC_LIB=//p' <<<"$probe")
py=$(sed -n 's/^STACKMOLD_FC_PY=//p' <<<"$probe")
prefix=$(sed -n 's/^STACKMOLD_FC_PREFIX=//p' <<<"$probe")
if [ -z "$fclib" ] || [ -z "$py" ]; then
  echo "$fc did not say where its libraries and its Python are (is it a working freecadcmd?)." >&2
  echo "Set STACKMOLD_FREECAD=/path/to/freecadcmd, or apt-get install freecad-python3" >&2
  exit 1
fi
"$py" -c 'import ensurepip, venv' 2>/dev/null || install_debian python3-venv

# --- virtual environment ---------------------------------------------------
# Made from FreeCAD's own Python: remade when FreeCAD's Python changed.
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$venv/.stackmold-python" 2>/dev/null)" != "$py" ] \
   || ! "$venv/bin/python" -c "import sys; sys.exit(sys.base_prefix != '$prefix')" 2>/dev/null; then
  echo "== creating $venv from $py (--system-site-packages, so FreeCAD is visible)"
  rm -rf "$venv"
  "$py" -m venv --system-site-packages "$venv"
  echo "$py" > "$venv/.stackmold-python"
fi
stamp="$venv/.stackmold-installed"
want=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "== installing StackMold and its pinned Python dependencies into $venv"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -e ".[test]"
  echo "$want" > "$stamp"
fi

# FreeCAD's modules live outside the default search path; the tests and
# benchmarks find the same FreeCAD through STACKMOLD_FREECAD.
export PYTHONPATH="$fclib${PYTHONPATH:+:$PYTHONPATH}"
case "$fc" in /*) ;; *) fc="$(cd "$(dirname "$fc")" && pwd)/$(basename "$fc")" ;; esac
export STACKMOLD_FREECAD="$fc"

case "$job" in
  setup)
    echo "StackMold is set up (FreeCAD $(sed -n 's/^STACKMOLD_FC_VERSION=//p' <<<"$probe"), $py): $venv/bin/stackmold --help" ;;
  demo)
    "$venv/bin/stackmold" demo --out "$root/stackmold-demo" "$@" ;;
  test)
    # In this command the FreeCAD, GUI and browser tests must run, never skip.
    export STACKMOLD_REQUIRE_FREECAD=1 STACKMOLD_REQUIRE_GUI=1 STACKMOLD_REQUIRE_BROWSER=1
    "$venv/bin/python" -m pytest "$@" ;;
  bench)
    "$venv/bin/python" tests/benchmarks/run_all.py "$@" ;;
esac
