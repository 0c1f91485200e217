"""Tests of agents.robot_pictures: the robots' close-ups and their table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pygame")

from agents import robot_pictures
from omni_gym.envs import drawing
from omni_gym.envs.drawing import ArenaView
from omni_gym.envs.render import Renderer, import_pygame
from omni_gym.model.catalog import ROBOT_NAMES, robot_design
from omni_gym.sim.params import PhysicsParams


def picture_view(side_px: int, half_size_m: float) -> ArenaView:
    """The world → pixel map of a close-up: the renderer's arena view, moved to (0, 0)."""
    r = Renderer("rgb_array", size=(2 * side_px, side_px))
    view = r.arena_view(half_size_m)
    r.close()
    assert view.side == side_px
    return ArenaView(0, 0, view.side, view.margin, view.half_size_m)


def test_the_program_writes_a_picture_per_robot_and_the_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert robot_pictures.main(["--out", str(tmp_path), "--size", "200"]) == 0
    printed = capsys.readouterr().out
    pg = import_pygame()
    images = {}
    for name in ROBOT_NAMES:
        surface = pg.image.load(str(tmp_path / f"{name}.png"))
        assert surface.get_size() == (200, 200)
        images[name] = np.transpose(pg.surfarray.array3d(surface), (1, 0, 2))
        assert f"![{name}]({(tmp_path / f'{name}.png').as_posix()})" in printed
    table = (tmp_path / "robots.md").read_text(encoding="utf-8")
    rows = [line for line in table.splitlines() if line.startswith("| `")]
    assert [row.split("|")[1].strip() for row in rows] == [f"`{n}`" for n in ROBOT_NAMES]
    assert all(f"![{n}]({n}.png)" in row for n, row in zip(ROBOT_NAMES, rows, strict=True))
    # the pictures share one scale: at body (−0.27, 0.05), heading up, only the box is chassis
    view = picture_view(200, robot_pictures.picture_half_size_m())
    u, v = view.point(-0.05, -0.27)
    for name, image in images.items():
        expected = drawing.CHASSIS if name == "mecanum4" else drawing.FLOOR
        assert tuple(image[v, u]) == expected, name
    assert np.any(images["paper3"] != images["omni4"])


def test_the_close_up_crops_the_arena_with_the_robot_at_its_centre() -> None:
    half = 0.5
    image = robot_pictures.close_up("paper3", half, side_px=240)
    assert image.shape == (240, 240, 3) and image.dtype == np.uint8
    view = picture_view(240, half)
    u, v = view.point(0.0, 0.0)
    assert tuple(image[v, u]) == drawing.OUTLINE  # the heading line starts at the centre
    u, v = view.point(0.0, 0.15)  # heading up: the heading line, not the chassis
    assert tuple(image[v, u]) == drawing.OUTLINE
    u, v = view.point(0.15, 0.0)
    assert tuple(image[v, u]) == drawing.CHASSIS
    u, v = view.point(0.0, -0.2)  # body (−0.2, 0): between the rear wheels, chassis
    assert tuple(image[v, u]) == drawing.CHASSIS


def test_table_cells_are_read_from_the_design_and_the_physics() -> None:
    design = robot_design(
        {
            "name": "test6",
            "wheels": [
                {
                    "position_m": [sx * 0.3, sy * 0.2],
                    "drive_direction": [1.0, 0.0],
                    "radius_m": 0.07,
                    "roller_angle_deg": 30 * sx * sy,
                }
                for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1))
            ],
            "wheel_speed_limit_rad_s": 7.5,
        }
    )
    params = PhysicsParams(mass_kg=13.0, chassis_box_m=(0.35, 0.25), motor_torque_limit_nm=0.9)
    row = robot_pictures.table_row(design, params, "pics/test6.png")
    assert row == (
        "`test6`",
        "4 mecanum 30°",
        "l_x = 0.3 m, l_y = 0.2 m, ρ = 0.07 m",
        "box 0.7 × 0.5 m",
        "13 kg",
        "7.5 rad/s",
        "0.9 N·m",
        "![test6](pics/test6.png)",
    )
    assert len(row) == len(robot_pictures.COLUMNS)


def test_geometry_names_b_for_equal_distances_and_the_reach_otherwise() -> None:
    omni4 = robot_design("omni4").robot
    assert robot_pictures.geometry(omni4) == "b = 0.2 m, ρ = 0.05 m"
    mixed = robot_design(
        {
            "wheels": [
                {"position_m": [0.3, 0.0], "drive_direction": [0, 1], "radius_m": 0.05},
                {"position_m": [-0.1, 0.2], "drive_direction": [-1, 0], "radius_m": 0.06},
                {"position_m": [-0.1, -0.2], "drive_direction": [1, 0], "radius_m": 0.05},
            ]
        }
    ).robot
    assert robot_pictures.geometry(mixed) == "reach 0.3 m, ρ = 0.05 / 0.06 m"
    assert robot_pictures.wheel_kinds(mixed) == "3 omni"


def test_a_too_small_size_is_refused(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert robot_pictures.main(["--out", str(tmp_path), "--size", "50"]) == 2
    assert "--size must be at least 120 pixels, got 50" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
