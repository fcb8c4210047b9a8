#!/usr/bin/env python3
"""Open-set scoring rules studied offline on a `speaker_id` benchmark dump, with the benchmark's own
protocol (leave two speakers out: each pair of speakers calibrates the three SNR anchors and the 1-2 s
offset at their equal-error thresholds, the others are evaluated), so that a rule's figures here
compare with the benchmark's tables. The first rule is the shipped one and reproduces the
benchmark's "all enrolled" group table (the 1-2 s row within a point: short-clip handling is not
modelled here).

Usage:
  SPEAKER_ID_SEED=2026 SPEAKER_ID_DUMP=/tmp/dump.json cargo bench -p speech --bench speaker_id
  python3 scripts/bench/speaker_id_rules.py /tmp/dump.json [more dumps...]
Needs numpy (not part of setup: a study tool only).

Rules:
- best over conditions (shipped): a query's score for a profile is its best cosine over the
  profile's condition models (the speech as recorded and each enrollment augmentation).
- condition posterior: the query's condition is inferred from how close it is to each condition's
  models averaged over the candidate profiles (a softmax with temperature 0.02: each calibration
  pair's lowest-EER temperature, tried with the all-profiles average below, ranged 0.01-0.05 with
  median 0.0175 on seeds 2026 and 1), and the score is the posterior-weighted cosine. The average runs
  over the profiles a trial actually faces: averaging over every profile, the speaker's own
  included even when he is "unenrolled", looked better (20 dB EER 3.6 instead of 4.4 %) only
  because it leaked his own profile into his impostor trials.
- oracle matched condition: the query is scored against the condition model made with its own
  noise kind (white, pink, babble, room; clean queries against the speech as recorded). It
  uses the benchmark's labels, so no system could run it: it bounds what choosing the right
  condition model could give.
"""
import functools
import itertools
import json
import sys

import numpy as np

GROUPS = ["clean + 30 dB", "20 dB + room", "10 dB", "1-2 s"]
BRIEF_SECONDS = 2.0


def load(path):
    d = json.load(open(path))
    profiles = np.array(d["profiles"], dtype=np.float64)  # speakers x conditions x dims
    profiles /= np.linalg.norm(profiles, axis=2, keepdims=True)
    trials = d["trials"]
    emb = np.array([t["embedding"] for t in trials], dtype=np.float64)
    emb /= np.linalg.norm(emb, axis=1, keepdims=True)
    field = lambda k: np.array([t[k] for t in trials])
    return {
        "names": d["speakers"],
        "conditions": d["conditions"],
        "speaker": field("speaker"),
        "group": field("group"),
        "condition": field("condition"),
        "snr": field("snr_db"),
        "seconds": field("speech_seconds"),
        "cos": np.einsum("nd,scd->nsc", emb, profiles),  # trials x profiles x conditions
    }


def equal_error(genuine, impostor):
    """(EER, threshold) as the benchmark computes them."""
    genuine, impostor = np.asarray(genuine), np.asarray(impostor)
    best = (np.inf, 0.0, 0.0)
    for t in np.sort(np.concatenate([genuine, impostor])):
        frr = (genuine < t).mean()
        far = (impostor >= t).mean() if len(impostor) else 0.0
        if abs(frr - far) < best[0]:
            best = (abs(frr - far), (frr + far) / 2, t)
    return best[1], best[2]


def threshold_at(snr, high, mid, low):
    snr = np.asarray(snr)
    below = low + (mid - low) * np.clip((snr - 10) / 10, 0, 1)
    above = mid + (high - mid) * np.clip((snr - 20) / 10, 0, 1)
    return np.where(snr <= 20, below, above)


class Rule:
    """Scores of every trial against a set of candidate profiles (a tuple of indices)."""

    def __init__(self, score_of_candidates):
        self.scores = functools.lru_cache(None)(score_of_candidates)

    def best(self, n, candidates):
        s = self.scores(tuple(candidates))[n]
        k = int(s.argmax())
        return candidates[k], s[k]


def open_set(data, rule, speakers, enrolled, mask):
    genuine, impostor = [], []
    for n in np.where(np.isin(data["speaker"], speakers) & mask)[0]:
        s = data["speaker"][n]
        who, score = rule.best(n, enrolled)
        genuine.append(score if who == s else -1.0)
        others = [p for p in enrolled if p != s]
        if others:
            impostor.append(rule.best(n, others)[1])
    return genuine, impostor


def evaluate(data, rule):
    """Per group: top-1 %, accepted and right %, unenrolled falsely accepted %, open-set EER %
    (all speakers enrolled, summed over the rotations)."""
    everyone = list(range(len(data["names"])))
    anchor = data["seconds"] >= BRIEF_SECONDS
    tallies = np.zeros((len(GROUPS), 5))
    pooled = [([], []) for _ in GROUPS]
    for cal in itertools.combinations(everyone, 2):
        evaluated = [s for s in everyone if s not in cal]
        high, mid, low = (
            equal_error(*open_set(data, rule, cal, everyone, (data["group"] == g) & anchor))[1]
            for g in (0, 1, 2)
        )
        brief = equal_error(*open_set(data, rule, cal, everyone, (data["group"] == 3) & ~anchor))[1]
        offset = brief - (high + mid) / 2
        for n in np.where(np.isin(data["speaker"], evaluated))[0]:
            s, g = data["speaker"][n], data["group"][n]
            threshold = threshold_at(data["snr"][n], high, mid, low) + (0 if anchor[n] else offset)
            who, score = rule.best(n, everyone)
            impostor = rule.best(n, [p for p in everyone if p != s])[1]
            tallies[g] += [1, who == s, who == s and score >= threshold, 1, impostor >= threshold]
        for g in range(len(GROUPS)):
            gen, imp = open_set(data, rule, evaluated, everyone, data["group"] == g)
            pooled[g][0].extend(gen)
            pooled[g][1].extend(imp)
    return [
        (100 * t[1] / t[0], 100 * t[2] / t[0], 100 * t[4] / t[3], 100 * equal_error(*p)[0])
        for t, p in zip(tallies, pooled)
    ]


def rules(data):
    cos = data["cos"]

    def posterior(candidates, temperature=0.02):
        c = cos[:, list(candidates), :]
        closeness = c.mean(1)
        w = np.exp((closeness - closeness.max(1, keepdims=True)) / temperature)
        w /= w.sum(1, keepdims=True)
        return (c * w[:, None, :]).sum(2)

    # The profile's condition order: as recorded, white 15 dB, pink 15 dB, room, babble 15 dB.
    kind = lambda name: next((i for i, k in [(3, "room"), (1, "white"), (2, "pink"), (4, "babble")] if k in name), 0)
    matched = np.array([kind(c) for c in data["conditions"]])[data["condition"]]
    oracle = cos[np.arange(len(cos)), :, matched]
    return {
        "best over conditions (shipped)": Rule(lambda cand: cos[:, list(cand), :].max(2)),
        "condition posterior": Rule(posterior),
        "oracle matched condition": Rule(lambda cand: oracle[:, list(cand)]),
    }


def main():
    for path in sys.argv[1:]:
        data = load(path)
        print(f"\n## {path}\n")
        print("| rule | " + " | ".join(f"{g}: top-1 / AaR / FA / EER %" for g in GROUPS) + " |")
        print("|---|" + "---|" * len(GROUPS))
        for name, rule in rules(data).items():
            cells = [" / ".join(f"{v:.1f}" for v in row) for row in evaluate(data, rule)]
            print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
