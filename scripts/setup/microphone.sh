#!/usr/bin/env bash
# Installs what `cair mic --device` (crate `mic`, default feature `microphone`: cpal on ALSA) needs,
# idempotently:
# - libasound2-dev (and pkg-config): cpal's alsa-sys links the system ALSA library;
# - alsa-utils: `arecord -L` to see the capture devices a machine has.
# The microphone test plays a WAV through ALSA's `file` plugin (an `.asoundrc` in a temporary
# HOME), so no sound hardware is needed.
# Usage: bash scripts/setup/microphone.sh
set -euo pipefail

packages=(pkg-config libasound2-dev alsa-utils)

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
pkg-config --exists alsa || { echo "ALSA development files missing after install" >&2; exit 1; }
echo "microphone: libasound2-dev installed"
