#!/usr/bin/env bash
# Make the project's virtual environment (.venv) from uv.lock on a fresh machine.
#   scripts/bootstrap.sh [--extra test]
# Finds Python 3.12, installs uv if it is missing (into .tools/), syncs .venv exactly to the lock
# file, installs the OSMesa library MuJoCo renders with on a machine without a GPU, FFmpeg's shared
# libraries (torchcodec, LeRobot's video decoder, loads FFmpeg 4 to 8), the CMU motion capture
# `omniclone demo` retargets (Debian's assimp-testmodels) and, with the test extra, Chromium (the
# browser test of the live view opens rerun's web viewer in it headless).
set -euo pipefail
cd "$(dirname "$0")/.."

UV_VERSION="0.13.8"
extra_names=()
while [ $# -gt 0 ]; do
  case "$1" in
    --extra) extra_names+=("$2"); shift 2 ;;
    *) echo "bootstrap: unknown argument $1" >&2; exit 2 ;;
  esac
done

is_py312() { [ -x "$1" ] && "$1" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' 2>/dev/null; }

find_python() {
  local c
  if [ -n "${PYTHON:-}" ] && is_py312 "$(command -v "$PYTHON" || echo "$PYTHON")"; then command -v "$PYTHON" || echo "$PYTHON"; return; fi
  if command -v python3.12 >/dev/null 2>&1 && is_py312 "$(command -v python3.12)"; then
    # pyenv shims need the version selected; resolve to the real interpreter when pyenv is present
    if command -v pyenv >/dev/null 2>&1; then
      c="$(PYENV_VERSION="$(pyenv versions --bare 2>/dev/null | grep -E '^3\.12' | tail -1)" pyenv which python3.12 2>/dev/null || true)"
      if [ -n "$c" ] && is_py312 "$c"; then echo "$c"; return; fi
    fi
    command -v python3.12; return
  fi
  for c in "$(pyenv root 2>/dev/null || echo "$HOME/.pyenv")"/versions/3.12*/bin/python3.12 /usr/local/bin/python3.12 /usr/bin/python3.12; do
    if is_py312 "$c"; then echo "$c"; return; fi
  done
  echo "bootstrap: Python 3.12 not found (lerobot 0.6.1 needs 3.12). Install it or set PYTHON=/path/to/python3.12" >&2
  exit 1
}

find_uv() {
  if command -v uv >/dev/null 2>&1; then command -v uv; return; fi
  if [ ! -x .tools/uv/bin/uv ]; then
    echo "bootstrap: installing uv $UV_VERSION into .tools/uv" >&2
    "$PY" -m venv .tools/uv
    .tools/uv/bin/python -m pip install -q --disable-pip-version-check "uv==$UV_VERSION"
  fi
  echo "$PWD/.tools/uv/bin/uv"
}

ensure_osmesa() {
  if { ldconfig -p 2>/dev/null || /sbin/ldconfig -p 2>/dev/null; } | grep -q "libOSMesa\.so"; then return; fi
  if ls /dev/nvidia0 /dev/dri/renderD* >/dev/null 2>&1; then return; fi  # EGL on a GPU renders instead
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "bootstrap: installing libosmesa6 (offscreen rendering for MuJoCo without a GPU)" >&2
    apt-get install -y -q libosmesa6 >/dev/null 2>&1 || { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q libosmesa6 >/dev/null; }
  else
    echo "bootstrap: warning: libOSMesa is missing; camera rendering needs it (e.g. sudo apt-get install libosmesa6)" >&2
  fi
}

# FFmpeg major version -> the Debian/Ubuntu packages of its shared libraries (what torchcodec links against)
ffmpeg_packages() {
  case "$1" in
    4) echo "libavutil56 libavcodec58 libavformat58 libavdevice58 libavfilter7 libswscale5 libswresample3" ;;
    5) echo "libavutil57 libavcodec59 libavformat59 libavdevice59 libavfilter8 libswscale6 libswresample4" ;;
    6) echo "libavutil58 libavcodec60 libavformat60 libavdevice60 libavfilter9 libswscale7 libswresample4" ;;
    7) echo "libavutil59 libavcodec61 libavformat61 libavdevice61 libavfilter10 libswscale8 libswresample5" ;;
    8) echo "libavutil60 libavcodec62 libavformat62 libavdevice62 libavfilter11 libswscale9 libswresample6" ;;
  esac
}

