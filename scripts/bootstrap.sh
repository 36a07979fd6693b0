#!/usr/bin/env bash
# Sourced by scripts/demo and scripts/test: makes ./.venv ready, idempotently.
# - finds a Python 3.11 or 3.12 (qi, the NAOqi client, has no wheels past 3.12);
# - installs the system libraries open3d links (libusb-1.0) and the EGL renderer needs
#   (Mesa's EGL and llvmpipe) when run as root,
#   or says exactly what to install when not;
# - installs the SDK and its backend plugins, editable, into .venv.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${ROMEO_VENV:-$ROOT/.venv}"

say() { printf '[romeo setup] %s\n' "$*" >&2; }

pick_python() {
  for py in python3.11 python3.12 python3; do
    if command -v "$py" >/dev/null 2>&1; then
      if "$py" -c 'import sys; sys.exit(0 if (3, 11) <= sys.version_info[:2] <= (3, 12) else 1)'; then
        echo "$py"; return 0
      fi
    fi
  done
  return 1
}

need_system_libs() {
  # open3d's wheel links libusb-1.0.so.0; its X/GL libraries are usually present.
  local missing=()
  ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || missing+=(libusb-1.0-0)
  ldconfig -p 2>/dev/null | grep -q 'libGL.so.1' || missing+=(libgl1)
  ldconfig -p 2>/dev/null | grep -q 'libgomp.so.1' || missing+=(libgomp1)
  # pybullet?renderer=egl: the EGL loader, Mesa's EGL and its software rasteriser (llvmpipe)
  ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' || missing+=(libegl1)
  ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0' || missing+=(libegl-mesa0)
  [ -n "$(ls /usr/lib/*/dri/swrast_dri.so /usr/lib/dri/swrast_dri.so 2>/dev/null)" ] || missing+=(libgl1-mesa-dri)
  echo "${missing[@]:-}"
}

missing="$(need_system_libs)"
if [ -n "$missing" ]; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    say "installing system libraries: $missing"
    apt-get update -qq >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null
  else
    say "missing system libraries: $missing"
    say "install them, then run this again:  sudo apt-get install -y $missing"
    exit 1
  fi
fi

PY="$(pick_python)" || {
  say "no Python 3.11 or 3.12 found; install one (for example: sudo apt-get install -y python3.11 python3.11-venv)"
  exit 1
}

# Reinstall only when a pyproject changed since the last successful install.
stamp="$VENV/.romeo-installed"
want="$(cat "$ROOT"/pyproject.toml "$ROOT"/backends/*/pyproject.toml | sha256sum | cut -d' ' -f1)"

install=0
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then install=1; fi

if [ "$install" = 1 ]; then
  # open3d, pinocchio and pybullet take about 3 GB installed; pip fails half-way without it
  where="$(dirname "$VENV")"
  free_kb="$(df -Pk "$where" 2>/dev/null | awk 'NR==2 {print $4}')"
  if [ -n "$free_kb" ] && [ "$free_kb" -lt 3000000 ]; then
    say "only $((free_kb / 1024)) MB free on the disk of $where; the install needs about 3 GB"
    say "free some space, or point ROMEO_VENV at a directory on a disk with room, then run this again"
    exit 1
  fi
fi

if [ ! -x "$VENV/bin/python" ]; then
  say "creating $VENV with $PY"
  "$PY" -m venv "$VENV" || {
    say "could not create a venv; install the venv module (for example: sudo apt-get install -y python3-venv)"
    exit 1
  }
fi

if [ "$install" = 1 ]; then
  say "installing romeo_sdk and its backends into $VENV (first run takes about a minute)"
  "$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null
  # (PYTHONWARNINGS: setuptools' build backends warn about every editable install, a screenful each)
  PYTHONWARNINGS=ignore "$VENV/bin/python" -m pip install -q --progress-bar off \
    -e "$ROOT[test,cluster]" \
    -e "$ROOT/backends/pybullet" \
    -e "$ROOT/backends/replay" \
    -e "$ROOT/backends/naoqi_stub"
  echo "$want" > "$stamp"
fi

export PATH="$VENV/bin:$PATH"
