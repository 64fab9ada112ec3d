#!/usr/bin/env bash
# Run HERE (Debian 12), before a GPU device check: downloads the few Debian
# packages the model-only build needs beyond LibTorch and unpacks them into
# build-device/root, which the device run carries (the device image has
# PyTorch, CUDA and CMake but none of our Debian packages and no registry).
#   scripts/device/fetch-deps.sh   -> build-device/root/usr/{include,lib}
set -euo pipefail
cd "$(dirname "$0")/../.."
# pcre2 and utf8proc: the tokenizer, which the Policy API needs for its prompt.
PACKAGES=(nlohmann-json3-dev libtomlplusplus-dev libtomlplusplus3 libgtest-dev ninja-build
          libpcre2-dev libpcre2-8-0 libutf8proc-dev libutf8proc2)
out=build-device
rm -rf "$out" && mkdir -p "$out/debs" "$out/root"
(cd "$out/debs" && apt-get download "${PACKAGES[@]}" >/dev/null)
for deb in "$out"/debs/*.deb; do dpkg -x "$deb" "$out/root"; done
rm -rf "$out/debs" "$out/root/usr/share/doc"
du -sh "$out"
