"""The pygame surface and window that show the arena, the robot and its telemetry.

A :class:`Renderer` turns the env's scene dict (:meth:`omni_gym.envs.omni_track.OmniTrackEnv.scene`)
into a frame: a top-down view of the arena ``[-h, h]²`` (wheels coloured by measured
``|q̇_i| / q̇_max``) beside a telemetry panel (status, error and wheel-speed histories).
:mod:`~omni_gym.envs.drawing` computes the geometry, :mod:`~omni_gym.envs.scene` checks the scene
and keeps the history, :mod:`~omni_gym.envs.painting` paints; this module owns the surface, the
window and the cached static layer. pygame is imported only when a :class:`Renderer` is built.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from typing import Any, Final

import numpy as np
from gymnasium.error import DependencyNotInstalled

from omni_gym.envs import drawing
from omni_gym.envs.painting import Fonts, paint_arena, paint_panel
from omni_gym.envs.scene import History, SceneFrame
from omni_gym.types import FloatArray, Frame

#: Render modes a :class:`Renderer` accepts.
RENDER_MODES: Final = ("rgb_array", "human")

_PYGAME_MISSING: Final = 'pygame is not installed; install it with pip install "omni_gym[render]"'
#: Channel masks of a 24-bit surface whose bytes are R, G, B: its pixels3d view transposes to a
#: C-contiguous (H, W, 3) array, so copying a frame is a memcpy (a 32-bit surface's strided
#: view copies about 20x slower).
_RGB24_MASKS: Final = (
    (0xFF, 0xFF00, 0xFF0000, 0) if sys.byteorder == "little" else (0xFF0000, 0xFF00, 0xFF, 0)
)


def import_pygame() -> Any:
    """Import pygame quietly, or raise ``DependencyNotInstalled`` with the install hint."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:
        raise DependencyNotInstalled(_PYGAME_MISSING) from exc
    return pygame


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
            smaller than :data:`~omni_gym.envs.drawing.MIN_SIZE_PX`.
        gymnasium.error.DependencyNotInstalled: If pygame is not installed.
        RuntimeError: In ``human`` mode, if no display is available.

    Example:
        >>> import gymnasium as gym
        >>> import omni_gym  # noqa: F401
        >>> env = gym.make("OmniTrack-v0")
        >>> _ = env.reset(seed=0)
        >>> r = Renderer("rgb_array", size=(400, 300))
        >>> r.draw(env.unwrapped.scene()).shape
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
        if width < drawing.MIN_SIZE_PX[0] or height < drawing.MIN_SIZE_PX[1]:
            raise ValueError(
                f"size must be at least {drawing.MIN_SIZE_PX} pixels, got {tuple(size)}"
            )
        self.render_mode = render_mode
        self.fps = fps
        self.size = (width, height)
        pg = self._pg = import_pygame()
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
        self._history = History(history_len, trail_capacity=max(history_len, 4000))
        self._static: tuple[tuple[Any, ...], Any] | None = None
        fonts = self._fonts = Fonts(pg, height)
        line_h = fonts.line_h() if fonts.main is not None else None
        self._layout = drawing.Layout.fit(width, height, line_h, fonts.small is not None)

    @property
    def history_length(self) -> int:
        """Samples currently in the time-series history."""
        return self._history.count

    def arena_view(self, arena_half_size_m: float) -> drawing.ArenaView:
        """The world → pixel map of the arena ``[-h, h]²``, ``h = arena_half_size_m`` (m).

        Raises:
            ValueError: If ``arena_half_size_m`` is not finite and positive.
        """
        h, lay = drawing.checked_half_size(arena_half_size_m), self._layout
        return drawing.ArenaView(lay.arena.x, lay.arena.y, lay.arena.w, lay.arena_margin, h)

    def reset(self) -> None:
        """Clear the error and wheel-speed history (a new episode starts)."""
        self._history.reset()

    def draw(self, scene: Mapping[str, Any]) -> Frame | None:
        """Draw one scene.

        The scene is also appended to the history; drawing the same ``step`` twice replaces the
        sample, and a ``step`` lower than the previous one starts a new history.

        Args:
            scene: The env's scene dict (see the module docstring); ``chassis_box_m`` (None:
                a circle), ``wheel_cmd``, ``t``, ``e_pos``, ``e_heading``, ``clipped``,
                ``mode`` and ``step`` are optional.

        Returns:
            In ``rgb_array`` mode an ``(H, W, 3)`` uint8 frame (a copy); in ``human`` mode None.

        Raises:
            ValueError: If a required key is missing or has the wrong shape, or a value is
                impossible (:meth:`omni_gym.envs.scene.SceneFrame.parse`); it names the key.
            RuntimeError: If the renderer was closed.
        """
        if self._surface is None:
            raise RuntimeError("Renderer.draw() called after close()")
        frame = SceneFrame.parse(scene)
        view = self.arena_view(frame.arena_half_size_m)
        self._history.record(frame)
        pg, surf = self._pg, self._surface
        surf.blit(self._static_layer(view, frame.ref_path, frame.n_wheels), (0, 0))
        paint_arena(pg, surf, view, frame, self._history)
        paint_panel(pg, surf, self._layout, self._fonts, frame, self._history)
        if self.render_mode == "human":
            assert self._window is not None and self._clock is not None
            self._window.blit(surf, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self._clock.tick(self.fps)
            return None
        view3d = pg.surfarray.pixels3d(surf)
        image: Frame = np.array(np.transpose(view3d, (1, 0, 2)), dtype=np.uint8, order="C")
        del view3d  # unlocks the surface
        return image

    def close(self) -> None:
        """Release the surface and, in ``human`` mode, close the window (idempotent)."""
        if self._window is not None:
            self._pg.display.quit()
            self._window = None
            self._clock = None
        self._surface = None
        self._static = None

    def _static_layer(self, view: drawing.ArenaView, ref_path: FloatArray, n: int) -> Any:
        """The floor, grid, walls, reference path and plot frames, redrawn when they change."""
        key = (view.half_size_m, n, ref_path.shape, ref_path.tobytes())
        if self._static is not None and key == self._static[0]:
            return self._static[1]
        pg, lay, fonts = self._pg, self._layout, self._fonts
        surf = pg.Surface(self.size, 0, 24, _RGB24_MASKS)
        surf.fill(drawing.PANEL)
        pg.draw.rect(surf, drawing.FLOOR, lay.arena)
        h = view.half_size_m
        step = drawing.nice_ceil(h / 4.0)  # a 1-2-5 spacing, about eight cells per side
        k = math.floor(h / step)
        for g in (i * step for i in range(-k, k + 1)):
            pg.draw.line(surf, drawing.GRID, view.point(g, -h), view.point(g, h), 1)
            pg.draw.line(surf, drawing.GRID, view.point(-h, g), view.point(h, g), 1)
        lo, hi = view.point(-h, h), view.point(h, -h)
        pg.draw.rect(surf, drawing.WALL, (lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1]), 3)
        if fonts.small is not None:
            pos = (lo[0] + 6, hi[1] - 6 - fonts.small.get_linesize())
            fonts.text(surf, fonts.small, f"grid {step:g} m", pos, drawing.AXIS)
        for run in drawing.finite_runs(view.to_pixel(ref_path)):
            pg.draw.lines(surf, drawing.REF, False, np.rint(run).astype(int).tolist(), 2)

        titles = (
            (lay.plot_epos, "position error e_pos [m]"),
            (lay.plot_ehead, "|heading error| [rad]"),
            (lay.plot_wheels, "wheel speed [rad/s]: measured -, command thin"),
            (lay.plot_bars, "wheels now: measured bar, command tick"),
        )
        for r, title in titles:
            pg.draw.rect(surf, drawing.PLOT_BG, r)
            pg.draw.rect(surf, drawing.AXIS, r, 1)
            fonts.text(surf, fonts.main, title, (lay.panel.x + 6, r.y - fonts.line_h()))
        for r in (lay.plot_wheels, lay.plot_bars):
            for sign in (1.0, -1.0):
                yl = r.wheel_y(sign / drawing.WHEEL_PLOT_RANGE)
                pg.draw.line(surf, drawing.LIMIT, (r.x, yl), (r.x + r.w - 1, yl), 3)
            y0 = r.wheel_y(0.0)
            pg.draw.line(surf, drawing.AXIS, (r.x, y0), (r.x + r.w - 1, y0), 1)
        slot = lay.plot_bars.w / max(n, 1)
        for i in range(n):
            cx = round(lay.plot_bars.x + (i + 0.5) * slot)
            fonts.text(surf, fonts.small, f"{i}", (cx - 3, lay.plot_bars.y + 2), drawing.AXIS)
        self._static = (key, surf)
        return surf


__all__ = ["RENDER_MODES", "Renderer", "import_pygame"]