ensure_ffmpeg() {
  # torchcodec tries FFmpeg 8 down to 4 (libavutil.so.60 .. .56); without any, every LeRobot command
  # prints its loading traceback and lerobot-info fails
  if { ldconfig -p 2>/dev/null || /sbin/ldconfig -p 2>/dev/null; } | grep -qE "libavutil\.so\.(5[6-9]|60) "; then return; fi
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    local v pkgs=""
    for v in 8 7 6 5 4; do  # the newest FFmpeg this distribution packages
      if apt-cache show "$(ffmpeg_packages "$v" | cut -d' ' -f1)" >/dev/null 2>&1; then pkgs="$(ffmpeg_packages "$v")"; break; fi
    done
    if [ -z "$pkgs" ]; then
      apt-get update -q >/dev/null 2>&1 || true
      for v in 8 7 6 5 4; do
        if apt-cache show "$(ffmpeg_packages "$v" | cut -d' ' -f1)" >/dev/null 2>&1; then pkgs="$(ffmpeg_packages "$v")"; break; fi
      done
    fi
    if [ -n "$pkgs" ]; then
      echo "bootstrap: installing FFmpeg's shared libraries for torchcodec ($pkgs)" >&2
      # shellcheck disable=SC2086
      apt-get install -y -q $pkgs >/dev/null 2>&1 || { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q $pkgs >/dev/null; } \
        || echo "bootstrap: warning: could not install $pkgs; LeRobot falls back to pyav after a torchcodec traceback" >&2
      return
    fi
  fi
  echo "bootstrap: warning: FFmpeg's shared libraries (4 to 8) are missing; torchcodec cannot load and every LeRobot command" \
       "prints its traceback. Install them, e.g. sudo apt-get install $(ffmpeg_packages 5) (Debian 12), or conda install ffmpeg" >&2
}

ensure_demo_bvh() {
  # `omniclone demo` retargets CMU 01_01.bvh from this package (or any --bvh FILE)
  if [ -f /usr/share/assimp/models/BVH/01_01.bvh ]; then return; fi
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "bootstrap: installing assimp-testmodels (CMU motion capture for omniclone demo)" >&2
    apt-get install -y -q assimp-testmodels >/dev/null 2>&1 || { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q assimp-testmodels >/dev/null; } \
      || echo "bootstrap: warning: could not install assimp-testmodels; run omniclone demo with --bvh FILE" >&2
  else
    echo "bootstrap: note: /usr/share/assimp/models/BVH/01_01.bvh is missing; omniclone demo needs it or --bvh FILE (sudo apt-get install assimp-testmodels)" >&2
  fi
}

ensure_chromium() {
  # tests/viz/test_browser.py screenshots rerun's web viewer in headless Chromium (it skips without one)
  local c
  for c in chromium chromium-browser google-chrome; do command -v "$c" >/dev/null 2>&1 && return; done
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "bootstrap: installing chromium (the live view's browser test)" >&2
    apt-get install -y -q chromium >/dev/null 2>&1 || { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q chromium >/dev/null; } \
      || echo "bootstrap: warning: could not install chromium; the live view's browser test will skip" >&2
  else
    echo "bootstrap: note: chromium is missing; the live view's browser test skips without it (sudo apt-get install chromium)" >&2
  fi
}

PY="$(find_python)"
UV="$(find_uv)"
# The stamp holds the lock's hash and the extras installed. Syncing is exact (it removes what the lock
# does not ask for), so extras installed earlier are kept: `make demo` after `make test` keeps pytest.
stamp=".venv/.omniclone-sync"
lock="$(cat uv.lock pyproject.toml | sha256sum | cut -c1-16)-bytecode"
have_lock="" have_extras=""
[ -f "$stamp" ] && read -r have_lock have_extras < "$stamp" || true
installed=()
for e in $have_extras; do [[ "$e" =~ ^[a-z0-9][a-z0-9-]*$ && "$e" != bytecode ]] && installed+=("$e"); done  # (older stamps: "HASH bytecode --extra X")
all=$(printf '%s\n' "${installed[@]}" "${extra_names[@]}" | sed '/^$/d' | sort -u | tr '\n' ' ')
missing=0
for e in "${extra_names[@]}"; do case " ${installed[*]} " in *" $e "*) ;; *) missing=1 ;; esac; done
if [ ! -x .venv/bin/python ] || [ "$have_lock" != "$lock" ] || [ "$missing" = 1 ]; then
  start=$(date +%s)
  sync_extras=()
  for e in $all; do sync_extras+=(--extra "$e"); done
  # --compile-bytecode: every process then loads torch and LeRobot from .pyc files, even where
  # PYTHONDONTWRITEBYTECODE forbids writing them at import (a cold `import torch` compiles ~10 s of source)
  UV_PROJECT_ENVIRONMENT=.venv "$UV" sync --frozen --compile-bytecode --python "$PY" "${sync_extras[@]}" --quiet
  echo "$lock $all" > "$stamp"
  echo "bootstrap: .venv synced from uv.lock in $(( $(date +%s) - start )) s" >&2
fi
ensure_osmesa
ensure_ffmpeg
ensure_demo_bvh
case " $all " in *" test "*) ensure_chromium ;; esac
