#!/usr/bin/env bash
# Installs everything sensVLA builds and tests with on Debian 12, idempotently:
# the Debian packages, the pinned Python environment (requirements.txt, whose
# torch wheel provides LibTorch) under ~/.cache/sensvla, and the pinned npm
# packages under third_party/npm. Skips what is already there and prints what
# it did. Runs as root, or re-executes itself through sudo.
set -euo pipefail

cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake ninja-build pkg-config git ccache
  python3-venv libgloo-dev
  nlohmann-json3-dev libtomlplusplus-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libpng-dev libturbojpeg0-dev zlib1g-dev libzstd-dev liblz4-dev libfastcdr-dev libisal-dev
  libpcre2-dev libutf8proc-dev
  clang libclang-rt-14-dev
  libfastrtps-dev cyclonedds-dev cyclonedds-tools
)

if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    exec sudo -E bash "$0" "$@"
  fi
  echo "setup.sh: must run as root (or with sudo available) to install packages" >&2
  exit 1
fi

missing=()
for pkg in "${PACKAGES[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  [ "$status" = "install ok installed" ] || missing+=("$pkg")
done
# Node.js and npm: any working install will do (Debian's or another repack).
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "setup: Debian packages already installed"
fi

# The pinned Python environment, keyed by the hash of requirements.txt. It is
# complete only once its stamp is written: an interrupted install is redone.
venv=$(bash scripts/venv-path.sh)
if [ ! -f "$venv/.sensvla-complete" ]; then
  echo "setup: creating the Python environment $venv (torch wheel and references; a few GB the first time)"
  rm -rf "$venv"
  mkdir -p "$(dirname "$venv")"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps -r requirements.txt
  "$venv/bin/python" -m pip check >/dev/null
  touch "$venv/.sensvla-complete"
else
  echo "setup: Python environment up to date ($venv)"
fi

# Pinned npm packages (reference implementations for interop tests).
npm_dir=third_party/npm
stamp="$npm_dir/node_modules/.sensvla-lock.sha256"
want=$(sha256sum "$npm_dir/package-lock.json" | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "setup: npm ci in $npm_dir"
  (cd "$npm_dir" && npm ci --no-audit --no-fund --loglevel=error)
  echo "$want" >"$stamp"
else
  echo "setup: npm packages up to date"
fi
