#!/usr/bin/env python3
"""faster-whisper on the same weights and the same WAV files as `stt-bench`, for its side-by-side
table. Reads a manifest of JSON lines {"wav": path, "language": "it"|"en"} on stdin, writes one JSON
line per utterance {"wav", "text", "wall_s", "cpu_s"} on stdout, after one untimed warm-up call.

Usage (stt-bench runs it): python faster_whisper_bench.py MODEL_DIR COMPUTE_TYPE THREADS BEAM
Needs `pip install faster-whisper` (not part of setup: the benchmark's reference only).
"""
import json
import sys
import time

from faster_whisper import WhisperModel


def main() -> None:
    model_dir, compute_type, threads, beam = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    model = WhisperModel(model_dir, device="cpu", compute_type=compute_type, cpu_threads=threads)
    items = [json.loads(line) for line in sys.stdin if line.strip()]

    def run(item):
        segments, _ = model.transcribe(
            item["wav"],
            language=item["language"],
            beam_size=beam,
            # The same decoding task as ours: no timestamps, each clip on its own.
            without_timestamps=True,
            condition_on_previous_text=False,
        )
        return " ".join(s.text.strip() for s in segments)

    if items:
        run(items[0])
    for item in items:
        wall, cpu = time.perf_counter(), time.process_time()
        text = run(item)
        out = {
            "wav": item["wav"],
            "text": text,
            "wall_s": time.perf_counter() - wall,
            "cpu_s": time.process_time() - cpu,
        }
        print(json.dumps(out, ensure_ascii=False), flush=True)


if __name__ == "__main__":
    main()
