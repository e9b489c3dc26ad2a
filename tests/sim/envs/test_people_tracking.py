"""scanbench/PeopleTracking-v0: per-frame CLEAR MOT rewards and the episode's figures."""

import gymnasium as gym
import numpy as np
import pytest

import sim.envs  # noqa: F401
import worlds
from sim.envs.people_tracking import TrackingRewards

PT = "scanbench/PeopleTracking-v0"


def make(**kwargs):
    return gym.make(PT, **{"crowd": 8, "slots": 16, **kwargs})


class Oracle:
    """Reports the truth, each person always in the same slot."""

    def __init__(self, slots):
        self.slots = slots
        self.of = {}

    def action(self, env, swap=False):
        ids, xy = env.unwrapped.frame_truth
        a = np.zeros((self.slots, 3), np.float32)
        for pid, p in zip(ids.tolist(), xy, strict=True):
            slot = self.of.setdefault(pid, len(self.of) % self.slots)
            a[slot] = (p[0], p[1], 1.0)
        if swap:
            first, second = (self.of[pid] for pid in ids[:2].tolist())
            a[[first, second]] = a[[second, first]]
        return a


def run_until_people(env, n=2, limit=200):
    oracle = Oracle(env.unwrapped.slots)
    for _ in range(limit):
        if env.unwrapped.frame_truth[0].size >= n:
            return oracle
        env.step(oracle.action(env))
    raise AssertionError("nobody came into view")


def test_perfect_tracks_score_one_per_person():
    env = make(max_steps=40)
    env.reset(seed=0)
    oracle = Oracle(16)
    total = 0
    for _ in range(40):
        objects = env.unwrapped.frame_truth[0].size
        _, reward, _, _, info = env.step(oracle.action(env))
        assert info["objects"] == objects
        assert (info["matches"], info["misses"], info["false_positives"],
                info["switches"]) == (objects, 0, 0, 0)
        assert reward == objects
        total += objects
    assert total > 0
    assert info["mot"]["mota"] == 1.0 and info["mot"]["idf1"] == 1.0
    assert info["mot"]["num_objects"] == total


def test_no_tracks_score_minus_one_per_person():
    env = make()
    env.reset(seed=1)
    run_until_people(env, 1)
    objects = env.unwrapped.frame_truth[0].size
    _, reward, _, _, info = env.step(np.zeros((16, 3)))
    assert info["misses"] == objects and reward == -objects


def test_swapped_slots_are_switches_and_stray_tracks_false_positives():
    env = make(rewards=TrackingRewards(switch=3.0))
    env.reset(seed=2)
    oracle = run_until_people(env, 2)
    env.step(oracle.action(env))  # establish the correspondences
    ids = env.unwrapped.frame_truth[0]
    if ids.size < 2 or any(pid not in oracle.of for pid in ids[:2].tolist()):
        env.step(oracle.action(env))
    a = oracle.action(env, swap=True)
    objects = env.unwrapped.frame_truth[0].size
    free = next(s for s in range(16) if a[s, 2] == 0)
    a[free] = (25.0, 25.0, 1.0)  # nobody there
    _, reward, _, _, info = env.step(a)
    assert info["switches"] == 2 and info["false_positives"] == 1
    assert info["matches"] == objects - 2
    assert reward == pytest.approx(info["matches"] - 3.0 * 2 - 1)


def test_ground_truth_is_in_the_sensor_frame():
    env = make(min_visible_beams=0)
    env.reset(seed=3)
    ids, xy = env.unwrapped.frame_truth
    state = env.unwrapped.people_state
    world = env.unwrapped.sensor_pose.transform(xy)
    for pid, p in zip(ids.tolist(), world, strict=True):
        np.testing.assert_allclose(p, state.centre[state.row(pid)], atol=1e-9)
    assert ids.size == len(state)  # everybody within range_max counts


def test_reset_info_gives_the_sensor_pose():
    env = make(world="hall")
    obs, info = env.reset(seed=0)
    start = worlds.load("hall").robot.start  # the hall's sensor mount is the identity
    np.testing.assert_allclose(info["sensor_pose"], [start.x, start.y, start.theta])
    assert sorted(obs) == ["scan", "scan_valid"]


@pytest.mark.parametrize(("action", "match"), [
    (np.zeros((15, 3)), r"action must have shape \(16, 3\)"),
    (np.full((16, 3), np.nan), "action must be finite"),
])
def test_bad_actions_are_refused(action, match):
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"slots": 0}, "slots must be >= 1"),
    ({"match_distance": 0.0}, "match_distance must be finite and > 0"),
    ({"min_visible_beams": -1}, "min_visible_beams must be >= 0"),
])
def test_bad_options_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make(**kwargs)
