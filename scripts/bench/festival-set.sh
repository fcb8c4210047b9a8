#!/usr/bin/env bash
# Writes a speech-to-text set that no test and no calibration has seen: the sentences of
# festival-sentences.tsv, each said by two festival voices (Italian: lp and pc, diphones of
# recorded speakers; English: kal, diphones, and slt, an HTS voice trained on a recorded
# speaker), 16 kHz mono 16-bit with 0.3 s of silence at both ends, and its sentences.tsv in the
# layout `stt-bench --fixtures` reads.
# Needs festival and its voices (Debian):
#   apt-get install festival festvox-italp16k festvox-itapc16k festvox-kallpc16k festvox-us-slt-hts sox
# Usage: bash scripts/bench/festival-set.sh OUT_DIR
#   then: cargo run --release -p stt-server --bin stt-bench -- --fixtures OUT_DIR [--faster-whisper PYTHON]
set -euo pipefail

out="${1:?usage: festival-set.sh OUT_DIR}"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
for tool in text2wave sox iconv; do
    command -v "$tool" >/dev/null || { echo "$tool is missing (see the header of $0)" >&2; exit 1; }
done

mkdir -p "$out"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
{
    echo "# file	language	festival voice	reference text"
    while IFS=$'\t' read -r name language voices text; do
        [[ -z "$name" || "$name" == \#* ]] && continue
        IFS=',' read -ra list <<< "$voices"
        for voice in "${list[@]}"; do
            file="$name-${voice%%_*}.wav"
            # festival's Italian letter-to-sound rules read Latin-1, not UTF-8.
            printf '%s' "$text" | iconv -f utf-8 -t latin1 > "$tmp/text.txt"
            text2wave -eval "(voice_$voice)" -o "$tmp/raw.wav" "$tmp/text.txt" 2> "$tmp/err"
            [[ -s "$tmp/raw.wav" ]] || { echo "$voice could not say: $text ($(cat "$tmp/err"))" >&2; exit 1; }
            sox "$tmp/raw.wav" -r 16000 -c 1 -b 16 "$out/$file" pad 0.3 0.3
            echo "$file	$language	$voice	$text"
        done
    done < "$here/festival-sentences.tsv"
} > "$out/sentences.tsv"
echo "festival set: $(($(wc -l < "$out/sentences.tsv") - 1)) utterances in $out" >&2
