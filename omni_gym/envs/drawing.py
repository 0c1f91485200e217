"""What a frame shows, in numbers: colours, the world → pixel map, the layout, the geometry.

The geometry :class:`omni_gym.envs.render.Renderer` draws is computed here without pygame:
the world → pixel map (:class:`ArenaView`, the only place the pixel scale lives), the frame's
:class:`Layout`, the wheel bars along their drive directions ``d_i = (sin α_i, −cos α_i)``
rotated by ``φ``, the reference pose's arrow and the plots' pixel rows. The scene itself is
checked by :mod:`omni_gym.envs.scene`; :mod:`omni_gym.envs.painting` turns all of it into
pygame calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.types import FloatArray

Colour = tuple[int, int, int]

#: Smallest frame the layout fits in (width, height) in pixels.
MIN_SIZE_PX: Final = (160, 120)
#: The wheel-speed plots span ``±WHEEL_PLOT_RANGE · q̇_max`` so the limit lines sit inside.
WHEEL_PLOT_RANGE: Final = 1.25
#: Pixel coordinates are clipped to this magnitude (pygame wants ints; a runaway pose must not
#: overflow them).
FAR_PX: Final = 100_000.0

GREEN: Final[Colour] = (40, 180, 60)
YELLOW: Final[Colour] = (235, 200, 30)
RED: Final[Colour] = (220, 30, 30)
FLOOR: Final[Colour] = (246, 246, 242)
GRID: Final[Colour] = (222, 222, 218)
WALL: Final[Colour] = (70, 70, 80)
PANEL: Final[Colour] = (236, 238, 242)
PLOT_BG: Final[Colour] = (252, 252, 252)
AXIS: Final[Colour] = (150, 150, 160)
TEXT: Final[Colour] = (30, 30, 40)
REF: Final[Colour] = (60, 110, 220)
TRAIL: Final[Colour] = (150, 110, 190)
CHASSIS: Final[Colour] = (190, 192, 200)
OUTLINE: Final[Colour] = (40, 40, 50)
LIMIT: Final[Colour] = (200, 40, 40)
FLAG_OFF: Final[Colour] = (205, 208, 214)
#: One colour per wheel in the traces (cycled for more than four wheels).
WHEEL_TRACE: Final[tuple[Colour, ...]] = (
    (0, 140, 200),
    (220, 110, 0),
    (150, 60, 170),
    (0, 150, 110),
)


def mix(a: Colour, b: Colour, f: float) -> Colour:
    """The colour a fraction ``f`` of the way from ``a`` to ``b``."""
    return (
        round(a[0] + (b[0] - a[0]) * f),
        round(a[1] + (b[1] - a[1]) * f),
        round(a[2] + (b[2] - a[2]) * f),
    )


def speed_colour(ratio: float) -> Colour:
    """Colour of a wheel at ``ratio = |q̇| / q̇_max``: green → yellow (0.5) → red (≥ 1).

    Args:
        ratio: Speed as a fraction of the limit; values outside [0, 1] and NaN saturate to red
            (NaN) or the nearest end.

    Returns:
        An RGB triple.
    """
    r = 1.0 if not math.isfinite(ratio) else min(max(ratio, 0.0), 1.0)
    lo, hi, f = (GREEN, YELLOW, r / 0.5) if r <= 0.5 else (YELLOW, RED, (r - 0.5) / 0.5)
    return mix(lo, hi, f)


def nice_ceil(x: float) -> float:
    """Smallest number of the form {1, 2, 5}·10^k that is ≥ ``x`` (``x > 0``)."""
    k = math.floor(math.log10(x))
    for m in (1.0, 2.0, 5.0, 10.0):
        v = m * 10.0**k
        if v >= x * (1.0 - 1e-12):
            return v
    return 10.0 ** (k + 1)  # pragma: no cover - the loop always returns


def checked_half_size(arena_half_size_m: float) -> float:
    """The arena's half side ``h``, refused unless finite and positive.

    Raises:
        ValueError: Naming ``arena_half_size_m``.
    """
    if not (math.isfinite(arena_half_size_m) and arena_half_size_m > 0):
        raise ValueError(f"arena_half_size_m must be positive, got {arena_half_size_m}")
    return arena_half_size_m


@dataclass(frozen=True)
class ArenaView:
    """World → pixel map of the square arena view (the only place the pixel scale lives).

    Args:
        left: Pixel column of the view's left edge.
        top: Pixel row of the view's top edge.
        side: Side of the square view in pixels.
        margin: Pixels between the view's edge and the arena walls.
        half_size_m: Half side ``h`` of the arena ``[-h, h]²`` in metres.
    """

    left: int
    top: int
    side: int
    margin: int
    half_size_m: float

    @property
    def px_per_m(self) -> float:
        """Pixels per metre."""
        return (self.side - 2 * self.margin) / (2.0 * self.half_size_m)

    def to_pixel(self, xy: ArrayLike) -> FloatArray:
        """Map world points (``(..., 2)``, metres, y up) to pixel coordinates (y down).

        Non-finite inputs stay NaN (callers skip them); huge ones are clipped to ±100 000 px.

        Args:
            xy: World coordinates, last axis ``(x, y)``.

        Returns:
            Float pixel coordinates ``(column, row)`` with the same leading shape.
        """
        p = np.asarray(xy, dtype=np.float64)
        s = self.px_per_m
        h = self.half_size_m
        out = np.empty(p.shape, dtype=np.float64)
        out[..., 0] = self.left + self.margin + (p[..., 0] + h) * s
        out[..., 1] = self.top + self.margin + (h - p[..., 1]) * s
        out[~np.isfinite(out)] = np.nan
        return np.clip(out, -FAR_PX, FAR_PX)

    def point(self, x: float, y: float) -> tuple[int, int]:
        """Integer pixel of one world point (must be finite)."""
        u, v = self.to_pixel((x, y))
        return round(float(u)), round(float(v))

    def grid(self) -> tuple[float, int]:
        """The metric grid: spacing (1-2-5, about eight cells per side) and lines per side."""
        step = nice_ceil(self.half_size_m / 4.0)
        return step, math.floor(self.half_size_m / step)


@dataclass(frozen=True)
class Rect:
    """A pixel rectangle: top-left corner, width and height."""

    x: int
    y: int
    w: int
    h: int

    def tuple(self) -> tuple[int, int, int, int]:
        """``(x, y, w, h)``, as pygame takes it."""
        return (self.x, self.y, self.w, self.h)

    def wheel_y(self, fraction: float) -> int:
        """Row of ``fraction`` of a wheel plot's half range (1 = top, −1 = bottom)."""
        return round(self.y + (self.h - 1) * 0.5 * (1.0 - fraction))

    def wheel_rows(self, speeds: FloatArray, limit: float) -> FloatArray:
        """Float rows of wheel speeds in a wheel plot spanning ``±WHEEL_PLOT_RANGE · limit``."""
        f = np.clip(speeds / (WHEEL_PLOT_RANGE * limit), -1.0, 1.0)
        return np.asarray(self.y + (self.h - 1) * 0.5 * (1.0 - f), dtype=np.float64)


