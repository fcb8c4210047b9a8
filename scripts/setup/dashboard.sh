#!/usr/bin/env bash
# What the dashboard's browser test (tests/dashboard.rs) needs: Debian's Chromium and its
# WebDriver, chromedriver. Idempotent.
set -euo pipefail

packages=(chromium chromium-driver)
missing=()
for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done
if ((${#missing[@]} > 0)); then
    sudo=""
    if [[ "$(id -u)" != 0 ]]; then sudo="sudo"; fi
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
for f in /usr/bin/chromium /usr/bin/chromedriver; do
    [[ -x "$f" ]] || { echo "dashboard: $f missing after install" >&2; exit 1; }
done
echo "dashboard: chromium and chromedriver installed"
