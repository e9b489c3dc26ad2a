"""Why the people tracker loses identities: every ID switch and fragmentation, classified.

`classify_errors(report)` replays the CLEAR MOT matching of a `sim.score_tracking.TrackingReport`
(ground truth ``"coast"``, the same `processing.metrics.MotAccumulator` and don't-care rule as
the report) frame by frame, and gives every identity switch of a person (matched to track
``new`` where it was last matched to track ``old``) one cause:

``swap``
    ``old`` is alive and matched to another person in that frame: two tracks swapped (or one
    took over) two people walking close together.
``rebirth``
    ``old`` is gone (deleted) and ``new`` was born within ``young`` seconds: the track died
    and a new one started on the same person. Sub-cause, from the frames before ``old``
    disappeared: ``missed`` (no person detection within 0.5 m of the person for
    at least ``miss_frames`` of its last frames), ``lagged`` (``old`` was farther than
    ``lag`` metres from the person when it ended: it fell behind), else ``gated`` (the person
    was detected, the track was near, yet the detections were not taken: the gate or the
    assignment refused them, or the detection jumped).
``duplicate``
    ``old`` is gone and ``new`` is an older track, not matched to anybody the frame before:
    a duplicate track (born beside the person) took over.
``drift``
    ``old`` is alive but not matched to this person: it drifted off (to clutter, or too far
    behind the person); sub-cause ``to_person`` when it is within the match distance of another
    person, ``lagging`` when it is within 2 m of this person, else ``to_clutter``.
``steal``
    ``new`` was matched to another person in the frame before (it jumped over).

A fragmentation is a person's match that ends (matched, then unmatched while still in the
ground truth); it is classified the same way at the frame the match ends: ``old_dead`` with
the sub-causes of ``rebirth``, ``old_drift``, ``old_taken`` (matched to another person).

False positives and misses are split too: a false positive is ``static`` when a confirmed
track stays within 0.3 m of where it was for its whole life (clutter), ``duplicate`` when
it is within 1.0 m of a matched track, else ``other``; a miss is ``undetected`` (no person
detection within 0.5 m) or ``untracked``.

A track that takes over the id of a deleted one (``TrackerParams.relink_time``) is the same
hypothesis to CLEAR MOT: the person's loss and recovery is a fragmentation, not a switch.

Findings on ``hall`` (10 people, seeds 0-1, 90 s; before the fixes, default noise): 54 of the
146 switches were rebirths (40 of them after the person had no detection for 3 of the 5 last
scans: mostly people 6-11 m away whose legs returned one clean beam, the mixed pixels taking
the edge beams), 39 swaps, 42 drifts; of the false positives, most were one-beam flicker of
the glass facade (a "no return" background) and mixed pixels trailing people. Later, with
the people arriving in view (seeds 0-1, 90 s): of the false positives, 63-86 % were tracks
once matched to a person, coasting after it left or lost it (a fifth after the person had
vanished at an exit in plain view); of the misses, half were near the entrances and exits,
and a third of the visible legs that went undetected were cut from the foreground by the
neighbouring-beam rule (``BackgroundParams.edge_beams``). With perfect leg detections (every
visible leg, 4 cm noise; one-beam legs may start tracks) the tracker reached MOTA 0.96 after
the fixes (0.89-0.92 before), yet still 21-31 switches in 80 s: swaps of people walking side
by side or crossing within a metre.

Run: ``.venv/bin/python benchmarks/tracking_errors.py [--seeds 0 1] [--duration 90]
[--noise 0]``.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from processing.metrics import MotAccumulator, assign_min_cost
from sim.lidar_presets import lidar_preset
from sim.score_tracking import (
    OCCLUDED,
    OUT_OF_VIEW,
    TRACKING_SCENARIO,
    VISIBLE,
    TrackingReport,
    hall_crowd,
    scaled_noise,
    score_scenario,
)

__all__ = ["classify_errors", "format_errors"]


def _frames(report: TrackingReport):
    """Per frame: objects (ids, centres), kept hypotheses (ids, positions), detections."""
    truth, tracks, people = report.truth, report.tracks, report.people
    thr = report.threshold
    for f in range(len(truth)):
        g, h = truth.frame(f), tracks.frame(f)
        st = g["status"]
        obj = np.isin(st, (VISIBLE, OCCLUDED))
        care = obj | (st == OUT_OF_VIEW)
        keep = np.ones(h["id"].size, dtype=bool)
        if h["id"].size and (~care).any():
            cand = st != OUT_OF_VIEW
            pos = g["centre"][cand]
            d = np.hypot(pos[:, None, 0] - h["position"][None, :, 0],
                         pos[:, None, 1] - h["position"][None, :, 1])  # fmt: skip
            d[d > thr] = np.nan
            rows, cols = assign_min_cost(d)
            keep[cols[~obj[cand][rows]]] = False
        yield (g["id"][obj], g["centre"][obj], h["id"][keep], h["position"][keep],
               h["id"], h["position"], people.frame(f)["position"])  # fmt: skip


def _count(counter: Counter, cause: str) -> None:
    """Count ``cause`` under its family (before any ``/``) and, when it has one, itself."""
    counter[cause.split("/")[0]] += 1
    if "/" in cause:
        counter[cause] += 1


def classify_errors(report: TrackingReport, *, young: float = 1.0, miss_frames: int = 3,
                    lag: float = 0.5) -> dict:
    """Classify the ID switches, fragmentations, false positives and misses of a report.

    Parameters
    ----------
    report : TrackingReport
        A scored run (`sim.score_tracking.score_scenario`).
    young : float
        A track born at most this long before a switch is a new track, seconds.
    miss_frames : int
        Frames without a detection near the person, out of the last 5 before a track ended,
        that make the cause ``missed``.
    lag : float
        Distance of a track from its person at its end that makes the cause ``lagged``, m.

    Returns
    -------
    dict
        ``switches``, ``fragmentations``, ``false_positives``, ``misses``: Counters of causes;
        ``events``: one dict per switch (frame, time, person, old, new, cause, gap frames,
        distance between the two people involved when a ``swap``).
    """
    dt = report.scan_time
    thr = report.threshold
    acc = MotAccumulator(thr)
    first_seen: dict[int, int] = {}  # track -> first frame (confirmed)
    last_seen: dict[int, int] = {}
    track_pos: dict[int, list] = {}  # track -> [(frame, position)]
    person_pos: dict[int, dict] = {}  # person -> {frame: centre}
    near_det: dict[int, dict] = {}  # person -> {frame: bool detection within 0.5 m}
    matched_prev: dict = {}  # object -> hypothesis matched in the previous frame
    hyp_obj_prev: dict = {}  # hypothesis -> object in the previous frame
    sw, frag, fp, miss = Counter(), Counter(), Counter(), Counter()
    events = []
    frames = list(_frames(report))
    acc_prev_m: dict = {}
    acc_prev_last: dict = {}
    # Track lifetimes and static tracks first (for the FP classes).
    for f, (_, _, _, _, all_ids, all_pos, _) in enumerate(frames):
        for i, p in zip(all_ids.tolist(), all_pos, strict=True):
            first_seen.setdefault(i, f)
            last_seen[i] = f
            track_pos.setdefault(i, []).append((f, p))
    spread = {i: float(np.max(np.hypot(*(np.array([q for _, q in v]) - v[0][1]).T)))
              for i, v in track_pos.items()}  # fmt: skip
    pos_at = {i: dict(v) for i, v in track_pos.items()}

    def end_cause(person: int, old: int, f: int) -> str:
        end = last_seen[old]
        window = range(max(end - 4, 0), end + 1)
        gone = sum(1 for k in window if not near_det.get(person, {}).get(k, True))
        if gone >= miss_frames:
            return "missed"
        c = person_pos.get(person, {}).get(end)
        if c is not None and math.hypot(*(pos_at[old][end] - c)) > lag:
            return "lagged"
        return "gated"

    for f, (oid, oc, hid, hp, _, _, det) in enumerate(frames):
        for o, c in zip(oid.tolist(), oc, strict=True):
            person_pos.setdefault(o, {})[f] = c
            near = det.size and np.min(np.hypot(*(det - c).T)) <= 0.5
            near_det.setdefault(o, {})[f] = bool(near)
        acc.update(oid, oc, hid, hp)
        now = {o: acc._m[o] for o in oid.tolist() if acc._last_match.get(o) == f}
        hyp_obj = {h: o for o, h in now.items()}
        all_alive = set(frames[f][4].tolist())
        for o, h in now.items():
            old = acc_prev_m.get(o)
            if old is None or old == h:
                continue
            gap = f - acc_prev_last.get(o, f)
            if old in hyp_obj:
                cause = "swap"
                other = hyp_obj[old]
                sep = math.hypot(*(person_pos[o][f] - person_pos[other][f]))
            elif old not in all_alive:
                sep = math.nan
                born = first_seen[h]
                if (f - born) * dt <= young:
                    cause = "rebirth/" + end_cause(o, old, f)
                elif h in hyp_obj_prev and hyp_obj_prev[h] != o:
                    cause = "steal"
                else:
                    cause = "duplicate"
            else:
                sep = math.nan
                p = pos_at[old][f]
                others = [q for k, q in person_pos.items() if k != o and f in q]
                if others and min(math.hypot(*(p - q[f])) for q in others) <= thr:
                    cause = "drift/to_person"
                elif math.hypot(*(p - person_pos[o][f])) <= 2.0:
                    cause = "drift/lagging"
                else:
                    cause = "drift/to_clutter"
            _count(sw, cause)
            events.append({"frame": f, "time": f * dt, "person": o, "old": old, "new": h,
                           "cause": cause, "gap": gap, "separation": sep})  # fmt: skip
        # Fragmentations: matched last frame, unmatched now, still an object.
        for o, h in matched_prev.items():
            if o in now or o not in set(oid.tolist()):
                continue
            if h not in all_alive:
                cause = "old_dead/" + end_cause(o, h, f)
            elif h in hyp_obj:
                cause = "old_taken"
            else:
                cause = "old_drift"
            _count(frag, cause)
        # False positives and misses.
        matched_pos = [hp[k] for k, h in enumerate(hid.tolist()) if h in hyp_obj]
        for k, h in enumerate(hid.tolist()):
            if h in hyp_obj:
                continue
            if spread[h] <= 0.3:
                fp["static"] += 1
            elif matched_pos and min(math.hypot(*(hp[k] - q)) for q in matched_pos) <= 1.0:
                fp["duplicate"] += 1
            else:
                fp["other"] += 1
        for o in oid.tolist():
            if o not in now:
                miss["undetected" if not near_det[o][f] else "untracked"] += 1
        matched_prev = dict(now)
        hyp_obj_prev = hyp_obj
        acc_prev_m = dict(acc._m)
        acc_prev_last = dict(acc._last_match)
    return {"switches": sw, "fragmentations": frag, "false_positives": fp, "misses": miss,
            "events": events, "metrics": acc.metrics()}  # fmt: skip


def format_errors(result: dict) -> str:
    """The counts of `classify_errors` as text lines."""
    lines = []
    m = result["metrics"]
    lines.append(f"MOTA {m.mota:.3f} MOTP {m.motp:.3f} switches {m.num_switches} "
                 f"frag {m.num_fragmentations} FP {m.num_false_positives} "
                 f"miss {m.num_misses} objects {m.num_objects}")  # fmt: skip
    for key in ("switches", "fragmentations", "false_positives", "misses"):
        c = result[key]
        lines.append(f"  {key}: " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
    seps = [e["separation"] for e in result["events"] if e["cause"] == "swap"]
    if seps:
        lines.append(f"  swap separations m: median {np.median(seps):.2f}, "
                     f"quartiles {np.percentile(seps, 25):.2f}-{np.percentile(seps, 75):.2f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--duration", type=float, default=90.0)
    ap.add_argument("--noise", type=float, default=0.0, help="0: none, 1: default")
    args = ap.parse_args(argv)
    f = args.noise
    noise = "none" if f == 0 else "default" if f == 1 else scaled_noise(
        lidar_preset(TRACKING_SCENARIO.sensor), f)
    for s in args.seeds:
        scen = TRACKING_SCENARIO.replace(duration=args.duration, seed=s, crowd=hall_crowd(10),
                                         noise=noise)
        rep = score_scenario(scen)
        print(f"seed {s}, {args.duration:g} s, noise x{args.noise:g}")
        print(format_errors(classify_errors(rep)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
