"""The scene a renderer draws, checked (:class:`SceneFrame`), and the history of what it plots.

A scene is a dict in SI units, world frame (x right, y up, angles counter-clockwise; see
:meth:`omni_gym.envs.omni_track.OmniTrackEnv.scene`). Pure numpy, no pygame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Final, TypeVar

import numpy as np

from omni_gym.envs.drawing import checked_half_size
from omni_gym.types import FloatArray

_T = TypeVar("_T")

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


def _floats(value: Any) -> FloatArray:
    """``value`` as a float64 array."""
    return np.asarray(value, dtype=np.float64)


def _entry(
    scene: Mapping[str, Any], key: str, convert: Callable[[Any], _T], default: Any = None
) -> _T:
    """``convert(scene[key])`` (``default`` if absent); a value that is not numbers is refused."""
    value = scene.get(key, default)
    try:
        return convert(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"scene[{key!r}] must be numbers, got {value!r}") from exc


def _vector(scene: Mapping[str, Any], key: str, length: int) -> FloatArray:
    """``scene[key]`` flattened, refused unless it has ``length`` entries."""
    value = _entry(scene, key, _floats).reshape(-1)
    if value.shape != (length,):
        raise ValueError(f"scene[{key!r}] must have {length} entries, got shape {value.shape}")
    return value


def _directions(scene: Mapping[str, Any], key: str, n: int) -> FloatArray:
    """Unit vectors ``(n, 2)`` of ``scene[key]``, refused unless finite and non-zero."""
    value = _entry(scene, key, _floats)
    if value.shape != (n, 2):
        raise ValueError(f"scene[{key!r}] must be ({n}, 2), one per wheel, got {value.shape}")
    norm = np.hypot(value[:, 0], value[:, 1])
    if not (np.all(np.isfinite(norm)) and np.all(norm > 0.0)):
        raise ValueError(f"scene[{key!r}] must hold finite non-zero vectors, got {value.tolist()}")
    out: FloatArray = value / norm[:, None]
    return out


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
            ValueError: If a required key is missing, a value is not numbers or has the wrong
                shape, a wheel's position or direction is not finite (or a direction is zero),
                or the limit, chassis radius, box, wheel radii or arena size are not positive;
                the message names the key.
        """
        missing = [k for k in REQUIRED_SCENE_KEYS if k not in scene]
        if missing:
            raise ValueError(f"scene is missing keys {missing}; required: {REQUIRED_SCENE_KEYS}")
        pose = _vector(scene, "pose", 3)
        ref_pose = _vector(scene, "ref_pose", 3)
        wheel_pos = _entry(scene, "wheel_positions", _floats)
        if wheel_pos.ndim != 2 or wheel_pos.shape[1] != 2:
            raise ValueError(f"scene['wheel_positions'] must be (n, 2), got {wheel_pos.shape}")
        if not np.all(np.isfinite(wheel_pos)):
            raise ValueError(f"scene['wheel_positions'] must be finite, got {wheel_pos.tolist()}")
        n = wheel_pos.shape[0]
        directions = _directions(scene, "wheel_directions", n)
        rollers = _directions(scene, "roller_directions", n)
        radii = _vector(scene, "wheel_radii", n)
        if not (np.all(np.isfinite(radii)) and np.all(radii > 0.0)):
            raise ValueError(f"scene['wheel_radii'] must be positive, got {radii.tolist()}")
        box = None  # a circle, unless two finite positive half-sides
        if scene.get("chassis_box_m") is not None:
            sides = _entry(scene, "chassis_box_m", _floats).reshape(-1)
            if sides.shape != (2,) or not (np.all(np.isfinite(sides)) and np.all(sides > 0.0)):
                raise ValueError(
                    "scene['chassis_box_m'] must be None or (half_length, half_width) > 0, "
                    f"got {scene['chassis_box_m']!r}"
                )
            box = (float(sides[0]), float(sides[1]))
        measured = _vector(scene, "wheel_measured", n)
        commanded = (
            np.full(n, np.nan) if scene.get("wheel_cmd") is None else _vector(scene, "wheel_cmd", n)
        )
        limit = _entry(scene, "wheel_limit", float)
        radius = _entry(scene, "chassis_radius_m", float)
        half_size = checked_half_size(_entry(scene, "arena_half_size_m", float))
        if not (math.isfinite(limit) and limit > 0 and math.isfinite(radius) and radius > 0):
            raise ValueError(
                f"wheel_limit and chassis_radius_m must be positive, got {limit} and {radius}"
            )
        ref_path = _entry(scene, "ref_path", _floats)
        if ref_path.size % 2:
            raise ValueError(f"scene['ref_path'] must reshape to (k, 2), got {ref_path.shape}")
        step = scene.get("step")
        return cls(
            pose=pose,
            ref_pose=ref_pose,
            ref_path=ref_path.reshape(-1, 2),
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
            e_pos=_entry(scene, "e_pos", float, 0.0),
            e_heading=_entry(scene, "e_heading", float, 0.0),
            clipped=bool(scene.get("clipped", False)),
            t=_entry(scene, "t", float, 0.0),
            step=None if step is None else _entry(scene, "step", int),
            mode=scene.get("mode", "-"),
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
        #: Abscissae in [0, 1] of the time-series samples.
        self.xs = np.linspace(0.0, 1.0, capacity)
        self.clear(0)

    def clear(self, n_wheels: int) -> None:
        """Empty every buffer, sized for ``n_wheels`` wheels, and forget the last step."""
        self.n_wheels = n_wheels
        self.last_step: int | None = None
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

    def record(self, frame: SceneFrame) -> None:
        """Add a scene: the same ``step`` again replaces it, a lower one starts anew."""
        n, step = frame.n_wheels, frame.step
        last = self.last_step if self.n_wheels == n else None
        if self.n_wheels != n or (step is not None and last is not None and step < last):
            self.clear(n)
        elif step is not None and step == last:  # drop the sample it replaces
            self.count -= 1
            self.trail_count -= 1
        self.last_step = last if step is None else step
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
