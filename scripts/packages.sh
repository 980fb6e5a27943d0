#!/usr/bin/env sh
# The system packages esk needs beyond Rust, installed with apt-get where they are missing:
# to build, pkg-config and libudev (the studio's gamepads, gilrs); with --test also Mesa's
# software renderer (the studio's wgpu tests run on llvmpipe) and Xvfb (the studio in a real
# window), Chromium (the runtime example page's browser test, headless) and the tests' Node
# packages. Installs nothing already there; off Linux, nothing is needed.
set -eu
[ "$(uname -s)" = Linux ] || exit 0
need=""
pkg-config --exists libudev 2> /dev/null || need="$need pkg-config libudev-dev"
if [ "${1:-}" = "--test" ]; then
  if ! ldconfig -p | grep -q 'libEGL_mesa.so' \
    || [ ! -e /usr/lib/x86_64-linux-gnu/dri/swrast_dri.so ] || ! command -v xvfb-run > /dev/null; then
    need="$need libegl1 libegl-mesa0 libgl1-mesa-dri xvfb xauth"
  fi
  command -v chromium > /dev/null || need="$need chromium"
fi
if [ -n "$need" ]; then
  if ! command -v apt-get > /dev/null; then
    echo "esk needs:$need (Debian names); install them with your package manager" >&2
    exit 1
  fi
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  echo "installing:$need" >&2
  $sudo apt-get update -q
  # shellcheck disable=SC2086 # the package list splits on purpose
  $sudo apt-get install -y -q $need
fi
# With --test, the Node packages the tests call (the glTF validator; three.js, ajv and
# playwright-core for the runtime player), exactly as locked, where Node is installed.
if [ "${1:-}" = "--test" ] && command -v npm > /dev/null; then
  root="$(cd "$(dirname "$0")/.." && pwd)"
  for dir in .ci/validator runtime/three; do
    (cd "$root/$dir" && npm ci --no-audit --no-fund --loglevel=error)
  done
fi
