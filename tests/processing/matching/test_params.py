import math

import pytest

from processing.matching import ICPParams, PLICPParams


@pytest.mark.parametrize("cls", [ICPParams, PLICPParams])
def test_defaults_are_valid_and_frozen(cls):
    p = cls()
    with pytest.raises(AttributeError):
        p.max_iterations = 3
    assert p.trim_fraction == 1.0 and p.range_sigma > 0


@pytest.mark.parametrize("cls", [ICPParams, PLICPParams])
@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"max_iterations": 0}, ValueError, "max_iterations must be >= 1"),
        ({"max_iterations": 2.5}, TypeError, "max_iterations must be an int"),
        ({"max_iterations": True}, TypeError, "max_iterations must be an int"),
        ({"min_correspondences": 2}, ValueError, "min_correspondences must be >= 3"),
        ({"normal_window": 0}, ValueError, "normal_window must be >= 1"),
        ({"epsilon_xy": -1e-3}, ValueError, "epsilon_xy must be in"),
        ({"epsilon_theta": math.nan}, ValueError, "epsilon_theta must be finite"),
        ({"max_correspondence_distance": 0.0}, ValueError, "max_correspondence_distance"),
        ({"min_correspondence_distance": math.inf}, ValueError, "min_correspondence_distance"),
        ({"min_correspondence_distance": 3.0}, ValueError, "must be <= max_correspondence"),
        ({"gate_factor": 0.0}, ValueError, "gate_factor must be in"),
        ({"trim_fraction": 0.0}, ValueError, "trim_fraction must be in"),
        ({"trim_fraction": 1.5}, ValueError, "trim_fraction must be in"),
        ({"range_sigma": 0.0}, ValueError, "range_sigma must be in"),
        ({"range_sigma": "1cm"}, TypeError, "range_sigma must be a real number"),
        ({"degeneracy_threshold": 1.0}, ValueError, "degeneracy_threshold must be in"),
        ({"unobservable_variance": -1.0}, ValueError, "unobservable_variance must be in"),
        ({"breakpoint_angle": math.pi / 2}, ValueError, "breakpoint_angle must be in"),
        ({"corner_angle": 0.0}, ValueError, "corner_angle must be in"),
    ],
)
def test_validation(cls, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        cls(**kwargs)


def test_infinite_gate_allowed_and_ints_become_floats():
    p = PLICPParams(max_correspondence_distance=math.inf, gate_factor=math.inf, epsilon_xy=0)
    assert math.isinf(p.max_correspondence_distance)
    assert isinstance(p.epsilon_xy, float)


def test_icp_accelerate_flag_is_a_bool():
    with pytest.raises(TypeError, match="accelerate must be a bool"):
        ICPParams(accelerate=1)


@pytest.mark.parametrize("cls", [ICPParams, PLICPParams])
@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"restart": 1}, TypeError, "restart must be a bool"),
        ({"restart_degenerate": None}, TypeError, "restart_degenerate must be a bool"),
        ({"restart_moved": 0.0}, ValueError, "restart_moved must be in"),
        ({"restart_sigmas": -1.0}, ValueError, "restart_sigmas must be in"),
        ({"restart_translation": math.inf}, ValueError, "restart_translation must be finite"),
        ({"restart_rotation": 4.0}, ValueError, "restart_rotation must be in"),
        ({"restart_truncation": 0.0}, ValueError, "restart_truncation must be in"),
    ],
)
def test_restart_validation(cls, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        cls(**kwargs)


def test_restart_defaults():
    for p in (ICPParams(), PLICPParams()):
        assert p.restart and p.restart_moved == 1.0 and math.isinf(p.restart_sigmas)
        assert (p.restart_translation, p.restart_rotation) == (1.0, 0.1)  # CSM's dt, dtheta
    assert ICPParams().restart_degenerate and not PLICPParams().restart_degenerate


@pytest.mark.parametrize(
    ("cls", "kwargs", "exc", "match"),
    [
        (ICPParams, {"segments": "yes"}, TypeError, "segments must be a bool"),
        (PLICPParams, {"line_fit": 0}, TypeError, "line_fit must be a bool"),
        (PLICPParams, {"line_window": 0}, ValueError, "line_window must be >= 1"),
        (PLICPParams, {"line_span": 0.0}, ValueError, "line_span must be in"),
    ],
)
def test_matcher_specific_validation(cls, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        cls(**kwargs)
