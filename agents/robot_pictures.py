"""Pictures and a table of the named robots (the README's "Robots" section).

Example::

    python -m agents.robot_pictures --out docs/robots

For every robot of :data:`omni_gym.model.catalog.ROBOT_NAMES` this renders one ``rgb_array``
frame with the envs' renderer, from the scene of ``OmniTrack-v0`` with that robot, as a
close-up: the robot alone at the origin, heading up (body x up, y left), at rest (green
wheels), in an arena just larger than the largest robot, so that every picture has the same
scale (the grid's spacing is printed in its corner). It writes ``<out>/<name>.png`` (the arena
view cropped from the frame) and ``<out>/robots.md``, a Markdown table of the robots, and
prints the same table with the pictures' paths as given by ``--out`` (paste it into the README
from the repository's root). Every number in the table is read from the robot's
:class:`~omni_gym.model.catalog.RobotDesign`, its :class:`~omni_gym.model.robot.OmniRobot` and
the env's :class:`~omni_gym.sim.params.PhysicsParams`.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import omni_gym  # noqa: F401  (registers the ids)
from agents.cli import CLI_ERRORS, cli_error, positive_int
from omni_gym.envs.config import EnvConfig
from omni_gym.envs.drawing import MIN_SIZE_PX
from omni_gym.envs.render import Renderer, import_pygame
from omni_gym.envs.spec import physics_params
from omni_gym.model.catalog import ROBOT_NAMES, RobotDesign, robot_design
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.params import PhysicsParams
from omni_gym.types import Frame

#: The close-ups' arena: this much larger than the largest robot's bounding radius.
ARENA_PER_BOUNDING_RADIUS = 1.2
#: Columns of the table.
COLUMNS = (
    "robot",
    "wheels",
    "geometry",
    "chassis",
    "mass",
    "q̇_max",
    "torque limit",
    "picture",
)


def env_physics(name: str) -> PhysicsParams:
    """The physics of ``OmniTrack-v0`` with robot ``name`` (its defaults, no overrides)."""
    return physics_params(EnvConfig(robot=name))


def picture_half_size_m(names: Sequence[str] = ROBOT_NAMES) -> float:
    """Half side of the close-ups' arena (m): one scale for every robot's picture."""
    reach = max(env_physics(name).chassis_bounding_radius_m for name in names)
    return ARENA_PER_BOUNDING_RADIUS * reach


def close_up(name: str, half_size_m: float, side_px: int = 300) -> Frame:
    """One ``rgb_array`` picture of robot ``name``, alone at the origin, heading up.

    Args:
        name: A robot of :data:`ROBOT_NAMES`.
        half_size_m: Half side of the arena drawn (m); it must exceed the robot's reach.
        side_px: Side of the square picture in pixels.

    Returns:
        The arena view ``(side_px, side_px, 3)`` (uint8) cropped from the frame.
    """
    env = gym.make("OmniTrack-v0", robot=name, render_mode="rgb_array")
    try:
        env.reset(seed=0)
        scene: dict[str, Any] = env.unwrapped.scene()  # type: ignore[attr-defined]
    finally:
        env.close()
    scene.update(
        pose=(0.0, 0.0, math.pi / 2),
        ref_pose=(math.nan, math.nan, math.nan),  # no reference marker
        ref_path=np.zeros((0, 2)),
        wheel_measured=np.zeros(len(scene["wheel_positions"])),
        arena_half_size_m=half_size_m,
    )
    # twice as wide as high: the layout gives the arena view the full height
    renderer = Renderer("rgb_array", size=(max(2 * side_px, MIN_SIZE_PX[0]), side_px))
    try:
        frame = renderer.draw(scene)
        view = renderer.arena_view(half_size_m)
    finally:
        renderer.close()
    assert frame is not None  # rgb_array mode
    crop: Frame = np.ascontiguousarray(
        frame[view.top : view.top + view.side, view.left : view.left + view.side]
    )
    return crop


def write_png(image: Frame, path: Path) -> None:
    """Write an ``(H, W, 3)`` uint8 image as a PNG (with pygame, the renderer's library)."""
    pg = import_pygame()
    surface = pg.surfarray.make_surface(np.ascontiguousarray(np.transpose(image, (1, 0, 2))))
    pg.image.save(surface, str(path))


def _one_or_all(values: Sequence[float], unit: str) -> str:
    """``0.05 m`` when the values agree, ``0.05 / 0.06 m`` otherwise."""
    distinct = sorted(set(values))
    return " / ".join(f"{v:g}" for v in distinct) + f" {unit}"


def wheel_kinds(robot: OmniRobot) -> str:
    """``3 omni`` or ``4 mecanum 45°``: the count per roller angle, omni when γ = 90°."""
    kinds: dict[str, int] = {}
    for wheel in robot.wheels:
        deg = abs(math.degrees(wheel.roller_angle_rad))
        kind = "omni" if math.isclose(deg, 90.0) else f"mecanum {deg:g}°"
        kinds[kind] = kinds.get(kind, 0) + 1
    return ", ".join(f"{count} {kind}" for kind, count in kinds.items())


def geometry(robot: OmniRobot) -> str:
    """The layout's lengths, and ``ρ``.

    ``l_x, l_y`` (half wheelbase, half track) when the wheels sit on the corners of a rectangle
    all driving the same way (a mecanum base); else ``b`` when every wheel is equally far from
    the centre; else the largest distance of a wheel from the centre.
    """
    p, d = robot.wheel_positions, robot.wheel_directions
    rho = "ρ = " + _one_or_all([float(r) for r in robot.wheel_radii], "m")
    lx, ly = np.abs(p).max(axis=0)
    rectangle = (
        np.allclose(np.abs(p), [lx, ly], rtol=0.0, atol=1e-12)
        and min(lx, ly) > 0.0
        and np.allclose(d, d[0], rtol=0.0, atol=1e-12)
    )
    if rectangle:
        return f"l_x = {float(lx):g} m, l_y = {float(ly):g} m, {rho}"
    distances = np.hypot(p[:, 0], p[:, 1])
    if np.allclose(distances, distances[0], rtol=0.0, atol=1e-12):
        return f"b = {float(distances[0]):g} m, {rho}"
    return f"reach {robot.reach_m:g} m, {rho}"


def chassis(params: PhysicsParams) -> str:
    """``circle r = 0.25 m`` or ``box 0.58 × 0.38 m`` (full sides)."""
    if params.chassis_box_m is None:
        return f"circle, r = {params.chassis_radius_m:g} m"
    a, c = params.chassis_box_m
    return f"box {2.0 * a:g} × {2.0 * c:g} m"


def table_row(design: RobotDesign, params: PhysicsParams, picture: str) -> tuple[str, ...]:
    """The table's cells of one robot (:data:`COLUMNS`), every number from the objects."""
    robot = design.robot
    limit = robot.wheel_speed_limit_rad_s
    return (
        f"`{design.name}`",
        wheel_kinds(robot),
        geometry(robot),
        chassis(params),
        f"{params.mass_kg:g} kg",
        f"{limit:g} rad/s",
        f"{params.motor_torque_limit_nm:.3g} N·m",
        f"![{design.name}]({picture})",
    )


def markdown_table(rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table of :data:`COLUMNS` and ``rows``."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def build_parser() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    p = argparse.ArgumentParser(
        prog="python -m agents.robot_pictures",
        description="Render a close-up of every named robot and write a Markdown table of them.",
    )
    p.add_argument("--out", type=Path, default=Path("docs/robots"), help="output folder")
    p.add_argument(
        "--size", type=positive_int, default=300, help="side of each picture in pixels (>= 120)"
    )
    return p


def main(argv: list[str] | None = None) -> int:
    """Write the pictures and ``robots.md`` to ``--out`` and print the table; 0 on success."""
    args = build_parser().parse_args(argv)
    try:
        if args.size < MIN_SIZE_PX[1]:
            raise ValueError(f"--size must be at least {MIN_SIZE_PX[1]} pixels, got {args.size}")
        out: Path = args.out
        out.mkdir(parents=True, exist_ok=True)
        half = picture_half_size_m()
        local, printed = [], []
        for name in ROBOT_NAMES:
            write_png(close_up(name, half, args.size), out / f"{name}.png")
            design, params = robot_design(name), env_physics(name)
            local.append(table_row(design, params, f"{name}.png"))
            printed.append(table_row(design, params, (out / f"{name}.png").as_posix()))
        header = (
            "# Robots\n\nWritten by `python -m agents.robot_pictures --out "
            f"{out.as_posix()}` (pictures: the envs' `rgb_array` renderer).\n\n"
        )
        (out / "robots.md").write_text(header + markdown_table(local), encoding="utf-8")
    except CLI_ERRORS as exc:
        return cli_error(exc)
    sys.stdout.write(markdown_table(printed))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
