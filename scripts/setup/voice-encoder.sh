#!/usr/bin/env bash
# Installs the GE2E voice encoder weights (resemblyzer 0.1.4's pretrained.pt) for crates/speech.
# The only download is the resemblyzer wheel from PyPI (no dependencies); the checkpoint is extracted
# to <repo>/models/voice-encoder/pretrained.pt (ignored by git). Idempotent.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
dest_dir="$repo/models/voice-encoder"
dest="$dest_dir/pretrained.pt"
# SHA-256 of resemblyzer 0.1.4's pretrained.pt.
expected_sha256=39373b86598fa3da9fcddee6142382efe09777e8d37dc9c0561f41f0070f134e

if [[ -f "$dest" ]] && echo "$expected_sha256  $dest" | sha256sum --check --status; then
    echo "voice encoder already installed: $dest"
    exit 0
fi

if ! command -v python3 >/dev/null; then
    echo "python3 is required (for pip and to unzip the wheel)" >&2
    exit 1
fi
if ! python3 -m pip --version >/dev/null 2>&1; then
    apt-get update -qq && apt-get install -y -qq python3-pip
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
python3 -m pip download resemblyzer==0.1.4 --no-deps --only-binary=:all: -d "$tmp" -q
wheel="$(ls "$tmp"/*.whl | head -n 1)"

mkdir -p "$dest_dir"
python3 - "$wheel" "$dest.part" <<'PY'
import sys, zipfile
with zipfile.ZipFile(sys.argv[1]) as z, open(sys.argv[2], "wb") as out:
    out.write(z.read("resemblyzer/pretrained.pt"))
PY
if ! echo "$expected_sha256  $dest.part" | sha256sum --check --status; then
    echo "pretrained.pt from the wheel does not have the expected SHA-256" >&2
    rm -f "$dest.part"
    exit 1
fi
mv "$dest.part" "$dest"
echo "voice encoder installed: $dest"
