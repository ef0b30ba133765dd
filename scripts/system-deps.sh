#!/usr/bin/env bash
# System packages the end-to-end tests use, installed only when missing:
#   chromium       headless browser that screenshots the viser preview
#   poppler-utils  pdftoppm, which rasterises the printed marker sheets at 600 dpi
# Debian/Ubuntu (apt); as root, or through sudo when available.
set -euo pipefail
need=()
command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || need+=(chromium)
command -v pdftoppm >/dev/null 2>&1 || need+=(poppler-utils)
[ ${#need[@]} -eq 0 ] && exit 0
sudo=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then sudo="sudo"; else
        echo "system-deps: need ${need[*]} (apt-get install ${need[*]}); run as root or install them" >&2
        exit 1
    fi
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "system-deps: need ${need[*]}; no apt-get here, install them with your package manager" >&2
    exit 1
fi
echo "system-deps: installing ${need[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
