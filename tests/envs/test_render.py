"""Tests of omni_gym.envs.render on synthetic scenes, and of the envs' rendering of theirs."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pygame")

from gymnasium.error import DependencyNotInstalled

from omni_gym.envs import drawing, painting
from omni_gym.envs.drawing import speed_colour
from omni_gym.envs.render import Renderer
from omni_gym.envs.scene import REQUIRED_SCENE_KEYS, History, SceneFrame

REPO = Path(__file__).resolve().parents[2]
LIMIT = 8.7
ALPHAS = np.array([0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0])


def omni_wheels(positions: np.ndarray, radius: float = 0.05) -> dict[str, Any]:
    """Scene keys of omni wheels at ``positions`` driving tangentially, as the paper's do."""
    alpha = np.arctan2(positions[:, 1], positions[:, 0])
    return {
        "wheel_positions": positions,
        "wheel_directions": np.stack([np.sin(alpha), -np.cos(alpha)], axis=1),
        "roller_directions": np.stack([np.cos(alpha), np.sin(alpha)], axis=1),
        "wheel_radii": np.full(len(positions), radius),
    }


def make_scene(**overrides: Any) -> dict[str, Any]:
    """A paper-like scene: three wheels at 0°, 120°, 240°, b = 0.2 m, a circle reference."""
    s = np.linspace(0.0, 2.0 * math.pi, 200)
    scene: dict[str, Any] = {
        "pose": (0.0, 0.0, 0.0),
        "ref_pose": (1.0, 0.0, math.pi / 2),
        "ref_path": np.stack([np.cos(s), np.sin(s)], axis=1),
        **omni_wheels(0.2 * np.stack([np.cos(ALPHAS), np.sin(ALPHAS)], axis=1)),
        "wheel_measured": np.zeros(3),
        "wheel_cmd": None,
        "wheel_limit": LIMIT,
        "chassis_radius_m": 0.25,
        "arena_half_size_m": 3.0,
        "t": 0.0,
        "e_pos": 0.0,
        "e_heading": 0.0,
        "clipped": False,
        "mode": "direct",
        "step": 0,
    }
    scene.update(overrides)
    return scene


def draw_once(scene: dict[str, Any], size: tuple[int, int] = (800, 600)) -> np.ndarray:
    r = Renderer("rgb_array", size=size)
    try:
        frame = r.draw(scene)
    finally:
        r.close()
    assert frame is not None
    return frame


def subprocess_env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    env.update(extra)
    return env


def arena_side(r: Renderer) -> int:
    return r.arena_view(3.0).side