@dataclass(frozen=True)
class Layout:
    """Where everything sits in a frame: the arena on the left, the telemetry panel right.

    Attributes:
        arena: The square arena view.
        arena_margin: Pixels between the view's edge and the walls.
        panel: The telemetry panel.
        flag: The ``CLIPPED`` flag.
        text_origin: Top-left of the status text.
        plot_epos: The position-error plot.
        plot_ehead: The heading-error plot.
        plot_wheels: The wheel-speed traces.
        plot_bars: The wheel-speed bars.
    """

    arena: Rect
    arena_margin: int
    panel: Rect
    flag: Rect
    text_origin: tuple[int, int]
    plot_epos: Rect
    plot_ehead: Rect
    plot_wheels: Rect
    plot_bars: Rect

    @classmethod
    def fit(cls, width: int, height: int, line_h: int | None, axis_labels: bool) -> Layout:
        """The layout of a ``width`` x ``height`` frame.

        Args:
            width: Frame width in pixels.
            height: Frame height in pixels.
            line_h: Line height of the text font, None without text.
            axis_labels: Whether the plots get axis labels (room on their left).
        """
        side = min(height, width - max(int(width * 0.35), 100))
        px = side + max(6, width // 100)
        pw = width - px - max(6, width // 100)
        pad = max(4, height // 60)
        title_h = line_h if line_h is not None else 0
        text_h = 5 * title_h + pad if line_h is not None else 2 * pad + 10
        y = pad + text_h
        left_gap = 34 if axis_labels else 4
        weights = (1.0, 1.0, 1.4, 1.0)
        avail = height - y - pad - len(weights) * (title_h + pad)
        plots: list[Rect] = []
        for w in weights:
            h = max(10, int(avail * w / sum(weights)))
            y += title_h
            plots.append(Rect(px + left_gap, y, max(10, pw - left_gap), h))
            y += h + pad
        return cls(
            arena=Rect(0, (height - side) // 2, side, side),
            arena_margin=max(6, side // 40),
            panel=Rect(side, 0, width - side, height),
            flag=Rect(px + pw - min(90, pw // 3), pad, min(90, pw // 3), max(12, title_h)),
            text_origin=(px, pad),
            plot_epos=plots[0],
            plot_ehead=plots[1],
            plot_wheels=plots[2],
            plot_bars=plots[3],
        )

    def arena_view(self, arena_half_size_m: float) -> ArenaView:
        """The arena view for an arena ``[-h, h]²`` (``h`` checked by :func:`checked_half_size`)."""
        h = checked_half_size(arena_half_size_m)
        return ArenaView(self.arena.x, self.arena.y, self.arena.w, self.arena_margin, h)


def finite_runs(points: FloatArray) -> list[FloatArray]:
    """Split a polyline ``(K, 2)`` at non-finite points into runs of at least two points."""
    ok = np.isfinite(points).all(axis=1)
    if ok.all():
        return [points] if len(points) >= 2 else []
    edges = np.flatnonzero(np.diff(np.concatenate(([False], ok, [False])).astype(np.int8)))
    return [points[a:b] for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= 2]


def true_runs(mask: Any) -> list[tuple[int, int]]:
    """``[start, stop)`` of each run of True in a boolean sequence."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def wheel_bars(
    pose: FloatArray, wheel_positions: FloatArray, radius: float, px_per_m: float
) -> list[FloatArray]:
    """World corners ``(4, 2)`` of each wheel's bar, at least 8 x 4 pixels.

    The bar lies along the drive direction ``d_i = (sin α_i, −cos α_i)`` rotated by ``φ``,
    centred on the contact point.
    """
    phi = float(pose[2])
    c, sn = math.cos(phi), math.sin(phi)
    alpha = np.arctan2(wheel_positions[:, 1], wheel_positions[:, 0])
    d_body = np.stack([np.sin(alpha), -np.cos(alpha)], axis=1)
    rot = np.array([[c, -sn], [sn, c]])
    centres = pose[:2] + wheel_positions @ rot.T
    d_world = d_body @ rot.T
    n_world = np.stack([-d_world[:, 1], d_world[:, 0]], axis=1)
    half_len = max(0.3 * radius, 4.0 / px_per_m)
    half_w = max(0.08 * radius, 2.0 / px_per_m)
    return [
        np.array(
            [
                centres[i] + sa * half_len * d_world[i] + sb * half_w * n_world[i]
                for sa, sb in ((1, 1), (1, -1), (-1, -1), (-1, 1))
            ]
        )
        for i in range(len(wheel_positions))
    ]


def heading_arrow(
    ref_pose: FloatArray, r_px: int, px_per_m: float
) -> tuple[FloatArray, FloatArray]:
    """The reference pose's heading arrow (world): its tip and the head's triangle ``(3, 2)``."""
    x, y, phi = (float(v) for v in ref_pose)
    length = 2.2 * r_px / px_per_m
    tip = np.array([x + length * math.cos(phi), y + length * math.sin(phi)])
    back = 0.6 * r_px / px_per_m
    head = [
        tip,
        tip + back * np.array([-math.cos(phi - 0.5), -math.sin(phi - 0.5)]),
        tip + back * np.array([-math.cos(phi + 0.5), -math.sin(phi + 0.5)]),
    ]
    return tip, np.array(head)


__all__ = [
    "AXIS",
    "CHASSIS",
    "FAR_PX",
    "FLAG_OFF",
    "FLOOR",
    "GREEN",
    "GRID",
    "LIMIT",
    "MIN_SIZE_PX",
    "OUTLINE",
    "PANEL",
    "PLOT_BG",
    "RED",
    "REF",
    "TEXT",
    "TRAIL",
    "WALL",
    "WHEEL_PLOT_RANGE",
    "WHEEL_TRACE",
    "YELLOW",
    "ArenaView",
    "Colour",
    "Layout",
    "Rect",
    "checked_half_size",
    "finite_runs",
    "heading_arrow",
    "mix",
    "nice_ceil",
    "speed_colour",
    "true_runs",
    "wheel_bars",
]
