#!/usr/bin/env bash
# Prints the directory of sensVLA's pinned Python environment: one per
# content of requirements.txt, outside the work tree, so every clone of the
# same requirements shares it. scripts/setup.sh creates it.
#   SENSVLA_CACHE   root of the environments (default ~/.cache/sensvla)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
hash=$(sha256sum "$root/requirements.txt" | cut -c1-16)
echo "${SENSVLA_CACHE:-$HOME/.cache/sensvla}/venv-$hash"
