"""Pygame drawing of the arena, the robot and its telemetry; the only module that knows pixels.

The environments hand a *scene* (a dict in SI units, world frame: x right, y up, angles
counter-clockwise; see :meth:`omni_gym.envs.omni_track.OmniTrackEnv.scene`) to a
:class:`Renderer`, which turns it into a frame:

- **left**, a square top-down view of the arena ``[-h, h]²``: walls, a metric grid, the
  reference path (polyline), the reference pose (ring with a heading arrow), the robot's trail,
  the error vector, the chassis with a heading line, and each wheel as a bar along its drive
  direction ``d_i = (sin α_i, −cos α_i)`` rotated by ``φ``, coloured by the *measured*
  ``|q̇_i| / q̇_max`` (green at rest, yellow at half the limit, red at the limit);
- **right**, a telemetry panel: text (t, step, errors, mode, limit, a ``CLIPPED`` flag), the
  history since :meth:`Renderer.reset` of ``e_pos`` and ``|e_heading|``, per-wheel traces of the
  measured (solid) and commanded (thin) wheel speeds against thick ``±q̇_max`` lines with red
  marks where the actuator clipped, and per-wheel bars (measured) with the command as a tick.

pygame is imported only when a :class:`Renderer` is built, so ``import omni_gym`` works without
it. ``"rgb_array"`` draws on an off-screen ``pygame.Surface`` and never initialises a display, so
it runs headless; ``"human"`` opens a window and ticks a clock at ``fps``. Text needs
``pygame.font``; when fonts are unavailable the frame is drawn without text.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from gymnasium.error import DependencyNotInstalled
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
Frame = NDArray[np.uint8]
Colour = tuple[int, int, int]

#: Render modes a :class:`Renderer` accepts.
RENDER_MODES: Final = ("rgb_array", "human")
#: Scene keys a renderer cannot do without; the others have neutral defaults.
REQUIRED_SCENE_KEYS: Final = (
    "pose",
    "ref_pose",
    "ref_path",
    "wheel_positions",
    "wheel_measured",
    "wheel_limit",
    "chassis_radius_m",
    "arena_half_size_m",
)
#: Smallest frame the layout fits in (width, height) in pixels.
MIN_SIZE_PX: Final = (160, 120)
#: The wheel-speed plots span ``±WHEEL_PLOT_RANGE · q̇_max`` so the limit lines sit inside.
WHEEL_PLOT_RANGE: Final = 1.25

_PYGAME_MISSING: Final = 'pygame is not installed; install it with pip install "omni_gym[render]"'
#: Pixel coordinates are clipped to this magnitude (pygame wants ints; a runaway pose must not
#: overflow them).
_FAR_PX: Final = 100_000.0
#: Channel masks of a 24-bit surface whose bytes are R, G, B: its pixels3d view transposes to a
#: C-contiguous (H, W, 3) array, so copying a frame is a memcpy (a 32-bit surface's strided
#: view copies about 20x slower).
_RGB24_MASKS: Final = (
    (0xFF, 0xFF00, 0xFF0000, 0) if sys.byteorder == "little" else (0xFF0000, 0xFF00, 0xFF, 0)
)

GREEN: Final[Colour] = (40, 180, 60)
YELLOW: Final[Colour] = (235, 200, 30)
RED: Final[Colour] = (220, 30, 30)
_FLOOR: Final[Colour] = (246, 246, 242)
_GRID: Final[Colour] = (222, 222, 218)
_WALL: Final[Colour] = (70, 70, 80)
_PANEL: Final[Colour] = (236, 238, 242)
_PLOT_BG: Final[Colour] = (252, 252, 252)
_AXIS: Final[Colour] = (150, 150, 160)
_TEXT: Final[Colour] = (30, 30, 40)
_REF: Final[Colour] = (60, 110, 220)
_TRAIL: Final[Colour] = (150, 110, 190)
_CHASSIS: Final[Colour] = (190, 192, 200)
_OUTLINE: Final[Colour] = (40, 40, 50)
_LIMIT: Final[Colour] = (200, 40, 40)
_FLAG_OFF: Final[Colour] = (205, 208, 214)
#: One colour per wheel in the traces (cycled for more than four wheels).
_WHEEL_TRACE: Final[tuple[Colour, ...]] = (
    (0, 140, 200),
    (220, 110, 0),
    (150, 60, 170),
    (0, 150, 110),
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
    return (
        round(lo[0] + (hi[0] - lo[0]) * f),
        round(lo[1] + (hi[1] - lo[1]) * f),
        round(lo[2] + (hi[2] - lo[2]) * f),
    )


def _nice_ceil(x: float) -> float:
    """Smallest number of the form {1, 2, 5}·10^k that is ≥ ``x`` (``x > 0``)."""
    k = math.floor(math.log10(x))
    for m in (1.0, 2.0, 5.0, 10.0):
        v = m * 10.0**k
        if v >= x * (1.0 - 1e-12):
            return v
    return 10.0 ** (k + 1)  # pragma: no cover - the loop always returns


def _mix(a: Colour, b: Colour, f: float) -> Colour:
    return (
        round(a[0] + (b[0] - a[0]) * f),
        round(a[1] + (b[1] - a[1]) * f),
        round(a[2] + (b[2] - a[2]) * f),
    )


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
        return np.clip(out, -_FAR_PX, _FAR_PX)

    def point(self, x: float, y: float) -> tuple[int, int]:
        """Integer pixel of one world point (must be finite)."""
        u, v = self.to_pixel((x, y))
        return round(float(u)), round(float(v))


@dataclass(frozen=True)
class _Rect:
    x: int
    y: int
    w: int
    h: int

    def tuple(self) -> tuple[int, int, int, int]:
        return (self.x, self.y, self.w, self.h)


class _History:
    """Fixed-capacity, time-ordered buffers of the plotted signals since the last reset."""

    def __init__(self, capacity: int, trail_capacity: int) -> None:
        self.capacity = capacity
        self.trail_capacity = trail_capacity
        self.n_wheels = 0
        self.clear(0)

    def clear(self, n_wheels: int) -> None:
        self.n_wheels = n_wheels
        self.count = 0
        self.trail_count = 0
        self.e_pos = np.zeros(self.capacity)
        self.e_heading = np.zeros(self.capacity)
        self.clipped = np.zeros(self.capacity, dtype=bool)
        self.measured = np.zeros((self.capacity, n_wheels))
        self.commanded = np.zeros((self.capacity, n_wheels))
        self.trail = np.zeros((self.trail_capacity, 2))

    def drop_last(self) -> None:
        self.count = max(self.count - 1, 0)
        self.trail_count = max(self.trail_count - 1, 0)

    def append(
        self,
        e_pos: float,
        e_heading: float,
        clipped: bool,
        measured: FloatArray,
        commanded: FloatArray,
        xy: tuple[float, float],
    ) -> None:
        if self.count == self.capacity:
            for buf in (self.e_pos, self.e_heading, self.clipped, self.measured, self.commanded):
                buf[:-1] = buf[1:]
            self.count -= 1
        i = self.count
        self.e_pos[i] = e_pos
        self.e_heading[i] = e_heading
        self.clipped[i] = clipped
        self.measured[i] = measured
        self.commanded[i] = commanded
        self.count += 1
        if self.trail_count == self.trail_capacity:
            self.trail[:-1] = self.trail[1:]
            self.trail_count -= 1
        self.trail[self.trail_count] = xy
        self.trail_count += 1


def _import_pygame() -> Any:
    """Import pygame quietly, or raise ``DependencyNotInstalled`` with the install hint."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:
        raise DependencyNotInstalled(_PYGAME_MISSING) from exc
    return pygame


