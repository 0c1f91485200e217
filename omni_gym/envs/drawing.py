"""What a frame shows, in numbers: colours, the world → pixel map, the layout, the geometry.

Pure numpy, no pygame; :mod:`omni_gym.envs.painting` turns it into pygame calls (the big
picture: :mod:`omni_gym.envs.render`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.types import FloatArray

if TYPE_CHECKING:
    from omni_gym.envs.scene import SceneFrame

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
    red, green, blue = (round(x + (y - x) * f) for x, y in zip(a, b, strict=True))
    return red, green, blue


def speed_colour(ratio: float) -> Colour:
    """Colour of a wheel at ``ratio = |q̇| / q̇_max``: green → yellow (0.5) → red (≥ 1, NaN)."""
    r = 1.0 if not math.isfinite(ratio) else min(max(ratio, 0.0), 1.0)
    lo, hi, f = (GREEN, YELLOW, r / 0.5) if r <= 0.5 else (YELLOW, RED, (r - 0.5) / 0.5)
    return mix(lo, hi, f)


def nice_ceil(x: float) -> float:
    """Smallest number of the form {1, 2, 5}·10^k that is ≥ ``x`` (``x > 0``)."""
    k = math.floor(math.log10(x))
    for m in (1.0, 2.0, 5.0):
        if m * 10.0**k >= x * (1.0 - 1e-12):
            return m * 10.0**k
    return 10.0 * 10.0**k


def checked_half_size(arena_half_size_m: float) -> float:
    """The arena's half side ``h``; a ValueError naming it unless finite and positive."""
    if not (math.isfinite(arena_half_size_m) and arena_half_size_m > 0):
        raise ValueError(f"arena_half_size_m must be positive, got {arena_half_size_m}")
    return arena_half_size_m


@dataclass(frozen=True)
class ArenaView:
    """World → pixel map of the square arena view (the only place the pixel scale lives).

    ``left``, ``top`` and ``side`` place the view in the frame (pixels), ``margin`` is the pixels
    between its edge and the walls, ``half_size_m`` the half side ``h`` of the arena ``[-h, h]²``.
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
        """Float pixels ``(column, row)`` (y down) of world points ``(..., 2)`` (metres, y up).

        Non-finite inputs become NaN (callers skip them); huge ones are clipped to ±FAR_PX.
        """
        p = np.asarray(xy, dtype=np.float64)
        s, h = self.px_per_m, self.half_size_m
        out = np.empty(p.shape, dtype=np.float64)
        out[..., 0] = self.left + self.margin + (p[..., 0] + h) * s
        out[..., 1] = self.top + self.margin + (h - p[..., 1]) * s
        out[~np.isfinite(out)] = np.nan
        return np.clip(out, -FAR_PX, FAR_PX)

    def point(self, x: float, y: float) -> tuple[int, int]:
        """Integer pixel of one world point (must be finite)."""
        u, v = self.to_pixel((x, y))
        return round(float(u)), round(float(v))


class Rect(NamedTuple):
    """A pixel rectangle, as pygame takes it: top-left corner, width and height."""

    x: int
    y: int
    w: int
    h: int

    def wheel_y(self, fraction: float) -> int:
        """Row of ``fraction`` of a wheel plot's half range (1 = top, −1 = bottom)."""
        return round(self.y + (self.h - 1) * 0.5 * (1.0 - fraction))

    def wheel_rows(self, speeds: FloatArray, limit: float) -> FloatArray:
        """Float rows of wheel speeds in a wheel plot spanning ``±WHEEL_PLOT_RANGE · limit``."""
        f = np.clip(speeds / (WHEEL_PLOT_RANGE * limit), -1.0, 1.0)
        return np.asarray(self.y + (self.h - 1) * 0.5 * (1.0 - f), dtype=np.float64)


@dataclass(frozen=True)
class Layout:
    """Where everything sits in a frame: the square arena on the left, the telemetry panel right.

    ``arena_margin`` is the pixels between the view's edge and the walls, ``flag`` the
    ``CLIPPED`` flag, ``text_origin`` the status text's top-left, then the four plots.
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
            Rect(0, (height - side) // 2, side, side),
            max(6, side // 40),
            Rect(side, 0, width - side, height),
            Rect(px + pw - min(90, pw // 3), pad, min(90, pw // 3), max(12, title_h)),
            (px, pad),
            *plots,
        )


def finite_runs(points: FloatArray) -> list[FloatArray]:
    """Split a polyline ``(K, 2)`` at non-finite points into runs of at least two points."""
    ok = np.isfinite(points).all(axis=1)
    if ok.all():
        return [points] if len(points) >= 2 else []
    return [points[a:b] for a, b in true_runs(ok) if b - a >= 2]


def true_runs(mask: Any) -> list[tuple[int, int]]:
    """``[start, stop)`` of each run of True in a boolean sequence."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


