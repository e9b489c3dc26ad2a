"""People tracking with a laser: background model, clusters, legs, pairs, tracks, paths.

The stages, each usable on its own and all together in `StationaryPipeline`:

* `BackgroundModel` (per-beam histogram of ranges, Gaussian or robust fit, gliding update)
  or, for a moving sensor, `MapStaticMask` (readings explained by a map);
* `cluster_scan` (grouping by the ``maxdist`` rule of line extraction);
* `detect_legs` (clusters of leg size and point count; centre from a circle fit);
* `pair_legs` (two legs or one into person detections);
* `PeopleTracker` (constant-velocity Kalman filters, chi-square gating, Hungarian
  assignment, M-of-N confirmation, two leg sub-states per person), with `line_of_sight`
  (is the scan seeing through a track, or is it occluded?), and `ParticleTracker` (the same
  with a particle filter per person);
* `learn_movement_graph` (the graph of paths people walk, with turning probabilities).
"""

from processing.people.background import BackgroundModel, BackgroundParams
from processing.people.legs import LegDetections, LegParams, detect_legs
from processing.people.map_mask import MapStaticMask
from processing.people.movement_graph import (
    GraphParams,
    GraphScore,
    MovementGraph,
    learn_movement_graph,
    score_movement_graph,
)
from processing.people.pairing import PairingParams, PersonDetections, pair_legs
from processing.people.particle import ParticleTracker
from processing.people.pipeline import PipelineOutput, PipelineParams, StationaryPipeline
from processing.people.segmentation import Clusters, cluster_scan, group_consecutive
from processing.people.sight import OCCLUDED, SEEN_THROUGH, UNKNOWN, line_of_sight
from processing.people.tracker import PeopleTracker, Track, TrackerParams

__all__ = [
    "OCCLUDED",
    "SEEN_THROUGH",
    "UNKNOWN",
    "BackgroundModel",
    "BackgroundParams",
    "Clusters",
    "GraphParams",
    "GraphScore",
    "LegDetections",
    "LegParams",
    "MapStaticMask",
    "MovementGraph",
    "PairingParams",
    "ParticleTracker",
    "PeopleTracker",
    "PersonDetections",
    "PipelineOutput",
    "PipelineParams",
    "StationaryPipeline",
    "Track",
    "TrackerParams",
    "cluster_scan",
    "detect_legs",
    "group_consecutive",
    "learn_movement_graph",
    "line_of_sight",
    "pair_legs",
    "score_movement_graph",
]
