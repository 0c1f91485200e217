"""The pygame calls that paint a scene onto a surface: the arena, the robot, the telemetry.

The functions take the pygame module (``pg``) and a surface of
:class:`omni_gym.envs.render.Renderer`, which owns both. Text is optional: :class:`Fonts` drops
a font that fails, so a frame is drawn without text rather than not at all.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from omni_gym.envs import drawing
from omni_gym.envs.scene import History, SceneFrame
from omni_gym.types import FloatArray


def load_font(pg: Any, size: int) -> Any | None:
    """The default pygame font at ``size`` px, or None when fonts are unavailable."""
    try:
        pg.font.init()
        font = pg.font.Font(None, size)
        font.render("0", True, drawing.TEXT)
    except Exception:  # pygame.font may be missing, or SDL_ttf may fail without fonts
        return None
    return font


class Fonts:
    """The frame's two fonts, sized for a frame ``height`` pixels high (None: no text that size)."""

    def __init__(self, pg: Any, height: int) -> None:
        self.main = load_font(pg, max(12, min(18, height // 34)))
        self.small = load_font(pg, max(11, min(15, height // 42)))

    def line_h(self) -> int:
        """Line height of the main font (0 without it)."""
        return int(self.main.get_linesize()) if self.main is not None else 0

    def text(
        self,
        surf: Any,
        font: Any,
        text: str,
        pos: tuple[int, int],
        colour: drawing.Colour = drawing.TEXT,
        *,
        centred: bool = False,
    ) -> None:
        """Blit ``text`` with its top-left (or centre) at ``pos``, if ``font``; never raises."""
        if font is None:
            return
        try:
            label = font.render(text, True, colour)
            surf.blit(label, label.get_rect(center=pos) if centred else pos)
        except Exception:  # a broken font must never break a frame; drop text from now on
            self.main = None
            self.small = None


def _pixels(points: FloatArray) -> list[list[int]]:
    """Integer pixels of float pixel coordinates, as pygame's polygon and lines take them."""
    out: list[list[int]] = np.rint(points).astype(int).tolist()
    return out


def paint_arena(
    pg: Any, surf: Any, view: drawing.ArenaView, frame: SceneFrame, history: History
) -> None:
    """The trail, the error vector, the reference marker, the chassis and its wheels."""
    s = view.px_per_m
    pose, ref_pose, size = frame.pose, frame.ref_pose, frame.size_m
    for run in drawing.finite_runs(view.to_pixel(history.trail[: history.trail_count])):
        pg.draw.lines(surf, drawing.TRAIL, False, _pixels(run), 1)

    ref_ok = bool(np.all(np.isfinite(ref_pose)))
    pose_ok = bool(np.all(np.isfinite(pose)))
    if ref_ok and pose_ok:
        pg.draw.line(surf, drawing.AXIS, view.point(*pose[:2]), view.point(*ref_pose[:2]), 1)
    if ref_ok:
        r_px = max(5, round(0.4 * size * s))
        ref_centre = view.point(*ref_pose[:2])
        pg.draw.circle(surf, drawing.REF, ref_centre, r_px, 2)
        tip, head = drawing.heading_arrow(ref_pose, r_px, s)
        pg.draw.line(surf, drawing.REF, ref_centre, view.point(*tip), 2)
        pg.draw.polygon(surf, drawing.REF, _pixels(view.to_pixel(head)))
    if not pose_ok:
        return
    x, y, phi = (float(v) for v in pose)
    centre = view.point(x, y)
    if frame.chassis_box is None:
        r_px = max(4, round(frame.radius * s))
        pg.draw.circle(surf, drawing.CHASSIS, centre, r_px)
        pg.draw.circle(surf, drawing.OUTLINE, centre, r_px, 2)
    else:
        box = _pixels(view.to_pixel(drawing.chassis_corners(pose, frame.chassis_box)))
        pg.draw.polygon(surf, drawing.CHASSIS, box)
        pg.draw.polygon(surf, drawing.OUTLINE, box, 2)
    heading = view.point(x + size * math.cos(phi), y + size * math.sin(phi))
    pg.draw.line(surf, drawing.OUTLINE, centre, heading, 3)
    wheels = drawing.wheel_outlines(frame, s)
    for (corners, rollers), speed in zip(wheels, frame.measured, strict=True):
        px = _pixels(view.to_pixel(corners))
        pg.draw.polygon(surf, drawing.speed_colour(abs(float(speed)) / frame.limit), px)
        for a, b in rollers:
            pg.draw.line(surf, drawing.OUTLINE, view.point(*a), view.point(*b), 1)
        pg.draw.polygon(surf, drawing.OUTLINE, px, 1)


def paint_panel(
    pg: Any, surf: Any, layout: drawing.Layout, fonts: Fonts, frame: SceneFrame, history: History
) -> None:
    """The status text, the ``CLIPPED`` flag, the error plots and the wheel-speed plots."""
    flag = layout.flag
    pg.draw.rect(surf, drawing.RED if frame.clipped else drawing.FLAG_OFF, flag)
    x0, y0 = layout.text_origin
    status = (
        f"t = {frame.t:7.2f} s" + ("" if frame.step is None else f"   step {frame.step}"),
        f"e_pos = {frame.e_pos:.4f} m",
        f"e_heading = {frame.e_heading:+.4f} rad ({math.degrees(frame.e_heading):+.1f} deg)",
        f"mode: {frame.mode}",
        f"wheel limit = +/-{frame.limit:.2f} rad/s",
    )
    for i, line in enumerate(status):
        fonts.text(surf, fonts.main, line, (x0, y0 + i * fonts.line_h()))
    if frame.clipped:
        centre = (flag.x + flag.w // 2, flag.y + flag.h // 2)
        fonts.text(surf, fonts.main, "CLIPPED", centre, (255, 255, 255), centred=True)

    n = history.count
    _plot_series(pg, surf, fonts, layout.plot_epos, history.e_pos[:n], history.xs)
    _plot_series(pg, surf, fonts, layout.plot_ehead, history.e_heading[:n], history.xs)
    _plot_wheel_traces(pg, surf, fonts, layout.plot_wheels, history, frame.limit)
    _plot_wheel_bars(pg, surf, layout.plot_bars, frame)


def _plot_series(
    pg: Any, surf: Any, fonts: Fonts, r: drawing.Rect, values: FloatArray, xs: FloatArray
) -> None:
    finite = values[np.isfinite(values)]
    top = drawing.nice_ceil(max(float(finite.max()) if finite.size else 0.0, 1e-3))
    fonts.text(surf, fonts.small, f"{top:g}", (r.x - 32, r.y), drawing.AXIS)
    fonts.text(surf, fonts.small, "0", (r.x - 32, r.y + r.h - 10), drawing.AXIS)
    px = r.x + xs[: values.size] * (r.w - 1)
    ys = r.y + r.h - 1 - np.clip(values / top, 0.0, 1.0) * (r.h - 2)
    for run in drawing.finite_runs(np.stack([px, ys], axis=1)):
        pg.draw.lines(surf, drawing.TEXT, False, _pixels(run), 1)


def _plot_wheel_traces(
    pg: Any, surf: Any, fonts: Fonts, r: drawing.Rect, history: History, limit: float
) -> None:
    m = history.count
    for sign in (1.0, -1.0):
        y = r.wheel_y(sign / drawing.WHEEL_PLOT_RANGE) - 6
        fonts.text(surf, fonts.small, f"{sign * limit:.1f}", (r.x - 32, y), drawing.LIMIT)
    xs = r.x + history.xs[:m] * (r.w - 1)
    # clipping events as a red strip along the bottom edge
    for a, b in drawing.true_runs(history.clipped[:m]):
        x0, x1 = round(xs[a]), round(xs[b - 1])
        pg.draw.rect(surf, drawing.RED, (x0, r.y + r.h - 5, max(2, x1 - x0 + 1), 4))
    for i in range(history.n_wheels):
        colour = drawing.WHEEL_TRACE[i % len(drawing.WHEEL_TRACE)]
        pale = drawing.mix(colour, drawing.PLOT_BG, 0.55)
        for speeds, trace_colour, width in (
            (history.commanded[:m, i], pale, 1),  # command: thin, pale
            (history.measured[:m, i], colour, 2),
        ):
            pts = np.stack([xs, r.wheel_rows(speeds, limit)], axis=1)
            pts[~np.isfinite(speeds)] = np.nan
            for run in drawing.finite_runs(pts):
                pg.draw.lines(surf, trace_colour, False, _pixels(run), width)


def _plot_wheel_bars(pg: Any, surf: Any, r: drawing.Rect, frame: SceneFrame) -> None:
    measured, limit = frame.measured, frame.limit
    n = len(measured)
    slot = r.w / max(n, 1)
    bar_w = max(3, round(slot * 0.45))
    tick_w = round(bar_w * 1.6)
    y0 = r.wheel_y(0.0)
    meas_rows = r.wheel_rows(measured, limit)
    cmd_rows = r.wheel_rows(frame.commanded, limit)
    for i in range(n):
        cx = r.x + (i + 0.5) * slot
        x0 = round(cx - bar_w / 2)
        if math.isfinite(meas_rows[i]):
            ym = round(float(meas_rows[i]))
            colour = drawing.speed_colour(abs(float(measured[i])) / limit)
            pg.draw.rect(surf, colour, (x0, min(ym, y0), bar_w, abs(ym - y0) + 1))
        if math.isfinite(cmd_rows[i]):
            yc = round(float(cmd_rows[i]))
            x_lo, x_hi = round(cx - tick_w / 2), round(cx + tick_w / 2)
            pg.draw.line(surf, drawing.OUTLINE, (x_lo, yc), (x_hi, yc), 3)


__all__ = ["Fonts", "load_font", "paint_arena", "paint_panel"]