# ------------------------------------------------------------------ construction and imports
@pytest.mark.parametrize("mode", ["rgb", "ansi", "", "Human"])
def test_unknown_mode_raises_value_error(mode: str) -> None:
    with pytest.raises(ValueError, match="unknown render_mode"):
        Renderer(mode)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"fps": 0}, "fps must be positive, got 0"),
        ({"size": (10, 10)}, r"size must be at least \(160, 120\) pixels, got \(10, 10\)"),
        ({"history_len": 1}, "history_len must be at least 2, got 1"),
    ],
    ids=["fps", "size", "history"],
)
def test_bad_arguments_raise_value_error(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Renderer("rgb_array", **kwargs)


def test_importing_render_does_not_import_pygame() -> None:
    code = "import omni_gym.envs.render, sys; assert 'pygame' not in sys.modules, 'pygame imported'"
    result = subprocess.run(
        [sys.executable, "-c", code], env=subprocess_env(), capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr


def test_the_geometry_scene_and_painting_modules_do_not_import_pygame() -> None:
    code = (
        "import omni_gym.envs.drawing, omni_gym.envs.scene, omni_gym.envs.painting, sys\n"
        "assert 'pygame' not in sys.modules, 'pygame imported'"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], env=subprocess_env(), capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("size", [(160, 120), (800, 600), (641, 480), (1920, 1080), (400, 900)])
def test_layout_keeps_every_part_inside_the_frame_and_off_the_arena(size: tuple[int, int]) -> None:
    width, height = size
    for line_h, labels in ((None, False), (18, True)):
        lay = drawing.Layout.fit(width, height, line_h, labels)
        plots = (lay.plot_epos, lay.plot_ehead, lay.plot_wheels, lay.plot_bars)
        for r in (lay.arena, lay.panel, lay.flag, *plots):
            assert r.x >= 0 and r.x + r.w <= width and r.y >= 0 and r.w > 0 and r.h > 0, r
        for r in (lay.flag, *plots):
            assert r.x >= lay.arena.x + lay.arena.w, r  # the panel is right of the arena
        tops = [r.y for r in plots]
        assert tops == sorted(tops)  # the plots are stacked top to bottom


def test_a_bad_reference_path_is_refused_before_the_history_changes() -> None:
    r = Renderer("rgb_array")
    r.draw(make_scene(step=0))
    with pytest.raises(ValueError, match="reshape"):
        r.draw(make_scene(step=1, ref_path=np.zeros(3)))
    assert r.history_length == 1
    r.close()


def test_missing_pygame_raises_dependency_not_installed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pygame", None)  # makes `import pygame` raise ImportError
    with pytest.raises(DependencyNotInstalled, match=r"omni_gym\[render\]"):
        Renderer("rgb_array")


# ------------------------------------------------------------------ frames
@pytest.mark.parametrize("size", [(800, 600), (400, 300), (641, 480)])
def test_rgb_array_frame_has_shape_height_width_3_uint8(size: tuple[int, int]) -> None:
    frame = draw_once(make_scene(), size=size)
    assert frame.shape == (size[1], size[0], 3)
    assert frame.dtype == np.uint8
    assert frame.flags["C_CONTIGUOUS"]
    assert frame.std() > 0  # not a blank surface


def test_frame_is_a_copy_not_a_view_of_the_surface() -> None:
    r = Renderer("rgb_array")
    first = r.draw(make_scene())
    assert first is not None
    kept = first.copy()
    first[...] = 0  # writing into the returned frame must not touch the renderer
    second = r.draw(make_scene())
    r.close()
    assert second is not None
    np.testing.assert_array_equal(kept, second)


def test_a_new_reference_path_of_the_same_shape_is_redrawn() -> None:
    """The static layer (floor, walls, reference path) is cached by the path's values, not its
    shape: another circle of as many points is drawn, as a fresh renderer draws it."""
    s = np.linspace(0.0, 2.0 * math.pi, 200)
    small = make_scene()
    large = make_scene(ref_path=2.0 * np.stack([np.cos(s), np.sin(s)], axis=1))
    r = Renderer("rgb_array")
    try:
        first, second = r.draw(small), r.draw(large)  # the same step: one history sample
    finally:
        r.close()
    assert first is not None and second is not None
    assert np.any(first != second)
    np.testing.assert_array_equal(second, draw_once(large))


def test_frame_changes_when_the_pose_moves() -> None:
    r = Renderer("rgb_array")
    view = r.arena_view(3.0)
    side = view.side
    r.close()
    a = draw_once(make_scene(pose=(0.0, 0.0, 0.0)))
    b = draw_once(make_scene(pose=(-1.5, -1.5, 1.0)))
    assert np.any(a[:, :side] != b[:, :side])
    # the chassis left the origin: a point inside the old chassis (off the heading line) is floor
    u, v = view.point(0.05, 0.12)
    assert tuple(a[v, u]) == drawing.CHASSIS
    assert tuple(b[v, u]) == drawing.FLOOR


def test_heading_line_follows_phi() -> None:
    r = Renderer("rgb_array")
    view = r.arena_view(3.0)
    r.close()
    up = draw_once(make_scene(pose=(0.0, 0.0, math.pi / 2)))
    u, v = view.point(0.0, 0.15)  # on the heading line when φ = π/2, on the chassis when φ = 0
    assert tuple(up[v, u]) == drawing.OUTLINE
    right = draw_once(make_scene(pose=(0.0, 0.0, 0.0)))
    assert tuple(right[v, u]) == drawing.CHASSIS


def test_speed_colour_goes_green_yellow_red() -> None:
    assert speed_colour(0.0) == drawing.GREEN
    assert speed_colour(0.5) == drawing.YELLOW
    assert speed_colour(1.0) == drawing.RED
    assert speed_colour(3.0) == drawing.RED
    assert speed_colour(-1.0) == drawing.GREEN
    assert speed_colour(float("nan")) == drawing.RED
    reds = [speed_colour(x)[0] - speed_colour(x)[1] for x in np.linspace(0.0, 1.0, 11)]
    assert reds == sorted(reds)  # monotonically redder


def wheel_pixels(
    frame: np.ndarray, r: Renderer, scene: dict[str, Any], along: Any, across: Any
) -> list[tuple[int, int, int]]:
    """Pixels at each wheel centre + along·d_i + across·n_i (world frame, metres; per wheel or
    one for all), with ``d_i`` the scene's drive direction turned by φ, ``n_i`` = R(90°) d_i."""
    view = r.arena_view(scene["arena_half_size_m"])
    x, y, phi = scene["pose"]
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    n_wheels = len(scene["wheel_positions"])
    alongs = np.broadcast_to(np.asarray(along, dtype=float), (n_wheels,))
    acrosses = np.broadcast_to(np.asarray(across, dtype=float), (n_wheels,))
    out = []
    for p, d_body, a, c in zip(
        scene["wheel_positions"], scene["wheel_directions"], alongs, acrosses, strict=True
    ):
        d = rot @ np.asarray(d_body)
        n = np.array([-d[1], d[0]])
        q = np.array([x, y]) + rot @ p + a * d + c * n
        u, v = view.point(float(q[0]), float(q[1]))
        colour = frame[v, u]
        out.append((int(colour[0]), int(colour[1]), int(colour[2])))
    return out


@pytest.mark.parametrize("phi", [0.0, 0.7, -2.0])
def test_wheel_colour_at_the_limit_differs_from_rest(phi: float) -> None:
    r = Renderer("rgb_array")
    rest = make_scene(pose=(0.3, -0.2, phi), wheel_measured=np.zeros(3))
    at_limit = make_scene(
        pose=(0.3, -0.2, phi), wheel_measured=np.array([LIMIT, -LIMIT, LIMIT]), step=1
    )
    f_rest = r.draw(rest)
    f_limit = r.draw(at_limit)
    assert f_rest is not None and f_limit is not None
    assert wheel_pixels(f_rest, r, rest, 0.0, 0.0) == [drawing.GREEN] * 3
    assert wheel_pixels(f_limit, r, at_limit, 0.0, 0.0) == [drawing.RED] * 3
    r.close()


def test_wheel_colour_uses_measured_not_commanded_speed() -> None:
    r = Renderer("rgb_array")
    scene = make_scene(wheel_measured=np.full(3, 0.5 * LIMIT), wheel_cmd=np.full(3, 3 * LIMIT))
    frame = r.draw(scene)
    assert frame is not None
    assert wheel_pixels(frame, r, scene, 0.0, 0.0) == [drawing.YELLOW] * 3
    r.close()


def test_wheels_extend_their_radius_along_the_drive_direction() -> None:
    """Each wheel is ±ρ_i along d_i and ±0.4·ρ_i across it, whatever its drive direction."""
    r = Renderer("rgb_array")
    radii = np.array([0.06, 0.1, 0.14])
    wheels = omni_wheels(0.35 * np.stack([np.cos(ALPHAS), np.sin(ALPHAS)], axis=1))
    turn = np.array([[0.0, -1.0], [1.0, 0.0]])  # wheel 1 drives radially instead
    wheels["wheel_directions"][1] = turn @ wheels["wheel_directions"][1]
    wheels["roller_directions"][1] = turn @ wheels["roller_directions"][1]
    scene = make_scene(
        pose=(0.2, 0.1, 0.4),
        **{**wheels, "wheel_radii": radii},
        chassis_radius_m=0.5,
        arena_half_size_m=2.0,
        wheel_measured=np.full(3, LIMIT),
    )
    frame = r.draw(scene)
    assert frame is not None
    # between the roller lines (at ±0.25 ρ and ±0.75 ρ), inside the tyre
    assert wheel_pixels(frame, r, scene, 0.5 * radii, 0.0) == [drawing.RED] * 3
    assert wheel_pixels(frame, r, scene, -0.5 * radii, 0.2 * radii) == [drawing.RED] * 3
    assert drawing.RED not in wheel_pixels(frame, r, scene, 1.3 * radii, 0.0)
    assert drawing.RED not in wheel_pixels(frame, r, scene, -1.3 * radii, 0.0)
    assert drawing.RED not in wheel_pixels(frame, r, scene, 0.5 * radii, 0.6 * radii)
    r.close()


def near(frame: np.ndarray, u: int, v: int, colour: tuple[int, int, int]) -> bool:
    """Whether ``colour`` is among the 3 x 3 pixels around ``(u, v)``."""
    return bool(np.all(frame[v - 1 : v + 2, u - 1 : u + 2] == colour, axis=2).any())


@pytest.mark.parametrize("roller_deg", [90.0, 45.0, -45.0], ids=["omni", "mecanum", "mirrored"])
def test_roller_lines_run_along_the_free_direction_not_the_roller_axis(roller_deg: float) -> None:
    """The lines across a wheel follow ``e_i``; along the roller axis ``a_i = R(−90°) e_i``,
    from the line through a roller station, the tyre shows its speed colour."""
    r = Renderer("rgb_array")
    rho, phi = 0.25, 0.3
    gamma = math.radians(roller_deg)
    d_body = np.array([[math.cos(1.0), math.sin(1.0)]])
    n_body = np.array([[-d_body[0, 1], d_body[0, 0]]])
    e_body = math.cos(gamma) * d_body + math.sin(gamma) * n_body
    scene = make_scene(
        pose=(0.1, 0.0, phi),
        wheel_positions=np.array([[0.3, 0.0]]),
        wheel_directions=d_body,
        roller_directions=e_body,
        wheel_radii=np.array([rho]),
        wheel_measured=np.zeros(1),
        chassis_radius_m=0.2,
        arena_half_size_m=1.0,
    )
    frame = r.draw(scene)
    view = r.arena_view(1.0)
    r.close()
    assert frame is not None
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    d, e = rot @ d_body[0], rot @ e_body[0]
    axis = np.array([e[1], -e[0]])
    base = np.array([0.1, 0.0]) + rot @ np.array([0.3, 0.0]) + 0.25 * rho * d  # a station
    for k in (-0.2, -0.1, 0.1, 0.2):
        assert near(frame, *view.point(*(base + k * rho * e)), drawing.OUTLINE), k
    for k in (0.12, 0.18, 0.24):
        u, v = view.point(*(base + k * rho * axis))
        assert tuple(frame[v, u]) == drawing.GREEN, k


def test_a_box_chassis_is_drawn_rotated_with_the_heading() -> None:
    r = Renderer("rgb_array")
    view = r.arena_view(3.0)
    r.close()
    pose = (0.0, 0.0, math.pi / 2)
    box = draw_once(make_scene(pose=pose, chassis_box_m=(0.3, 0.2)))
    circle = draw_once(make_scene(pose=pose))
    inside = view.point(-0.1, 0.28)  # body (0.28, 0.1): in the box, outside the 0.25 m circle
    beside = view.point(-0.28, 0.1)  # body (0.1, 0.28): outside both (but in the unturned box)
    assert tuple(box[inside[1], inside[0]]) == drawing.CHASSIS
    assert tuple(circle[inside[1], inside[0]]) == drawing.FLOOR
    assert tuple(box[beside[1], beside[0]]) == drawing.FLOOR


def test_clipped_flag_is_drawn_with_and_without_fonts(monkeypatch: pytest.MonkeyPatch) -> None:
    for _ in range(2):
        r = Renderer("rgb_array")
        side = arena_side(r)
        off = r.draw(make_scene(clipped=False))
        on = r.draw(make_scene(clipped=True))
        r.close()
        assert off is not None and on is not None
        # the flag sits at the top of the panel, above the plots (whose clip strip is also red)
        top_on, top_off = on[:60, side:], off[:60, side:]
        assert np.all(top_on == drawing.RED, axis=2).sum() > 200
        assert not np.all(top_off == drawing.RED, axis=2).any()
        monkeypatch.setattr(painting, "load_font", lambda pg, size: None)


# ------------------------------------------------------------------ history
def episode(r: Renderer, steps: int, scale: float = 1.0) -> None:
    for k in range(steps):
        r.draw(
            make_scene(
                step=k,
                t=0.05 * k,
                e_pos=scale * (0.2 + 0.1 * math.sin(k / 3)),
                e_heading=scale * 0.5 * math.cos(k / 5),
                wheel_measured=LIMIT * np.sin(np.array([k, k + 2.0, k + 4.0]) / 4),
                wheel_cmd=2 * LIMIT * np.sin(np.array([k, k + 2.0, k + 4.0]) / 4),
                clipped=k % 3 == 0,
                pose=(0.01 * k, 0.0, 0.0),
            )
        )


def test_reset_clears_the_history() -> None:
    fresh = draw_once(make_scene(step=30))
    r = Renderer("rgb_array")
    episode(r, 30)
    assert r.history_length == 30
    continued = r.draw(make_scene(step=30))
    assert continued is not None
    assert np.any(continued != fresh)  # the history is drawn
    r.reset()
    assert r.history_length == 0
    after_reset = r.draw(make_scene(step=30))
    r.close()
    assert after_reset is not None
    np.testing.assert_array_equal(after_reset, fresh)


def test_history_is_capped_at_history_len() -> None:
    r = Renderer("rgb_array", history_len=25)
    episode(r, 60)
    assert r.history_length == 25
    r.close()


def test_a_full_history_drops_its_oldest_sample_and_keeps_the_order() -> None:
    history = History(capacity=4, trail_capacity=3)
    for k in range(7):
        history.record(SceneFrame.parse(make_scene(step=k, e_pos=float(k), pose=(0.1 * k, 0, 0))))
    assert history.count == 4 and history.trail_count == 3
    np.testing.assert_array_equal(history.e_pos, [3.0, 4.0, 5.0, 6.0])
    np.testing.assert_allclose(history.trail[:, 0], [0.4, 0.5, 0.6])


def test_redrawing_a_step_replaces_its_sample_and_an_earlier_step_restarts() -> None:
    r = Renderer("rgb_array")
    episode(r, 10)
    r.draw(make_scene(step=9))
    assert r.history_length == 10
    r.draw(make_scene(step=0))  # a new episode without reset()
    assert r.history_length == 1
    r.close()


def test_history_restarts_when_the_wheel_count_changes() -> None:
    r = Renderer("rgb_array")
    episode(r, 5)
    four = 0.2 * np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    frame = r.draw(make_scene(step=5, **omni_wheels(four), wheel_measured=np.ones(4)))
    assert frame is not None
    assert r.history_length == 1
    r.close()


# ------------------------------------------------------------------ robustness
class BrokenFont:
    """A font whose every render fails, as an uninitialised pygame font does."""

    def get_linesize(self) -> int:
        return 14

    def render(self, *args: Any) -> Any:
        raise RuntimeError("font not initialised")


@pytest.mark.parametrize("font", [None, BrokenFont()], ids=["no-font", "broken-font"])
def test_draws_without_a_working_font(monkeypatch: pytest.MonkeyPatch, font: Any) -> None:
    monkeypatch.setattr(painting, "load_font", lambda pg, size: font)
    r = Renderer("rgb_array")
    episode(r, 5)
    frame = r.draw(make_scene(step=5, clipped=True))
    r.close()
    assert frame is not None and frame.shape == (600, 800, 3)


def test_a_font_that_breaks_mid_frame_does_not_crash(monkeypatch: pytest.MonkeyPatch) -> None:
    state = {"calls": 0, "fail_after": 10**9}

    class FlakyFont:
        def __init__(self, real: Any) -> None:
            self.real = real

        def get_linesize(self) -> int:
            return int(self.real.get_linesize())

        def render(self, *args: Any) -> Any:
            state["calls"] += 1
            if state["calls"] > state["fail_after"]:
                raise RuntimeError("font not initialised")
            return self.real.render(*args)

    real_load = painting.load_font
    monkeypatch.setattr(painting, "load_font", lambda pg, size: FlakyFont(real_load(pg, size)))
    r = Renderer("rgb_array")
    r.draw(make_scene(clipped=True))  # the static layer and one frame: counts the text calls
    r.close()
    total = state["calls"]
    assert total > 10  # the fake font really was used
    for fail_after in range(total):  # fail at every text call of a first frame in turn
        state.update(calls=0, fail_after=fail_after)
        r = Renderer("rgb_array")
        frame = r.draw(make_scene(clipped=True))
        r.close()
        assert frame is not None and frame.shape == (600, 800, 3)


def test_non_finite_values_do_not_crash() -> None:
    r = Renderer("rgb_array")
    episode(r, 3)
    nan = float("nan")
    frame = r.draw(
        make_scene(
            step=3,
            pose=(nan, 0.0, 0.0),
            ref_pose=(math.inf, 0.0, 0.0),
            e_pos=nan,
            e_heading=math.inf,
            wheel_measured=np.array([nan, 1e12, -math.inf]),
            wheel_cmd=np.array([nan, 1.0, 2.0]),
        )
    )
    frame = r.draw(make_scene(step=4, pose=(1e9, -1e9, 0.0)))
    r.close()
    assert frame is not None and frame.shape == (600, 800, 3)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"pose": (0.0, 0.0)}, "pose"),
        ({"wheel_measured": np.zeros(2)}, "wheel_measured"),
        ({"wheel_cmd": np.zeros(4)}, "wheel_cmd"),
        ({"wheel_positions": np.zeros((3, 3))}, "wheel_positions"),
        ({"wheel_limit": 0.0}, "wheel_limit"),
        ({"arena_half_size_m": -1.0}, "arena_half_size_m"),
        ({"wheel_directions": np.ones((2, 2))}, r"scene\['wheel_directions'\] must be \(3, 2\)"),
        ({"wheel_directions": np.zeros((3, 2))}, r"scene\['wheel_directions'\].*non-zero"),
        ({"roller_directions": np.full((3, 2), np.nan)}, r"scene\['roller_directions'\]"),
        ({"roller_directions": np.ones(3)}, r"scene\['roller_directions'\] must be \(3, 2\)"),
        ({"wheel_radii": np.zeros(3)}, r"scene\['wheel_radii'\] must be positive"),
        ({"wheel_radii": np.full(3, np.inf)}, r"scene\['wheel_radii'\] must be positive"),
        ({"wheel_radii": np.ones(4)}, r"scene\['wheel_radii'\] must have 3 entries"),
        ({"chassis_box_m": (0.3,)}, r"scene\['chassis_box_m'\]"),
        ({"chassis_box_m": (0.3, -0.2)}, r"scene\['chassis_box_m'\]"),
        ({"chassis_box_m": (np.nan, 0.2)}, r"scene\['chassis_box_m'\]"),
        ({"chassis_box_m": ("long", "wide")}, r"scene\['chassis_box_m'\] must be numbers"),
        ({"wheel_radii": "small"}, r"scene\['wheel_radii'\] must be numbers"),
        ({"wheel_positions": np.full((3, 2), np.inf)}, r"scene\['wheel_positions'\].*finite"),
    ],
)
def test_malformed_scene_raises_value_error(overrides: dict[str, Any], match: str) -> None:
    r = Renderer("rgb_array")
    with pytest.raises(ValueError, match=match):
        r.draw(make_scene(**overrides))
    r.close()


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("pose", {"x": 0.0}),
        ("ref_pose", ("north", 0.0, 0.0)),
        ("ref_path", "circle"),
        ("wheel_positions", {"front": (0.2, 0.0)}),
        ("wheel_directions", "tangential"),
        ("wheel_measured", [object()] * 3),
        ("wheel_cmd", {"cmd": 1.0}),
        ("wheel_limit", "fast"),
        ("wheel_limit", [LIMIT, LIMIT]),
        ("chassis_radius_m", None),
        ("arena_half_size_m", "large"),
        ("e_pos", "far"),
        ("e_heading", None),
        ("t", "now"),
        ("step", "first"),
    ],
)
def test_an_entry_that_is_not_numbers_raises_value_error_naming_it(key: str, value: Any) -> None:
    """Every numeric entry is refused with a ValueError naming its key, not numpy's or float()'s
    TypeError or anonymous ValueError."""
    r = Renderer("rgb_array")
    with pytest.raises(ValueError, match=rf"^scene\['{key}'\] must be numbers, got "):
        r.draw(make_scene(**{key: value}))
    assert r.history_length == 0
    r.close()


