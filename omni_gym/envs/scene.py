"""The scene a renderer draws, checked (:class:`SceneFrame`), and the history of what it plots.

A scene is a dict in SI units, world frame (x right, y up, angles counter-clockwise; see
:meth:`omni_gym.envs.omni_track.OmniTrackEnv.scene`). Pure numpy, no pygame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from omni_gym.envs.drawing import checked_half_size
from omni_gym.types import FloatArray

#: Scene keys a renderer cannot do without; the others have neutral defaults.
REQUIRED_SCENE_KEYS: Final = (
    "pose",
    "ref_pose",
    "ref_path",
    "wheel_positions",
    "wheel_directions",
    "roller_directions",
    "wheel_radii",
    "wheel_measured",
    "wheel_limit",
    "chassis_radius_m",
    "arena_half_size_m",
)


def _vector(scene: Mapping[str, Any], key: str, length: int) -> FloatArray:
    value = np.asarray(scene[key], dtype=np.float64).reshape(-1)
    if value.shape != (length,):
        raise ValueError(f"scene[{key!r}] must have {length} entries, got shape {value.shape}")
    return value


def _floats(scene: Mapping[str, Any], key: str) -> FloatArray:
    """``scene[key]`` as a float array; a value that is not numbers is refused by its key."""
    try:
        return np.asarray(scene[key], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"scene[{key!r}] must be numbers, got {scene[key]!r}") from exc


def _directions(scene: Mapping[str, Any], key: str, n: int) -> FloatArray:
    """Unit vectors ``(n, 2)`` of ``scene[key]``, refused unless finite and non-zero."""
    value = _floats(scene, key)
    if value.shape != (n, 2):
        raise ValueError(f"scene[{key!r}] must be ({n}, 2), one per wheel, got {value.shape}")
    norm = np.hypot(value[:, 0], value[:, 1])
    if not (np.all(np.isfinite(norm)) and np.all(norm > 0.0)):
        raise ValueError(f"scene[{key!r}] must hold finite non-zero vectors, got {value.tolist()}")
    out: FloatArray = value / norm[:, None]
    return out


def _box(scene: Mapping[str, Any]) -> tuple[float, float] | None:
    """``scene["chassis_box_m"]``: None or absent (a circle), or two finite positive half-sides."""
    if scene.get("chassis_box_m") is None:
        return None
    box = _floats(scene, "chassis_box_m").reshape(-1)
    if box.shape != (2,) or not (np.all(np.isfinite(box)) and np.all(box > 0.0)):
        raise ValueError(
            "scene['chassis_box_m'] must be None or (half_length, half_width) > 0, "
            f"got {scene['chassis_box_m']!r}"
        )
    return float(box[0]), float(box[1])


@dataclass(frozen=True)
class SceneFrame:
    """A checked, converted scene dict (its keys: :meth:`omni_gym.envs.render.Renderer.draw`)."""

    pose: FloatArray
    ref_pose: FloatArray
    ref_path: FloatArray
    wheel_positions: FloatArray
    wheel_directions: FloatArray
    roller_directions: FloatArray
    wheel_radii: FloatArray
    measured: FloatArray
    commanded: FloatArray
    limit: float
    radius: float
    chassis_box: tuple[float, float] | None
    arena_half_size_m: float
    e_pos: float
    e_heading: float
    clipped: bool
    t: float
    step: int | None
    mode: Any

    @property
    def n_wheels(self) -> int:
        """The number of wheels."""
        return int(self.wheel_positions.shape[0])

    @property
    def size_m(self) -> float:
        """The chassis' extent ahead of its centre: the radius, or the box's half-length (m)."""
        return self.radius if self.chassis_box is None else self.chassis_box[0]

    @classmethod
    def parse(cls, scene: Mapping[str, Any]) -> SceneFrame:
        """Check a scene and convert its values.

        Raises:
            ValueError: If a required key is missing or has the wrong shape, a wheel's position
                or direction is not finite (or a direction is zero), or the limit, chassis
                radius, box, wheel radii or arena size are not positive; the message names the
                key.
        """
        missing = [k for k in REQUIRED_SCENE_KEYS if k not in scene]
        if missing:
            raise ValueError(f"scene is missing keys {missing}; required: {REQUIRED_SCENE_KEYS}")
        pose = _vector(scene, "pose", 3)
        ref_pose = _vector(scene, "ref_pose", 3)
        wheel_pos = _floats(scene, "wheel_positions")
        if wheel_pos.ndim != 2 or wheel_pos.shape[1] != 2:
            raise ValueError(f"scene['wheel_positions'] must be (n, 2), got {wheel_pos.shape}")
        if not np.all(np.isfinite(wheel_pos)):
            raise ValueError(f"scene['wheel_positions'] must be finite, got {wheel_pos.tolist()}")
        n = wheel_pos.shape[0]
        directions = _directions(scene, "wheel_directions", n)
        rollers = _directions(scene, "roller_directions", n)
        radii = _floats(scene, "wheel_radii").reshape(-1)
        if radii.shape != (n,):
            raise ValueError(f"scene['wheel_radii'] must have {n} entries, got shape {radii.shape}")
        if not (np.all(np.isfinite(radii)) and np.all(radii > 0.0)):
            raise ValueError(f"scene['wheel_radii'] must be positive, got {radii.tolist()}")
        box = _box(scene)
        measured = _vector(scene, "wheel_measured", n)
        cmd_raw = scene.get("wheel_cmd")
        commanded = np.full(n, np.nan) if cmd_raw is None else _vector(scene, "wheel_cmd", n)
        limit = float(scene["wheel_limit"])
        radius = float(scene["chassis_radius_m"])
        half_size = checked_half_size(float(scene["arena_half_size_m"]))
        if not (math.isfinite(limit) and limit > 0 and math.isfinite(radius) and radius > 0):
            raise ValueError(
                f"wheel_limit and chassis_radius_m must be positive, got {limit} and {radius}"
            )
        step = scene.get("step")
        return cls(
            pose=pose,
            ref_pose=ref_pose,
            ref_path=np.asarray(scene["ref_path"], dtype=np.float64).reshape(-1, 2),
            wheel_positions=wheel_pos,
            wheel_directions=directions,
            roller_directions=rollers,
            wheel_radii=radii,
            measured=measured,
            commanded=commanded,
            limit=limit,
            radius=radius,
            chassis_box=box,
            arena_half_size_m=half_size,
            e_pos=float(scene.get("e_pos", 0.0)),
            e_heading=float(scene.get("e_heading", 0.0)),
            clipped=bool(scene.get("clipped", False)),
            t=float(scene.get("t", 0.0)),
            step=None if step is None else int(step),
            mode=scene.get("mode", "-"),
        )

    def status_lines(self) -> tuple[str, ...]:
        """The panel's text: time and step, errors, mode, wheel limit."""
        return (
            f"t = {self.t:7.2f} s" + ("" if self.step is None else f"   step {self.step}"),
            f"e_pos = {self.e_pos:.4f} m",
            f"e_heading = {self.e_heading:+.4f} rad ({math.degrees(self.e_heading):+.1f} deg)",
            f"mode: {self.mode}",
            f"wheel limit = +/-{self.limit:.2f} rad/s",
        )


