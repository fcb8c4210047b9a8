#!/usr/bin/env bash
# Installs what crates/speech-to-text needs on a fresh Debian machine, idempotently:
# - pocketsphinx 0.8+5prealpha (library, headers and the US English model), linked by the default
#   `pocketsphinx` feature and used by the offline engine;
# - pkg-config, to find those libraries' flags;
# - espeak-ng and sox, which make the test fixtures (crates/test-support/fixtures/espeak/make-fixtures.sh) and are handy
#   to check the engines by ear.
# Usage: bash scripts/setup/speech-to-text.sh
set -euo pipefail

packages=(libpocketsphinx-dev libsphinxbase-dev pocketsphinx-en-us pkg-config espeak-ng sox)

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

model=/usr/share/pocketsphinx/model/en-us
for f in "$model/en-us/mdef" "$model/en-us.lm.bin" "$model/cmudict-en-us.dict"; do
    [[ -f "$f" ]] || { echo "pocketsphinx model file missing after install: $f" >&2; exit 1; }
done
echo "speech-to-text: pocketsphinx, espeak-ng and sox installed"