def test_a_reference_path_of_an_odd_number_of_values_is_refused_naming_it() -> None:
    r = Renderer("rgb_array")
    with pytest.raises(
        ValueError, match=r"^scene\['ref_path'\] must reshape to \(k, 2\), got \(5,\)$"
    ):
        r.draw(make_scene(ref_path=np.zeros(5)))
    r.close()


def test_missing_scene_key_raises_value_error_naming_it() -> None:
    scene = make_scene()
    del scene["ref_path"]
    r = Renderer("rgb_array")
    with pytest.raises(ValueError, match="ref_path"):
        r.draw(scene)
    r.close()


def test_minimal_scene_without_optional_keys_draws() -> None:
    scene = {k: v for k, v in make_scene().items() if k in REQUIRED_SCENE_KEYS}
    frame = draw_once(scene)
    assert frame.shape == (600, 800, 3)


def test_close_is_idempotent_and_draw_after_close_raises() -> None:
    r = Renderer("rgb_array")
    r.close()
    r.close()
    with pytest.raises(RuntimeError, match="close"):
        r.draw(make_scene())


# ------------------------------------------------------------------ human mode
HUMAN_SCRIPT = """
import numpy as np, pygame
from omni_gym.envs.render import Renderer
r = Renderer("human", fps=1000, size=(640, 480))
out = [r.draw({
    "pose": (0.1 * k, 0.0, 0.0), "ref_pose": (0.5, 0.0, 0.0),
    "ref_path": np.array([[0.0, 0.0], [1.0, 1.0]]),
    "wheel_positions": np.array([[0.2, 0.0], [-0.1, 0.17], [-0.1, -0.17]]),
    "wheel_directions": np.array([[0.0, -1.0], [0.87, 0.5], [-0.87, 0.5]]),
    "roller_directions": np.array([[1.0, 0.0], [-0.5, 0.87], [-0.5, -0.87]]),
    "wheel_radii": np.full(3, 0.05), "wheel_measured": np.full(3, 8.7), "wheel_limit": 8.7,
    "chassis_radius_m": 0.25, "arena_half_size_m": 3.0, "step": k,
}) for k in range(3)]
assert out == [None, None, None], out
assert pygame.display.get_surface().get_size() == (640, 480)
r.close()
assert not pygame.display.get_init()
print("ok")
"""