class History:
    """Fixed-capacity, time-ordered buffers of the plotted signals since the last reset.

    Args:
        capacity: Samples kept for the time series.
        trail_capacity: Positions kept for the robot's trail.
    """

    def __init__(self, capacity: int, trail_capacity: int) -> None:
        self.capacity = capacity
        self.trail_capacity = trail_capacity
        self.last_step: int | None = None
        #: Abscissae in [0, 1] of the time-series samples.
        self.xs = np.linspace(0.0, 1.0, capacity)
        self.clear(0)

    def clear(self, n_wheels: int) -> None:
        """Empty every buffer, sized for ``n_wheels`` wheels."""
        self.n_wheels = n_wheels
        self.count = 0
        self.trail_count = 0
        self.e_pos = np.zeros(self.capacity)
        self.e_heading = np.zeros(self.capacity)
        self.clipped = np.zeros(self.capacity, dtype=bool)
        self.measured = np.zeros((self.capacity, n_wheels))
        self.commanded = np.zeros((self.capacity, n_wheels))
        self.trail = np.zeros((self.trail_capacity, 2))

    def reset(self) -> None:
        """A new episode: empty, forgetting the last step."""
        self.clear(self.n_wheels)
        self.last_step = None

    def record(self, frame: SceneFrame) -> None:
        """Add a scene: the same ``step`` again replaces it, a lower one starts anew."""
        n, step, last = frame.n_wheels, frame.step, self.last_step
        if self.n_wheels != n:
            self.clear(n)
            last = self.last_step = None
        if step is not None:
            if last is not None and step < last:
                self.clear(n)
            elif last is not None and step == last:  # drop the sample it replaces
                self.count = max(self.count - 1, 0)
                self.trail_count = max(self.trail_count - 1, 0)
            self.last_step = step
        series = (self.e_pos, self.e_heading, self.clipped, self.measured, self.commanded)
        sample = (frame.e_pos, abs(frame.e_heading), frame.clipped, frame.measured, frame.commanded)
        self.count = _push(series, sample, self.count, self.capacity)
        xy = (float(frame.pose[0]), float(frame.pose[1]))
        self.trail_count = _push((self.trail,), (xy,), self.trail_count, self.trail_capacity)


def _push(buffers: tuple[Any, ...], values: tuple[Any, ...], count: int, capacity: int) -> int:
    """Write ``values`` at row ``count`` of ``buffers`` (the oldest row dropped when full)."""
    if count == capacity:
        for buf in buffers:
            buf[:-1] = buf[1:]
        count -= 1
    for buf, value in zip(buffers, values, strict=True):
        buf[count] = value
    return count + 1


__all__ = ["REQUIRED_SCENE_KEYS", "History", "SceneFrame"]