def _load_font(pg: Any, size: int) -> Any | None:
    """The default pygame font at ``size`` px, or None when fonts are unavailable."""
    try:
        pg.font.init()
        font = pg.font.Font(None, size)
        font.render("0", True, _TEXT)
    except Exception:  # pygame.font may be missing, or SDL_ttf may fail without fonts
        return None
    return font


def _finite_runs(points: FloatArray) -> list[FloatArray]:
    """Split a polyline ``(K, 2)`` at non-finite points into runs of at least two points."""
    ok = np.isfinite(points).all(axis=1)
    if ok.all():
        return [points] if len(points) >= 2 else []
    edges = np.flatnonzero(np.diff(np.concatenate(([False], ok, [False])).astype(np.int8)))
    return [points[a:b] for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= 2]


def _vector(scene: Mapping[str, Any], key: str, length: int | None = None) -> FloatArray:
    value = np.asarray(scene[key], dtype=np.float64).reshape(-1)
    if length is not None and value.shape != (length,):
        raise ValueError(f"scene[{key!r}] must have {length} entries, got shape {value.shape}")
    return value


class Renderer:
    """Draws scenes of the OmniTrack environments with pygame.

    Args:
        render_mode: ``"rgb_array"`` (off-screen, returns frames, needs no display) or
            ``"human"`` (a pygame window updated at ``fps``).
        fps: Frame rate the ``human`` window is throttled to.
        size: Frame size ``(width, height)`` in pixels.
        history_len: Samples kept for the time-series plots (one per drawn step).

    Raises:
        ValueError: On an unknown mode, a non-positive ``fps`` or ``history_len``, or a frame
            smaller than :data:`MIN_SIZE_PX`.
        gymnasium.error.DependencyNotInstalled: If pygame is not installed.
        RuntimeError: In ``human`` mode, if no display is available.

    Example:
        >>> import numpy as np
        >>> r = Renderer("rgb_array", size=(400, 300))
        >>> scene = {
        ...     "pose": (0.0, 0.0, 0.0), "ref_pose": (0.5, 0.0, 0.0),
        ...     "ref_path": np.array([[0.5, 0.0], [0.0, 0.5]]),
        ...     "wheel_positions": np.array([[0.2, 0.0], [-0.1, 0.17], [-0.1, -0.17]]),
        ...     "wheel_measured": np.zeros(3), "wheel_limit": 8.7,
        ...     "chassis_radius_m": 0.25, "arena_half_size_m": 3.0,
        ... }
        >>> r.draw(scene).shape
        (300, 400, 3)
        >>> r.close()
    """

    def __init__(
        self,
        render_mode: str,
        fps: int = 20,
        size: tuple[int, int] = (800, 600),
        *,
        history_len: int = 400,
    ) -> None:
        if render_mode not in RENDER_MODES:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: {list(RENDER_MODES)}")
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps}")
        if history_len < 2:
            raise ValueError(f"history_len must be at least 2, got {history_len}")
        width, height = (int(size[0]), int(size[1]))
        if width < MIN_SIZE_PX[0] or height < MIN_SIZE_PX[1]:
            raise ValueError(f"size must be at least {MIN_SIZE_PX} pixels, got {tuple(size)}")
        self.render_mode = render_mode
        self.fps = fps
        self.size = (width, height)
        self._pg = _import_pygame()
        pg = self._pg
        self._window: Any | None = None
        self._clock: Any | None = None
        if render_mode == "human":
            try:
                pg.display.init()
                self._window = pg.display.set_mode(self.size)
            except pg.error as exc:
                raise RuntimeError(
                    f"render_mode='human' needs a display ({exc}); use render_mode='rgb_array' "
                    "headless, or SDL_VIDEODRIVER=dummy for a window that is never shown"
                ) from exc
            pg.display.set_caption("omni_gym")
            self._clock = pg.time.Clock()
        self._surface: Any | None = pg.Surface(self.size, 0, 24, _RGB24_MASKS)
        self._font = _load_font(pg, max(12, min(18, height // 34)))
        self._small_font = _load_font(pg, max(11, min(15, height // 42)))
        self._history = _History(history_len, trail_capacity=max(history_len, 4000))
        self._last_step: int | None = None
        self._static: Any | None = None
        self._static_key: tuple[Any, ...] | None = None
        self._layout(width, height)

    # ------------------------------------------------------------------ public API
    @property
    def history_length(self) -> int:
        """Samples currently in the time-series history."""
        return self._history.count

    def arena_view(self, arena_half_size_m: float) -> ArenaView:
        """World → pixel map of the arena view for an arena ``[-h, h]²``.

        Args:
            arena_half_size_m: Half side ``h`` of the arena in metres (positive).

        Returns:
            The :class:`ArenaView` :meth:`draw` uses for that arena.
        """
        if not (math.isfinite(arena_half_size_m) and arena_half_size_m > 0):
            raise ValueError(f"arena_half_size_m must be positive, got {arena_half_size_m}")
        return ArenaView(
            self._arena.x, self._arena.y, self._arena.w, self._arena_margin, arena_half_size_m
        )

    def reset(self) -> None:
        """Clear the error and wheel-speed history (a new episode starts)."""
        self._history.clear(self._history.n_wheels)
        self._last_step = None

    def draw(self, scene: Mapping[str, Any]) -> Frame | None:
        """Draw one scene.

        The scene is also appended to the history; drawing the same ``step`` twice replaces the
        sample, and a ``step`` lower than the previous one starts a new history.

        Args:
            scene: The env's scene dict (see the module docstring); ``wheel_cmd``, ``t``,
                ``e_pos``, ``e_heading``, ``clipped``, ``mode`` and ``step`` are optional.

        Returns:
            In ``rgb_array`` mode an ``(H, W, 3)`` uint8 frame (a copy); in ``human`` mode None.

        Raises:
            ValueError: If a required key is missing or has the wrong shape, or the limit,
                chassis radius or arena size are not positive.
            RuntimeError: If the renderer was closed.
        """
        if self._surface is None:
            raise RuntimeError("Renderer.draw() called after close()")
        missing = [k for k in REQUIRED_SCENE_KEYS if k not in scene]
        if missing:
            raise ValueError(f"scene is missing keys {missing}; required: {REQUIRED_SCENE_KEYS}")
        pose = _vector(scene, "pose", 3)
        ref_pose = _vector(scene, "ref_pose", 3)
        wheel_pos = np.asarray(scene["wheel_positions"], dtype=np.float64)
        if wheel_pos.ndim != 2 or wheel_pos.shape[1] != 2:
            raise ValueError(f"scene['wheel_positions'] must be (n, 2), got {wheel_pos.shape}")
        n = wheel_pos.shape[0]
        measured = _vector(scene, "wheel_measured", n)
        cmd_raw = scene.get("wheel_cmd")
        commanded = np.full(n, np.nan) if cmd_raw is None else _vector(scene, "wheel_cmd", n)
        limit = float(scene["wheel_limit"])
        radius = float(scene["chassis_radius_m"])
        view = self.arena_view(float(scene["arena_half_size_m"]))
        if not (math.isfinite(limit) and limit > 0 and math.isfinite(radius) and radius > 0):
            raise ValueError(
                f"wheel_limit and chassis_radius_m must be positive, got {limit} and {radius}"
            )
        e_pos = float(scene.get("e_pos", 0.0))
        e_heading = float(scene.get("e_heading", 0.0))
        clipped = bool(scene.get("clipped", False))

        self._record(scene.get("step"), n, e_pos, e_heading, clipped, measured, commanded, pose)
        ref_path = np.asarray(scene["ref_path"], dtype=np.float64).reshape(-1, 2)
        surf = self._surface
        surf.blit(self._static_layer(view, ref_path, n), (0, 0))
        self._draw_arena(surf, view, pose, ref_pose, wheel_pos, measured, limit, radius)
        self._draw_panel(surf, scene, e_pos, e_heading, clipped, measured, commanded, limit)

        pg = self._pg
        if self.render_mode == "human":
            assert self._window is not None and self._clock is not None
            self._window.blit(surf, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self._clock.tick(self.fps)
            return None
        view3d = pg.surfarray.pixels3d(surf)
        frame: Frame = np.array(np.transpose(view3d, (1, 0, 2)), dtype=np.uint8, order="C")
        del view3d  # unlocks the surface
        return frame

    def close(self) -> None:
        """Release the surface and, in ``human`` mode, close the window (idempotent)."""
        if self._window is not None:
            self._pg.display.quit()
            self._window = None
            self._clock = None
        self._surface = None
        self._static = None

    # ------------------------------------------------------------------ layout & history
    def _layout(self, width: int, height: int) -> None:
        side = min(height, width - max(int(width * 0.35), 100))
        self._arena = _Rect(0, (height - side) // 2, side, side)
        self._arena_margin = max(6, side // 40)
        px = side + max(6, width // 100)
        pw = width - px - max(6, width // 100)
        pad = max(4, height // 60)
        title_h = self._font.get_linesize() if self._font is not None else 0
        text_h = 5 * title_h + pad if self._font is not None else 2 * pad + 10
        self._flag = _Rect(px + pw - min(90, pw // 3), pad, min(90, pw // 3), max(12, title_h))
        self._text_origin = (px, pad)
        y = pad + text_h
        left_gap = 34 if self._small_font is not None else 4
        weights = (1.0, 1.0, 1.4, 1.0)
        avail = height - y - pad - len(weights) * (title_h + pad)
        plots: list[_Rect] = []
        for w in weights:
            h = max(10, int(avail * w / sum(weights)))
            y += title_h
            plots.append(_Rect(px + left_gap, y, max(10, pw - left_gap), h))
            y += h + pad
        self._plot_epos, self._plot_ehead, self._plot_wheels, self._plot_bars = plots
        self._panel = _Rect(side, 0, width - side, height)
        self._xs = np.linspace(0.0, 1.0, self._history.capacity)

    def _record(
        self,
        step: Any,
        n: int,
        e_pos: float,
        e_heading: float,
        clipped: bool,
        measured: FloatArray,
        commanded: FloatArray,
        pose: FloatArray,
    ) -> None:
        hist = self._history
        if hist.n_wheels != n:
            hist.clear(n)
            self._last_step = None
        if step is not None:
            s = int(step)
            if self._last_step is not None and s < self._last_step:
                hist.clear(n)
            elif self._last_step is not None and s == self._last_step:
                hist.drop_last()
            self._last_step = s
        hist.append(
            e_pos, abs(e_heading), clipped, measured, commanded, (float(pose[0]), float(pose[1]))
        )

    # ------------------------------------------------------------------ static layer
    def _static_layer(self, view: ArenaView, ref_path: FloatArray, n: int) -> Any:
        key = (view.half_size_m, n, ref_path.shape, hash(ref_path.tobytes()))
        if self._static is not None and key == self._static_key:
            return self._static
        pg = self._pg
        surf = pg.Surface(self.size, 0, 24, _RGB24_MASKS)
        surf.fill(_PANEL)
        a = self._arena
        pg.draw.rect(surf, _FLOOR, a.tuple())
        # metric grid, 1-2-5 spacing giving about eight cells per side
        h = view.half_size_m
        step = _nice_ceil(h / 4.0)
        k = math.floor(h / step)
        for i in range(-k, k + 1):
            g = i * step
            pg.draw.line(surf, _GRID, view.point(g, -h), view.point(g, h), 1)
            pg.draw.line(surf, _GRID, view.point(-h, g), view.point(h, g), 1)
        lo, hi = view.point(-h, h), view.point(h, -h)
        pg.draw.rect(surf, _WALL, (lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1]), 3)
        if self._small_font is not None:
            self._text(
                surf,
                self._small_font,
                f"grid {step:g} m",
                (lo[0] + 6, hi[1] - 6 - self._small_font.get_linesize()),
                _AXIS,
            )
        for run in _finite_runs(view.to_pixel(ref_path)):
            pg.draw.lines(surf, _REF, False, np.rint(run).astype(int).tolist(), 2)

        titles = (
            (self._plot_epos, "position error e_pos [m]"),
            (self._plot_ehead, "|heading error| [rad]"),
            (self._plot_wheels, "wheel speed [rad/s]: measured -, command thin"),
            (self._plot_bars, "wheels now: measured bar, command tick"),
        )
        for r, title in titles:
            pg.draw.rect(surf, _PLOT_BG, r.tuple())
            pg.draw.rect(surf, _AXIS, r.tuple(), 1)
            if self._font is not None:
                self._text(surf, self._font, title, (self._panel.x + 6, r.y - self._font_h()))
        for r in (self._plot_wheels, self._plot_bars):
            for sign in (1.0, -1.0):
                yl = self._wheel_y(r, sign / WHEEL_PLOT_RANGE)
                pg.draw.line(surf, _LIMIT, (r.x, yl), (r.x + r.w - 1, yl), 3)
            y0 = self._wheel_y(r, 0.0)
            pg.draw.line(surf, _AXIS, (r.x, y0), (r.x + r.w - 1, y0), 1)
        if self._small_font is not None:
            slot = self._plot_bars.w / max(n, 1)
            for i in range(n):
                cx = round(self._plot_bars.x + (i + 0.5) * slot)
                self._text(surf, self._small_font, f"{i}", (cx - 3, self._plot_bars.y + 2), _AXIS)
        self._static = surf
        self._static_key = key
        return surf

    # ------------------------------------------------------------------ arena
    def _draw_arena(
        self,
        surf: Any,
        view: ArenaView,
        pose: FloatArray,
        ref_pose: FloatArray,
        wheel_pos: FloatArray,
        measured: FloatArray,
        limit: float,
        radius: float,
    ) -> None:
        pg = self._pg
        s = view.px_per_m
        hist = self._history
        for run in _finite_runs(view.to_pixel(hist.trail[: hist.trail_count])):
            pg.draw.lines(surf, _TRAIL, False, np.rint(run).astype(int).tolist(), 1)

        ref_ok = bool(np.all(np.isfinite(ref_pose)))
        pose_ok = bool(np.all(np.isfinite(pose)))
        if ref_ok and pose_ok:
            pg.draw.line(
                surf, _AXIS, view.point(pose[0], pose[1]), view.point(ref_pose[0], ref_pose[1]), 1
            )
        if ref_ok:
            self._draw_ref_marker(surf, view, ref_pose, max(5, round(0.4 * radius * s)))
        if not pose_ok:
            return
        x, y, phi = (float(v) for v in pose)
        c, sn = math.cos(phi), math.sin(phi)
        centre = view.point(x, y)
        r_px = max(4, round(radius * s))
        pg.draw.circle(surf, _CHASSIS, centre, r_px)
        pg.draw.circle(surf, _OUTLINE, centre, r_px, 2)
        pg.draw.line(surf, _OUTLINE, centre, view.point(x + radius * c, y + radius * sn), 3)

        # wheels: bars along d_i = (sin α_i, −cos α_i) rotated by φ, centred on the contact point
        alpha = np.arctan2(wheel_pos[:, 1], wheel_pos[:, 0])
        d_body = np.stack([np.sin(alpha), -np.cos(alpha)], axis=1)
        rot = np.array([[c, -sn], [sn, c]])
        centres = pose[:2] + wheel_pos @ rot.T
        d_world = d_body @ rot.T
        n_world = np.stack([-d_world[:, 1], d_world[:, 0]], axis=1)
        half_len = max(0.3 * radius, 4.0 / s)
        half_w = max(0.08 * radius, 2.0 / s)
        for i in range(len(wheel_pos)):
            corners = np.array(
                [
                    centres[i] + sa * half_len * d_world[i] + sb * half_w * n_world[i]
                    for sa, sb in ((1, 1), (1, -1), (-1, -1), (-1, 1))
                ]
            )
            px = np.rint(view.to_pixel(corners)).astype(int).tolist()
            pg.draw.polygon(surf, speed_colour(abs(float(measured[i])) / limit), px)
            pg.draw.polygon(surf, _OUTLINE, px, 1)

    def _draw_ref_marker(self, surf: Any, view: ArenaView, ref: FloatArray, r_px: int) -> None:
        pg = self._pg
        x, y, phi = (float(v) for v in ref)
        centre = view.point(x, y)
        pg.draw.circle(surf, _REF, centre, r_px, 2)
        length = 2.2 * r_px / view.px_per_m
        tip = np.array([x + length * math.cos(phi), y + length * math.sin(phi)])
        pg.draw.line(surf, _REF, centre, view.point(*tip), 2)
        back = 0.6 * r_px / view.px_per_m
        head = [
            tip,
            tip + back * np.array([-math.cos(phi - 0.5), -math.sin(phi - 0.5)]),
            tip + back * np.array([-math.cos(phi + 0.5), -math.sin(phi + 0.5)]),
        ]
        pg.draw.polygon(surf, _REF, np.rint(view.to_pixel(np.array(head))).astype(int).tolist())

    # ------------------------------------------------------------------ telemetry
    def _draw_panel(
        self,
        surf: Any,
        scene: Mapping[str, Any],
        e_pos: float,
        e_heading: float,
        clipped: bool,
        measured: FloatArray,
        commanded: FloatArray,
        limit: float,
    ) -> None:
        pg = self._pg
        hist = self._history
        pg.draw.rect(surf, RED if clipped else _FLAG_OFF, self._flag.tuple())
        if self._font is not None:
            t = float(scene.get("t", 0.0))
            step = scene.get("step")
            lines = (
                f"t = {t:7.2f} s" + ("" if step is None else f"   step {int(step)}"),
                f"e_pos = {e_pos:.4f} m",
                f"e_heading = {e_heading:+.4f} rad ({math.degrees(e_heading):+.1f} deg)",
                f"mode: {scene.get('mode', '-')}",
                f"wheel limit = +/-{limit:.2f} rad/s",
            )
            x0, y0 = self._text_origin
            for i, line in enumerate(lines):
                self._text(surf, self._font, line, (x0, y0 + i * self._font_h()))
            if clipped:
                f = self._flag
                centre = (f.x + f.w // 2, f.y + f.h // 2)
                self._text(surf, self._font, "CLIPPED", centre, (255, 255, 255), centred=True)

        self._plot_series(surf, self._plot_epos, hist.e_pos[: hist.count], 1e-3, _TEXT)
        self._plot_series(surf, self._plot_ehead, hist.e_heading[: hist.count], 1e-3, _TEXT)
        self._plot_wheel_traces(surf, limit)
        self._plot_wheel_bars(surf, measured, commanded, limit)

    def _plot_series(
        self, surf: Any, r: _Rect, values: FloatArray, floor: float, colour: Colour
    ) -> None:
        finite = values[np.isfinite(values)]
        top = _nice_ceil(max(float(finite.max()) if finite.size else 0.0, floor))
        if self._small_font is not None:
            self._text(surf, self._small_font, f"{top:g}", (r.x - 32, r.y), _AXIS)
            self._text(surf, self._small_font, "0", (r.x - 32, r.y + r.h - 10), _AXIS)
        if values.size < 2:
            return
        xs = r.x + self._xs[: values.size] * (r.w - 1)
        ys = r.y + r.h - 1 - np.clip(values / top, 0.0, 1.0) * (r.h - 2)
        for run in _finite_runs(np.stack([xs, ys], axis=1)):
            self._pg.draw.lines(surf, colour, False, np.rint(run).astype(int).tolist(), 1)

    def _wheel_y(self, r: _Rect, fraction: float) -> int:
        """Row of ``fraction`` of the wheel plots' half range (1 = top, −1 = bottom)."""
        return round(r.y + (r.h - 1) * 0.5 * (1.0 - fraction))

    def _wheel_rows(self, r: _Rect, speeds: FloatArray, limit: float) -> FloatArray:
        f = np.clip(speeds / (WHEEL_PLOT_RANGE * limit), -1.0, 1.0)
        return np.asarray(r.y + (r.h - 1) * 0.5 * (1.0 - f), dtype=np.float64)

    def _plot_wheel_traces(self, surf: Any, limit: float) -> None:
        pg = self._pg
        r = self._plot_wheels
        hist = self._history
        m = hist.count
        if self._small_font is not None:
            top = self._wheel_y(r, 1.0 / WHEEL_PLOT_RANGE)
            bottom = self._wheel_y(r, -1.0 / WHEEL_PLOT_RANGE)
            self._text(surf, self._small_font, f"{limit:.1f}", (r.x - 32, top - 6), _LIMIT)
            self._text(surf, self._small_font, f"{-limit:.1f}", (r.x - 32, bottom - 6), _LIMIT)
        if m < 1:
            return
        xs = r.x + self._xs[:m] * (r.w - 1)
        # clipping events as a red strip along the bottom edge
        clip = hist.clipped[:m]
        if clip.any():
            edges = np.flatnonzero(np.diff(np.concatenate(([0], clip.astype(np.int8), [0]))))
            for a, b in zip(edges[::2], edges[1::2], strict=True):
                x0 = round(xs[a])
                x1 = round(xs[b - 1])
                pg.draw.rect(surf, RED, (x0, r.y + r.h - 5, max(2, x1 - x0 + 1), 4))
        if m < 2:
            return
        for i in range(hist.n_wheels):
            colour = _WHEEL_TRACE[i % len(_WHEEL_TRACE)]
            cmd_pts = np.stack([xs, self._wheel_rows(r, hist.commanded[:m, i], limit)], axis=1)
            cmd_pts[~np.isfinite(hist.commanded[:m, i])] = np.nan
            for run in _finite_runs(cmd_pts):
                pg.draw.lines(
                    surf, _mix(colour, _PLOT_BG, 0.55), False, np.rint(run).astype(int).tolist(), 1
                )
            meas_pts = np.stack([xs, self._wheel_rows(r, hist.measured[:m, i], limit)], axis=1)
            meas_pts[~np.isfinite(hist.measured[:m, i])] = np.nan
            for run in _finite_runs(meas_pts):
                pg.draw.lines(surf, colour, False, np.rint(run).astype(int).tolist(), 2)

    def _plot_wheel_bars(
        self, surf: Any, measured: FloatArray, commanded: FloatArray, limit: float
    ) -> None:
        pg = self._pg
        r = self._plot_bars
        n = len(measured)
        if n == 0:
            return
        slot = r.w / n
        bar_w = max(3, round(slot * 0.45))
        y0 = self._wheel_y(r, 0.0)
        meas_rows = self._wheel_rows(r, measured, limit)
        cmd_rows = self._wheel_rows(r, commanded, limit)
        for i in range(n):
            cx = r.x + (i + 0.5) * slot
            x0 = round(cx - bar_w / 2)
            if math.isfinite(meas_rows[i]):
                ym = round(float(meas_rows[i]))
                colour = speed_colour(abs(float(measured[i])) / limit)
                pg.draw.rect(surf, colour, (x0, min(ym, y0), bar_w, abs(ym - y0) + 1))
            if math.isfinite(cmd_rows[i]):
                yc = round(float(cmd_rows[i]))
                tick_w = round(bar_w * 1.6)
                pg.draw.line(
                    surf, _OUTLINE, (round(cx - tick_w / 2), yc), (round(cx + tick_w / 2), yc), 3
                )

    # ------------------------------------------------------------------ text
    def _font_h(self) -> int:
        return int(self._font.get_linesize()) if self._font is not None else 0

    def _text(
        self,
        surf: Any,
        font: Any,
        text: str,
        pos: tuple[int, int],
        colour: Colour = _TEXT,
        *,
        centred: bool = False,
    ) -> None:
        """Blit ``text`` with its top-left (or centre) at ``pos``; never raises."""
        try:
            label = font.render(text, True, colour)
            surf.blit(label, label.get_rect(center=pos) if centred else pos)
        except Exception:  # a broken font must never break a frame; drop text from now on
            self._font = None
            self._small_font = None