def test_human_mode_with_the_dummy_video_driver() -> None:
    result = subprocess.run(
        [sys.executable, "-c", HUMAN_SCRIPT],
        env=subprocess_env(SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("ok")


def test_human_mode_without_a_video_device_raises_a_clear_error() -> None:
    code = (
        "from omni_gym.envs.render import Renderer\n"
        "try:\n"
        "    Renderer('human')\n"
        "except RuntimeError as exc:\n"
        "    assert 'rgb_array' in str(exc), exc\n"
        "    print('raised')\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        env=subprocess_env(SDL_VIDEODRIVER="no_such_driver"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "raised"


def test_human_mode_draws_into_the_display_surface_headless() -> None:
    """The ``human`` path end to end on SDL's dummy video driver (no screen needed)."""
    code = (
        "import pygame\n"
        "from omni_gym.envs.render import Renderer\n"
        "from tests.envs.test_render import make_scene\n"
        "r = Renderer('human', fps=1000)\n"
        "assert r.draw(make_scene()) is None\n"
        "surface = pygame.display.get_surface()\n"
        "assert surface.get_size() == (800, 600), surface.get_size()\n"
        "colours = {tuple(surface.get_at((x, 300))) for x in range(0, 800, 7)}\n"
        "assert len(colours) > 3, colours  # something was drawn\n"
        "r.close()\n"
        "print('ok')\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=REPO,
        env=subprocess_env(SDL_VIDEODRIVER="dummy"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("ok")


@pytest.mark.skipif(
    not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")), reason="no display"
)
def test_human_mode_opens_a_window() -> None:  # pragma: no cover - needs a display
    r = Renderer("human", fps=1000)
    assert r.draw(make_scene()) is None
    r.close()


# ------------------------------------------------------------------ with the environment
def test_env_rgb_array_render_changes_after_stepping() -> None:
    import gymnasium as gym

    import omni_gym  # noqa: F401  (registers the ids)

    env = gym.make("OmniTrack-v0", render_mode="rgb_array")
    try:
        env.reset(seed=0)
        first = env.render()
        assert isinstance(first, np.ndarray)
        assert first.shape == (600, 800, 3) and first.dtype == np.uint8
        action = np.array([0.5, 0.2, 0.3], dtype=np.float32)
        for _ in range(20):
            env.step(action)
        later = env.render()
        assert isinstance(later, np.ndarray)
        assert np.any(later != first)
    finally:
        env.close()


@pytest.mark.parametrize(
    ("env_id", "mode"),
    [
        ("OmniTrack-v0", "direct"),
        ("OmniTrackSafe-v0", "safe"),
        ("OmniTrackResidual-v0", "residual"),
    ],
)
def test_each_env_renders_its_own_scene_with_its_mode(env_id: str, mode: str) -> None:
    import gymnasium as gym

    import omni_gym  # noqa: F401  (registers the ids)

    single = gym.make(env_id, render_mode="rgb_array")
    batch = gym.make_vec(
        env_id, num_envs=2, vectorization_mode="vector_entry_point", render_mode="rgb_array"
    )
    try:
        single.reset(seed=4)
        batch.reset(seed=4)
        action = np.array([0.5, -0.2, 0.3], dtype=np.float32)
        single.step(action)
        batch.step(np.stack([action, action]))
        frames = (single.render(), batch.render()[0])
        scenes = (single.unwrapped.scene(), batch.unwrapped.scene(0))
    finally:
        single.close()
        batch.close()
    for frame, scene in zip(frames, scenes, strict=True):
        assert scene["mode"] == mode
        renderer = Renderer("rgb_array")
        expected = renderer.draw(scene)  # a first frame, as the env's renderer drew
        renderer.close()
        np.testing.assert_array_equal(frame, expected)


def test_every_named_robot_renders_its_chassis_and_wheels() -> None:
    import gymnasium as gym

    import omni_gym  # noqa: F401  (registers the ids)
    from omni_gym.model.catalog import ROBOT_NAMES

    frames = {}
    for name in ROBOT_NAMES:
        env = gym.make("OmniTrack-v0", robot=name, render_mode="rgb_array")
        try:
            env.reset(seed=0)
            frame = env.render()
            scene = env.unwrapped.scene()
            robot = env.unwrapped.core.true_robot
            params = env.unwrapped.core.physics_params
        finally:
            env.close()
        assert isinstance(frame, np.ndarray)
        assert frame.shape == (600, 800, 3) and frame.dtype == np.uint8
        np.testing.assert_array_equal(scene["wheel_directions"], robot.wheel_directions)
        np.testing.assert_array_equal(scene["roller_directions"], robot.roller_directions)
        np.testing.assert_array_equal(scene["wheel_radii"], robot.wheel_radii)
        assert scene["chassis_box_m"] == params.chassis_box_m
        # the same robot drawn alone at the origin, heading up, in a small arena (a close-up)
        scene.update(
            pose=(0.0, 0.0, math.pi / 2),
            ref_pose=(math.nan, math.nan, math.nan),
            ref_path=np.zeros((0, 2)),
            arena_half_size_m=0.5,
        )
        r = Renderer("rgb_array")
        close_up = r.draw(scene)
        view = r.arena_view(0.5)
        r.close()
        assert close_up is not None
        frames[name] = (frame, close_up, view)
    names = list(frames)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert np.any(frames[a][0] != frames[b][0]), (a, b)
    # body (−0.27, 0.05), heading up: inside mecanum4's 0.58 x 0.38 m box, outside the omni
    # robots' 0.25 m circle
    for name, (_, close_up, view) in frames.items():
        u, v = view.point(-0.05, -0.27)
        expected = drawing.CHASSIS if name == "mecanum4" else drawing.FLOOR
        assert tuple(close_up[v, u]) == expected, name