#: Width of a drawn wheel per unit radius: a 100 mm Swedish wheel is about 40 mm wide.
WHEEL_WIDTH_PER_RADIUS: Final = 0.8
#: Where the roller lines cross a wheel, as fractions of its half-length from the contact
#: point; the centre stays free so that the wheel's speed colour shows there.
ROLLER_STATIONS: Final = (-0.75, -0.25, 0.25, 0.75)
#: Smallest drawn wheel: half-length and half-width in pixels.
MIN_WHEEL_HALF_PX: Final = (5.0, 2.5)


def rotation(phi: float) -> FloatArray:
    """The 2×2 rotation ``R(φ)`` from the body frame to the world frame."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def _slab(offset: float, slope: float, bound: float) -> tuple[float, float]:
    """The ``s`` with ``|offset + s·slope| ≤ bound`` (all of them when ``slope`` is 0)."""
    if slope == 0.0:
        return -math.inf, math.inf
    a, b = (-bound - offset) / slope, (bound - offset) / slope
    return (a, b) if a <= b else (b, a)


def wheel_outlines(frame: SceneFrame, px_per_m: float) -> list[tuple[FloatArray, FloatArray]]:
    """Each wheel's rectangle and roller lines in the world frame.

    The roller lines run along the free direction ``e_i``, which is what one sees from above:
    across the tyre for an omni wheel (the seams between its rollers), and for a 45° mecanum
    wheel the axes of the top rollers (the mirror image of the ground rollers' axes, so that the
    standard layout shows an X).

    Args:
        frame: The scene, its pose finite: the wheels' body-frame positions ``p_i``, drive
            directions ``d_i``, roller directions ``e_i`` and radii ``ρ_i``.
        px_per_m: The view's scale, for the smallest drawn size.

    Returns:
        Per wheel, in world coordinates (m): the tyre's corners ``(4, 2)`` around the contact
        point ``p_i``, ``±ρ_i`` along the drive direction ``d_i`` and ``±0.4 ρ_i`` across it (at
        least :data:`MIN_WHEEL_HALF_PX`), and the roller lines ``(k, 2, 2)`` inside it.
    """
    rot = rotation(float(frame.pose[2]))
    centres = frame.pose[:2] + frame.wheel_positions @ rot.T
    d_world, e_world = frame.wheel_directions @ rot.T, frame.roller_directions @ rot.T
    out = []
    signs = ((1, 1), (1, -1), (-1, -1), (-1, 1))
    for centre, d, e, rho in zip(centres, d_world, e_world, frame.wheel_radii, strict=True):
        n = np.array([-d[1], d[0]])
        half_len = max(float(rho), MIN_WHEEL_HALF_PX[0] / px_per_m)
        half_w = max(0.5 * WHEEL_WIDTH_PER_RADIUS * float(rho), MIN_WHEEL_HALF_PX[1] / px_per_m)
        corners = np.array([centre + a * half_len * d + b * half_w * n for a, b in signs])
        lo_v, hi_v = _slab(0.0, float(e @ n), half_w)
        rollers = []
        for station in ROLLER_STATIONS:
            # the line station·L·d + s·e, clipped to the rectangle |u| ≤ L, |v| ≤ W
            lo_u, hi_u = _slab(station * half_len, float(e @ d), half_len)
            lo, hi = max(lo_u, lo_v), min(hi_u, hi_v)
            base = centre + station * half_len * d
            rollers.append([base + lo * e, base + hi * e])
        out.append((corners, np.array(rollers)))
    return out


def chassis_corners(pose: FloatArray, box: tuple[float, float]) -> FloatArray:
    """World corners ``(4, 2)`` of a box chassis of half-length and half-width ``box``."""
    a, c = box
    body = np.array([[a, c], [-a, c], [-a, -c], [a, -c]])
    out: FloatArray = pose[:2] + body @ rotation(float(pose[2])).T
    return out


def heading_arrow(
    ref_pose: FloatArray, r_px: int, px_per_m: float
) -> tuple[FloatArray, FloatArray]:
    """The reference pose's heading arrow (world): its tip and the head's triangle ``(3, 2)``."""
    x, y, phi = (float(v) for v in ref_pose)
    length = 2.2 * r_px / px_per_m
    tip = np.array([x + length * math.cos(phi), y + length * math.sin(phi)])
    back = 0.6 * r_px / px_per_m
    barbs = [tip + back * np.array([-math.cos(phi + b), -math.sin(phi + b)]) for b in (-0.5, 0.5)]
    return tip, np.array([tip, *barbs])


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
    "MIN_WHEEL_HALF_PX",
    "OUTLINE",
    "PANEL",
    "PLOT_BG",
    "RED",
    "REF",
    "ROLLER_STATIONS",
    "TEXT",
    "TRAIL",
    "WALL",
    "WHEEL_PLOT_RANGE",
    "WHEEL_TRACE",
    "WHEEL_WIDTH_PER_RADIUS",
    "YELLOW",
    "ArenaView",
    "Colour",
    "Layout",
    "Rect",
    "chassis_corners",
    "checked_half_size",
    "finite_runs",
    "heading_arrow",
    "mix",
    "nice_ceil",
    "rotation",
    "speed_colour",
    "true_runs",
    "wheel_outlines",
]
