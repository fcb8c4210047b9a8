#!/usr/bin/env bash
# Installs what the voice services' tests (tests/voice.rs, crates/registration, crates/audio-recorder)
# need beyond the other set-up steps, idempotently:
# - espeak-ng: tests/voice.rs synthesises the spoken name, gender and age of a registration.
# The voice encoder weights come from scripts/setup/voice-encoder.sh and pocketsphinx from
# scripts/setup/speech-to-text.sh.
# Usage: bash scripts/setup/voice-services.sh
set -euo pipefail

packages=(espeak-ng)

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
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
fi
command -v espeak-ng >/dev/null || { echo "espeak-ng missing after install" >&2; exit 1; }
echo "voice-services: espeak-ng installed"
