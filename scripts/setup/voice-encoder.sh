#!/usr/bin/env bash
# Installs the GE2E voice encoder weights (resemblyzer 0.1.4's pretrained.pt) for crates/speech.
# The only download is the resemblyzer wheel from PyPI (no dependencies); the checkpoint is extracted
# to <repo>/models/voice-encoder/pretrained.pt (ignored by git). Idempotent.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
dest_dir="$repo/models/voice-encoder"
dest="$dest_dir/pretrained.pt"
# Size of resemblyzer 0.1.4's pretrained.pt, to catch a truncated extraction.
expected_size=17090379

if [[ -f "$dest" && "$(stat -c %s "$dest")" == "$expected_size" ]]; then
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
size="$(stat -c %s "$dest.part")"
if [[ "$size" != "$expected_size" ]]; then
    echo "unexpected size of pretrained.pt: $size (expected $expected_size)" >&2
    rm -f "$dest.part"
    exit 1
fi
mv "$dest.part" "$dest"
echo "voice encoder installed: $dest"
