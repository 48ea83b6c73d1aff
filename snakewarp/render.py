"""Pictures of a Snakebot gait from plain trajectory arrays (no physics needed).

Inputs everywhere:

* ``segments``: float [steps+1, n_segments, 3], sphere centres in metres (z up, ground at z=0),
  row k sampled at time k * ``dt_control_s``; segment 0 is the head;
* ``com``: float [steps+1, 3], centre of mass in metres;
* ``boxes``: float [n_boxes, 2, 3], axis-aligned obstacles as (min corner, max corner), metres.

Outputs (all written atomically: temp file, then rename):

* :func:`render_views`: top (x-y) and side view PNGs of the body at several moments with the trail
  of the centre of mass, as the paper's Figures 5d-g, 9, 11 and 13;
* :func:`render_central_segment`: trajectory of the central segment around the centre of mass,
  as the paper's Figure 10;
* :func:`render_gif`: an animated top + side view of the whole trial.

Matplotlib is used through its object API with the Agg canvas, so the global backend and pyplot
state are left alone; the GIF is drawn with PIL directly for speed.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Literal

import numpy as np

__all__ = [
    "RenderError",
    "render_central_segment",
    "render_gif",
    "render_views",
]

# Colours shared by the still views and the GIF (hex for matplotlib, RGB tuples for PIL).
_BODY_LIGHT = "#c6dbef"
_BODY_DARK = "#08306b"
_COM_COLOUR = "#1a1a1a"
_HEAD_COLOUR = "#d9480f"
_BOX_FACE = "#d8c8a8"
_BOX_EDGE = "#8a7350"
_GROUND_FACE = "#ececec"
_GROUND_EDGE = "#7f7f7f"


class RenderError(ValueError):
    """An input array or option that cannot be drawn; the message names the argument."""


# --------------------------------------------------------------------------- input checks


def _check_inputs(
    segments: np.ndarray,
    com: np.ndarray | None,
    radius_m: float,
    dt_control_s: float,
    boxes: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Validate and convert to float64; returns (segments, com, boxes [n, 2, 3])."""
    seg = np.asarray(segments, dtype=np.float64)
    if seg.ndim != 3 or seg.shape[2] != 3 or seg.shape[0] < 1 or seg.shape[1] < 1:
        raise RenderError(
            f"segments: expected shape [steps+1, n_segments, 3], got {tuple(seg.shape)}"
        )
    if not np.all(np.isfinite(seg)):
        bad = np.argwhere(~np.isfinite(seg))[0]
        raise RenderError(f"segments: non-finite value at index {tuple(int(i) for i in bad)}")
    c = None
    if com is not None:
        c = np.asarray(com, dtype=np.float64)
        if c.shape != (seg.shape[0], 3):
            raise RenderError(
                f"com: expected shape {(seg.shape[0], 3)} to match segments, got {tuple(c.shape)}"
            )
        if not np.all(np.isfinite(c)):
            bad = np.argwhere(~np.isfinite(c))[0]
            raise RenderError(f"com: non-finite value at index {tuple(int(i) for i in bad)}")
    if not (math.isfinite(radius_m) and radius_m > 0):
        raise RenderError(f"radius_m: expected a positive number, got {radius_m!r}")
    if not (math.isfinite(dt_control_s) and dt_control_s > 0):
        raise RenderError(f"dt_control_s: expected a positive number, got {dt_control_s!r}")
    b = np.zeros((0, 2, 3)) if boxes is None else np.asarray(boxes, dtype=np.float64)
    if b.size == 0:
        b = np.zeros((0, 2, 3))
    if b.ndim != 3 or b.shape[1:] != (2, 3):
        raise RenderError(f"boxes: expected shape [n_boxes, 2, 3], got {tuple(b.shape)}")
    if not np.all(np.isfinite(b)):
        raise RenderError("boxes: non-finite corner coordinate")
    inverted = np.argwhere(np.any(b[:, 1] < b[:, 0], axis=1))
    if inverted.size:
        raise RenderError(f"boxes[{int(inverted[0, 0])}]: max corner below min corner")
    return seg, c, b


def _moment_indices(n_samples: int, moments: int) -> np.ndarray:
    """``moments`` evenly spaced sample indices from first to last (distinct, sorted)."""
    if moments < 1:
        raise RenderError(f"moments: expected at least 1, got {moments}")
    if moments == 1:
        return np.array([n_samples - 1])
    return np.unique(np.round(np.linspace(0, n_samples - 1, moments)).astype(int))


def _replace_atomically(tmp: Path, final: Path) -> Path:
    os.replace(tmp, final)
    return final


def _tmp_for(path: Path) -> Path:
    # Same suffix so writers that infer the format from the name still work.
    return path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")


# --------------------------------------------------------------------------- extents


def _view_window(
    seg: np.ndarray, radius_m: float, boxes: np.ndarray, axes: tuple[int, int]
) -> tuple[float, float, float, float]:
    """Axis limits (lo0, hi0, lo1, hi1) covering the body at all times and nearby boxes.

    Boxes far from the body (a long tunnel wall, say) are clipped to one body length around
    it, so they do not shrink the snake to a dot.
    """
    a, b = axes
    lo = seg[..., [a, b]].reshape(-1, 2).min(axis=0) - radius_m
    hi = seg[..., [a, b]].reshape(-1, 2).max(axis=0) + radius_m
    reach = 2.0 * radius_m * seg.shape[1]  # one body length
    if len(boxes):
        near = np.all(boxes[:, 1][:, [a, b]] >= lo - reach, axis=1) & np.all(
            boxes[:, 0][:, [a, b]] <= hi + reach, axis=1
        )
        if np.any(near):
            blo = np.maximum(boxes[near, 0][:, [a, b]].min(axis=0), lo - reach)
            bhi = np.minimum(boxes[near, 1][:, [a, b]].max(axis=0), hi + reach)
            lo, hi = np.minimum(lo, blo), np.maximum(hi, bhi)
    pad = 0.06 * float(np.max(hi - lo)) + radius_m
    return float(lo[0] - pad), float(hi[0] + pad), float(lo[1] - pad), float(hi[1] + pad)


def _side_window(
    seg: np.ndarray, radius_m: float, boxes: np.ndarray, h_axis: int
) -> tuple[float, float, float, float]:
    """Limits (lo_h, hi_h, lo_z, hi_z) of a side view; z starts a little below the ground."""
    lo_h, hi_h, _, _ = _view_window(seg, radius_m, boxes, (h_axis, 2))
    z_top = float(seg[..., 2].max()) + radius_m
    if len(boxes):
        near = (boxes[:, 1, h_axis] >= lo_h) & (boxes[:, 0, h_axis] <= hi_h)
        if np.any(near):
            z_top = max(z_top, float(boxes[near, 1, 2].max()))
    # Keep a readable strip even for a flat gait (equal aspect would otherwise make it a line).
    z_top = max(z_top + 2.0 * radius_m, 6.0 * radius_m)
    return lo_h, hi_h, -2.0 * radius_m, z_top


# --------------------------------------------------------------------------- still views


def _figure(width_in: float, height_in: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _time_colours(n: int) -> list:
    from matplotlib.colors import LinearSegmentedColormap

    cmap = LinearSegmentedColormap.from_list("snake_time", [_BODY_LIGHT, _BODY_DARK])
    return [cmap(v) for v in (np.linspace(0.0, 1.0, n) if n > 1 else [1.0])]


def _draw_circles(ax, centres_2d: np.ndarray, radius_m: float, face, edge, lw, zorder, alpha=1.0):
    from matplotlib.collections import EllipseCollection

    d = np.full(len(centres_2d), 2.0 * radius_m)
    coll = EllipseCollection(
        d,
        d,
        np.zeros(len(centres_2d)),
        units="xy",
        offsets=centres_2d,
        offset_transform=ax.transData,
        facecolors=[face],
        edgecolors=[edge],
        linewidths=lw,
        zorder=zorder,
        alpha=alpha,
    )
    ax.add_collection(coll)
    return coll


def _boxes_in_depth(seg: np.ndarray, radius_m: float, boxes: np.ndarray, depth_axis: int):
    """Boxes [m, 2, 3] overlapping the slab the body sweeps along ``depth_axis`` (side views).

    A wall well in front of or behind the body would otherwise cover the picture.
    """
    lo = float(seg[..., depth_axis].min()) - radius_m
    hi = float(seg[..., depth_axis].max()) + radius_m
    keep = (boxes[:, 1, depth_axis] >= lo) & (boxes[:, 0, depth_axis] <= hi)
    return boxes[keep]


def _draw_boxes(
    ax, boxes: np.ndarray, axes: tuple[int, int], order_axis: int, order_sign: float
) -> None:
    from matplotlib.colors import to_rgb
    from matplotlib.patches import Rectangle

    a, b = axes
    # Seen from above, taller boxes are darker so that stairs and piles read as such.
    tall = float(boxes[:, 1, 2].max()) if len(boxes) else 1.0
    light, dark = np.array(to_rgb(_BOX_FACE)), np.array(to_rgb(_BOX_EDGE))
    # Draw the box farthest from the viewer first so nearer/taller ones overlap it.
    for i in np.argsort(order_sign * boxes[:, 1, order_axis], kind="stable"):
        lo, hi = boxes[i, 0], boxes[i, 1]
        f = 0.55 * hi[2] / tall if order_axis == 2 and tall > 0 else 0.0
        ax.add_patch(
            Rectangle(
                (lo[a], lo[b]),
                hi[a] - lo[a],
                hi[b] - lo[b],
                facecolor=tuple(light + (dark - light) * f),
                edgecolor=_BOX_EDGE,
                linewidth=0.6,
                zorder=1,
            )
        )


def _trail_stride(com_2d: np.ndarray, trail_r: float) -> int:
    """Keep every n-th centre-of-mass sample so the trail reads as circles, not a line."""
    if len(com_2d) < 2:
        return 1
    mean_step = float(np.mean(np.linalg.norm(np.diff(com_2d, axis=0), axis=1)))
    if mean_step <= 0:
        return 1
    return max(1, math.ceil(3.0 * trail_r / mean_step))


def _snapshot_figure(
    seg: np.ndarray,
    com: np.ndarray,
    radius_m: float,
    dt_control_s: float,
    boxes: np.ndarray,
    idx: np.ndarray,
    axes: tuple[int, int],
    window: tuple[float, float, float, float],
    depth_axis: int,
    depth_sign: float,
    side: bool,
    title: str | None,
    width_in: float,
):
    """One projected view of the body at moments ``idx`` with the centre-of-mass trail.

    ``side`` selects the side-view styling: ground strip, time labels above the bodies and the
    legend below the axes (the axes are wide and flat); otherwise labels sit beyond the head and
    the legend on the right.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Rectangle

    a, b = axes
    names = "xyz"
    x0, x1, y0, y1 = window
    aspect = (y1 - y0) / (x1 - x0)
    if side:
        plot_w = width_in - 0.8
        height_in = float(np.clip(plot_w * aspect + 1.25 + (0.3 if title else 0.0), 1.8, 9.0))
    else:
        plot_w = width_in - 1.9
        height_in = float(np.clip(plot_w * aspect + 0.9 + (0.3 if title else 0.0), 2.4, 9.0))
    fig = _figure(width_in, height_in)
    ax = fig.add_subplot()
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"{names[a]} (m)")
    ax.set_ylabel(f"{names[b]} (m)")
    ax.grid(True, color="#e8e8e8", linewidth=0.5, zorder=0)
    ax.set_axisbelow(True)
    if title:
        ax.set_title(title, fontsize=10)
    if side:
        ax.add_patch(
            Rectangle(
                (x0, y0),
                x1 - x0,
                -y0,
                facecolor=_GROUND_FACE,
                edgecolor="#c4c4c4",
                hatch="///",
                linewidth=0,
                zorder=0.5,
            )
        )
        ax.axhline(0.0, color=_GROUND_EDGE, linewidth=0.8, zorder=0.6)
    if side:
        boxes = _boxes_in_depth(seg, radius_m, boxes, depth_axis)
    if len(boxes):
        _draw_boxes(ax, boxes, axes, depth_axis, depth_sign)

    colours = _time_colours(len(idx))
    # Side-view labels go above each body, unless neighbouring moments overlap horizontally.
    handles, labels = [], []
    # A side-view label sits above its body; it is only meaningful when the bodies stand apart.
    spans = np.stack([seg[idx, :, a].min(axis=1), seg[idx, :, a].max(axis=1)], axis=1)
    apart = bool(np.all(spans[1:, 0] - spans[:-1, 1] > 0.0)) or bool(
        np.all(spans[:-1, 0] - spans[1:, 1] > 0.0)
    )
    for k, (i, colour) in enumerate(zip(idx, colours)):
        body = seg[i]
        # Far segments first so that nearer (or higher, seen from above) ones overlap them.
        order = np.argsort(depth_sign * body[:, depth_axis], kind="stable")
        edge = tuple(0.55 * c for c in colour[:3]) + (1.0,)
        _draw_circles(ax, body[order][:, [a, b]], radius_m, colour, edge, 0.5, 2 + k)
        head = body[0, [a, b]]
        head_z = 2 + k + (0.5 if not side else 0.0)
        ax.add_patch(Circle(head, 0.35 * radius_m, color=_HEAD_COLOUR, zorder=head_z, lw=0))
        t = float(i * dt_control_s)
        label = f"{t:.2f} s"
        handles.append(
            Line2D(
                [],
                [],
                marker="o",
                linestyle="none",
                markersize=8,
                markerfacecolor=colour,
                markeredgecolor=edge,
                label=label,
            )
        )
        if side and not apart:
            continue
        if side:
            places = [((com[i, a], float(body[:, 2].max()) + 2.0 * radius_m), "center", "center")]
        else:
            # Beyond the head, continuing the body's direction; else beyond the tail.
            places = [_beyond(body[:, [a, b]], 0, radius_m), _beyond(body[:, [a, b]], -1, radius_m)]
        (pos, ha, va) = places[0]
        ann = ax.annotate(
            label,
            pos,
            fontsize=7,
            ha=ha,
            va=va,
            zorder=50,
            color=_BODY_DARK,
            annotation_clip=True,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.75},
        )
        labels.append((ann, places))
    # The paper's "dark trailing circles": the centre of mass along the trial.
    trail_r = 0.2 * radius_m
    stride = _trail_stride(com[:, [a, b]], trail_r)
    trail = np.concatenate([com[::stride, [a, b]], com[-1:, [a, b]]])
    _draw_circles(ax, trail, trail_r, _COM_COLOUR, "white", 0.3, 40)
    handles.append(
        Line2D(
            [],
            [],
            marker="o",
            linestyle="none",
            markersize=4,
            markerfacecolor=_COM_COLOUR,
            markeredgecolor="white",
            markeredgewidth=0.3,
            label="centre of mass",
        )
    )
    handles.append(
        Line2D([], [], marker="o", linestyle="none", markersize=4, color=_HEAD_COLOUR, label="head")
    )
    if len(boxes):
        handles.append(
            Rectangle((0, 0), 1, 1, facecolor=_BOX_FACE, edgecolor=_BOX_EDGE, label="obstacle")
        )
    common = {"handles": handles, "fontsize": 7.5, "frameon": False, "handletextpad": 0.3}
    if side or aspect < 0.4:
        fig.legend(
            loc="outside lower center", ncol=min(len(handles), 5), columnspacing=1.0, **common
        )
    else:
        fig.legend(loc="outside right center", title="time", title_fontsize=8, **common)
    _drop_overlapping(fig, labels)
    return fig


def _beyond(body_2d: np.ndarray, end: int, radius_m: float):
    """Label place (xy, ha, va) just past the head (end=0) or tail (end=-1) of a body [n, 2]."""
    inner = body_2d[min(1, len(body_2d) - 1)] if end == 0 else body_2d[max(-2, -len(body_2d))]
    away = body_2d[end] - inner
    norm = float(np.hypot(*away))
    away = away / norm if norm > 1e-9 else np.array([0.0, 1.0])
    ha = "left" if away[0] > 0.38 else "right" if away[0] < -0.38 else "center"
    va = "bottom" if away[1] > 0.38 else "top" if away[1] < -0.38 else "center"
    return tuple(body_2d[end] + away * 1.5 * radius_m), ha, va


def _drop_overlapping(fig, labels: list) -> None:
    """Move each time label to its first place that overlaps no label already kept, or hide it.

    The last moment is placed first (its body is drawn on top, so it is the one visible where
    moments overlap), then the first, then the rest; a hidden label's moment keeps its colour in
    the legend.
    """
    if not labels:
        return
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    n = len(labels)
    order = [n - 1, *([0] if n > 1 else []), *range(1, n - 1)]
    kept = []
    for k in order:
        ann, places = labels[k]
        for pos, ha, va in places:
            ann.xy = pos
            ann.set_horizontalalignment(ha)
            ann.set_verticalalignment(va)
            box = ann.get_window_extent(renderer).expanded(1.08, 1.15)
            if not any(box.overlaps(other) for other in kept):
                kept.append(box)
                break
        else:
            ann.set_visible(False)


def _pick_side_axis(com: np.ndarray, side_axis: str) -> int:
    if side_axis == "x":
        return 0
    if side_axis == "y":
        return 1
    if side_axis == "auto":
        # Look across the direction of travel, so successive moments stand apart.
        d = np.abs(com[-1, :2] - com[0, :2])
        return 0 if d[0] >= d[1] else 1
    raise RenderError(f"side_axis: expected 'auto', 'x' or 'y', got {side_axis!r}")


def _save(fig, path: Path, dpi: int) -> Path:
    tmp = _tmp_for(path)
    try:
        fig.savefig(
            tmp,
            dpi=dpi,
            format=path.suffix.lstrip(".") or "png",
            bbox_inches="tight",
            pad_inches=0.04,
            facecolor="white",
        )
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return _replace_atomically(tmp, path)


def render_views(
    segments: np.ndarray,
    com: np.ndarray,
    radius_m: float,
    dt_control_s: float,
    *,
    out_dir: str | os.PathLike,
    stem: str = "gait",
    boxes: np.ndarray | None = None,
    moments: int = 6,
    title: str | None = None,
    side_axis: Literal["auto", "x", "y"] = "auto",
    dpi: int = 200,
    width_in: float = 7.0,
) -> dict[str, Path]:
    """Top (x-y) and side (x-z or y-z) views of the body at ``moments`` evenly spaced times.

    segments [steps+1, n_segments, 3] m, com [steps+1, 3] m, boxes [n_boxes, 2, 3] m (min, max
    corners). Bodies are circles of the true radius fading from light (start) to dark (end), each
    labelled with its time in s; small dark circles trace the centre of mass; an orange dot marks
    the head. ``side_axis`` is the horizontal axis of the side view; "auto" takes the one across
    the net travel (x for travel along y), so the moments do not hide one another. Writes
    ``<out_dir>/<stem>_top.png`` and ``<stem>_side.png``; returns ``{"top": .., "side": ..}``.
    """
    seg, c, bx = _check_inputs(segments, com, radius_m, dt_control_s, boxes)
    h = _pick_side_axis(c, side_axis)
    idx = _moment_indices(seg.shape[0], moments)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"top": out / f"{stem}_top.png", "side": out / f"{stem}_side.png"}

    fig = _snapshot_figure(
        seg,
        c,
        radius_m,
        dt_control_s,
        bx,
        idx,
        (0, 1),
        _view_window(seg, radius_m, bx, (0, 1)),
        depth_axis=2,
        depth_sign=1.0,
        side=False,
        title=f"{title} (top view)" if title else None,
        width_in=width_in,
    )
    _save(fig, paths["top"], dpi)
    # The x-z view looks from -y (far = large y), the y-z view from +x (far = small x); far
    # segments are drawn first.
    fig = _snapshot_figure(
        seg,
        c,
        radius_m,
        dt_control_s,
        bx,
        idx,
        (h, 2),
        _side_window(seg, radius_m, _boxes_in_depth(seg, radius_m, bx, 1 - h), h),
        depth_axis=1 - h,
        depth_sign=-1.0 if h == 0 else 1.0,
        side=True,
        title=f"{title} (side view)" if title else None,
        width_in=width_in,
    )
    _save(fig, paths["side"], dpi)
    return paths


# --------------------------------------------------------------------------- Figure 10


def _travel_direction(com: np.ndarray) -> np.ndarray:
    """Unit horizontal vector [3] of the net centre-of-mass displacement (x when it is ~0)."""
    d = com[-1, :2] - com[0, :2]
    n = float(np.hypot(*d))
    if n < 1e-6:
        return np.array([1.0, 0.0, 0.0])
    return np.array([d[0] / n, d[1] / n, 0.0])


def render_central_segment(
    segments: np.ndarray,
    com: np.ndarray,
    dt_control_s: float,
    *,
    out_path: str | os.PathLike,
    radius_m: float | None = None,
    title: str | None = None,
    dpi: int = 200,
) -> Path:
    """Figure 10: trajectory of the central segment (cs) around the centre of mass (cm).

    segments [steps+1, n_segments, 3] m, com [steps+1, 3] m. Left panel, side view: offset of cs
    from cm along the net direction of travel against its height offset above cm; right panel,
    top view: x and y offsets. The curve is coloured by time (s). The peak height of cs above the
    ground is printed in the side panel: it is what rises when a gait lifts its body to clear
    obstacles. ``radius_m`` (optional) draws the segment's size at the origin for scale.
    Returns the path of the PNG written.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.colors import LinearSegmentedColormap, Normalize

    seg, c, _ = _check_inputs(segments, com, radius_m or 1.0, dt_control_s, None)
    if c is None:
        raise RenderError("com: required")
    centre = seg.shape[1] // 2
    rel = seg[:, centre] - c
    u = _travel_direction(c)
    along = rel @ u
    t = np.arange(seg.shape[0]) * dt_control_s
    cmap = LinearSegmentedColormap.from_list("snake_time", [_BODY_LIGHT, _BODY_DARK])
    norm = Normalize(0.0, max(float(t[-1]), dt_control_s))

    fig = _figure(8.0, 3.8)
    ax_side, ax_top = fig.subplots(1, 2)
    heading = f"along travel ({u[0]:+.2f} x {u[1]:+.2f} y)"
    panels = (
        (ax_side, along, rel[:, 2], f"cs - cm, {heading} (m)", "cs - cm, z (m)", "side view"),
        (ax_top, rel[:, 0], rel[:, 1], "cs - cm, x (m)", "cs - cm, y (m)", "top view"),
    )
    for ax, h, v, xl, yl, name in panels:
        pts = np.stack([h, v], axis=1)
        lc = LineCollection(
            np.stack([pts[:-1], pts[1:]], axis=1),
            cmap=cmap,
            norm=norm,
            linewidths=1.6,
            capstyle="round",
            zorder=3,
        )
        lc.set_array(0.5 * (t[:-1] + t[1:]) if len(t) > 1 else t)
        ax.add_collection(lc)
        ax.plot(h[:1], v[:1], "o", ms=4, color=_BODY_LIGHT, mec=_BODY_DARK, mew=0.6, zorder=4)
        ax.plot(h[-1:], v[-1:], "o", ms=4, color=_BODY_DARK, zorder=4)
        ax.plot([0], [0], "+", ms=9, mew=1.4, color=_COM_COLOUR, zorder=5)
        ax.annotate("cm", (0, 0), xytext=(5, 4), textcoords="offset points", fontsize=8)
        if radius_m:
            from matplotlib.patches import Circle

            ax.add_patch(Circle((0, 0), radius_m, fill=False, ls=":", lw=0.6, ec="#888888"))
        # Square panels with equal scales: both axes get the larger span, centred on the data
        # and the cm.
        lo = np.array([min(h.min(), 0.0), min(v.min(), 0.0)])
        hi = np.array([max(h.max(), 0.0), max(v.max(), 0.0)])
        half = 0.5 * max(float(np.max(hi - lo)), 2.0 * (radius_m or 0.0), 1e-3) * 1.15
        mid = 0.5 * (lo + hi)
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(xl, fontsize=8.5)
        ax.set_ylabel(yl, fontsize=8.5)
        ax.set_title(name, fontsize=9.5)
        ax.grid(True, color="#e8e8e8", linewidth=0.5, zorder=0)
        ax.tick_params(labelsize=8)
    peak = float(seg[:, centre, 2].max())
    lift = peak - (radius_m or float(seg[0, centre, 2]))
    ax_side.text(
        0.02,
        0.97,
        f"peak height of cs above ground: {peak:.3f} m"
        + (f"\n(lifted {lift:.3f} m above resting)" if radius_m else ""),
        transform=ax_side.transAxes,
        va="top",
        fontsize=7.5,
        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "#cccccc", "alpha": 0.9},
        zorder=6,
    )
    cb = fig.colorbar(lc, ax=[ax_side, ax_top], shrink=0.8, pad=0.02)
    cb.set_label("time (s)", fontsize=8.5)
    cb.ax.tick_params(labelsize=8)
    fig.suptitle(
        (f"{title}: " if title else "") + f"central segment (#{centre}) around the centre of mass",
        fontsize=10,
    )
    path = Path(out_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return _save(fig, path, dpi)


# --------------------------------------------------------------------------- animated GIF


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def _mix(c0: tuple[int, int, int], c1: tuple[int, int, int], f: float) -> tuple[int, int, int]:
    return tuple(round(a + (b - a) * f) for a, b in zip(c0, c1))


def _font(px: int):
    from PIL import ImageFont

    try:
        from matplotlib import font_manager

        return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), px)
    except (OSError, ValueError, ImportError):
        return ImageFont.load_default(size=px)


class _Panel:
    """World (metres, two axes) -> pixel mapping of one view; y in pixels grows downwards."""

    def __init__(self, window, axes, origin_px, scale_px_per_m):
        self.h0, self.h1, self.v0, self.v1 = window
        self.axes = axes
        self.ox, self.oy = origin_px
        self.s = scale_px_per_m
        self.w = (self.h1 - self.h0) * self.s
        self.h = (self.v1 - self.v0) * self.s

    def px(self, pts: np.ndarray) -> np.ndarray:
        """pts [..., 3] metres -> [..., 2] pixels."""
        a, b = self.axes
        x = self.ox + (pts[..., a] - self.h0) * self.s
        y = self.oy + (self.v1 - pts[..., b]) * self.s
        return np.stack([x, y], axis=-1)


def render_gif(
    segments: np.ndarray,
    com: np.ndarray,
    radius_m: float,
    dt_control_s: float,
    *,
    out_path: str | os.PathLike,
    boxes: np.ndarray | None = None,
    fps: float = 20.0,
    size: tuple[int, int] = (720, 720),
    title: str | None = None,
    max_bytes: int = 3_000_000,
) -> Path:
    """Animated GIF of the gait: top view (x-y) above the side view (x-z) seen from -y.

    The two views are aligned on x and share one scale, as in an engineering drawing.

    segments [steps+1, n_segments, 3] m, com [steps+1, 3] m, boxes [n_boxes, 2, 3] m. Plays in real
    time at about ``fps`` frames per second: every ``max(1, round(1 / (fps * dt_control_s)))``-th
    control step is a frame (every step at the default 20 fps and 50 ms; the last step is always
    included), and the stride grows until the file is under ``max_bytes``. The image fits inside
    ``size`` = (width, height) pixels; the body is shaded by height (lighter = lifted), the head is
    orange, the centre-of-mass trail is dark, and the time stamp is drawn in the corner. Returns
    the path written.
    """
    from PIL import Image, ImageDraw

    seg, c, bx = _check_inputs(segments, com, radius_m, dt_control_s, boxes)
    if not (math.isfinite(fps) and fps > 0):
        raise RenderError(f"fps: expected a positive number, got {fps!r}")
    if len(size) != 2 or min(size) < 64:
        raise RenderError(f"size: expected (width, height) of at least 64 px, got {size!r}")
    h_axis = 0
    stride = max(1, round(1.0 / (fps * dt_control_s)))
    path = Path(out_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        frames, duration_ms = _gif_frames(
            seg, c, radius_m, dt_control_s, bx, stride, fps, size, title, h_axis, Image, ImageDraw
        )
        tmp = _tmp_for(path)
        try:
            frames[0].save(
                tmp,
                format="GIF",
                save_all=True,
                append_images=frames[1:],
                duration=duration_ms,
                loop=0,
                optimize=True,
                disposal=1,
            )
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        if tmp.stat().st_size <= max_bytes or len(frames) <= 2:
            return _replace_atomically(tmp, path)
        size_now = tmp.stat().st_size
        tmp.unlink()
        stride *= max(2, math.ceil(size_now / max_bytes))


def _gif_frames(
    seg, com, radius_m, dt_control_s, boxes, stride, fps, size, title, h_axis, Image, ImageDraw
):
    """Frames (palette images) and per-frame duration in ms; drawn 2x and downsampled."""
    ss = 2  # supersampling: PIL draws without anti-aliasing
    width, height = size
    margin, gap, header = 8, 8, 30
    top_win = _view_window(seg, radius_m, boxes, (0, 1))
    side_win = _side_window(
        seg, radius_m, _boxes_in_depth(seg, radius_m, boxes, 1 - h_axis), h_axis
    )
    # Both panels share one scale so that lengths compare across them.
    # Align the panels on x: both get the union of their x windows.
    x_lo, x_hi = min(top_win[0], side_win[0]), max(top_win[1], side_win[1])
    top_win = (x_lo, x_hi, top_win[2], top_win[3])
    side_win = (x_lo, x_hi, side_win[2], side_win[3])
    top_w, top_h = top_win[1] - top_win[0], top_win[3] - top_win[2]
    side_w, side_h = side_win[1] - side_win[0], side_win[3] - side_win[2]
    scale = min(
        (width - 2 * margin) / max(top_w, side_w),
        (height - header - gap - 2 * margin) / (top_h + side_h),
    )
    out_w = math.ceil(max(top_w, side_w) * scale) + 2 * margin
    out_h = math.ceil((top_h + side_h) * scale) + header + gap + 2 * margin
    S = scale * ss
    top = _Panel(top_win, (0, 1), (margin * ss, (header + margin) * ss), S)
    side = _Panel(side_win, (h_axis, 2), (margin * ss, top.oy + top.h + gap * ss), S)

    white, grid, frame_c = (255, 255, 255), (234, 234, 234), (150, 150, 150)
    box_face, box_edge = _rgb(_BOX_FACE), _rgb(_BOX_EDGE)
    body_low, body_high = _rgb("#2b6cb0"), _rgb(_BODY_LIGHT)
    body_edge, head_c, com_c = _rgb(_BODY_DARK), _rgb(_HEAD_COLOUR), _rgb(_COM_COLOUR)
    font = _font(14 * ss)
    small = _font(11 * ss)

    bg = Image.new("RGB", (out_w * ss, out_h * ss), white)
    d = ImageDraw.Draw(bg)
    step_m = _nice_step(max(top_w, side_w) / 6.0)
    for p in (top, side):
        x0, y0 = p.ox, p.oy
        for k in range(math.ceil(p.h0 / step_m), math.floor(p.h1 / step_m) + 1):
            x = p.ox + (k * step_m - p.h0) * p.s
            d.line([(x, y0), (x, y0 + p.h)], fill=grid, width=ss)
        for k in range(math.ceil(p.v0 / step_m), math.floor(p.v1 / step_m) + 1):
            y = p.oy + (p.v1 - k * step_m) * p.s
            d.line([(x0, y), (x0 + p.w, y)], fill=grid, width=ss)
    # Ground strip of the side view.
    gy = side.px(np.array([0.0, 0.0, 0.0]))[1]
    d.rectangle([side.ox, gy, side.ox + side.w, side.oy + side.h], fill=_rgb(_GROUND_FACE))
    d.line([(side.ox, gy), (side.ox + side.w, gy)], fill=_rgb(_GROUND_EDGE), width=2 * ss)
    side_boxes = _boxes_in_depth(seg, radius_m, boxes, 1 - h_axis)
    for p, bxs, depth_axis, sign in (
        (top, boxes, 2, 1.0),
        (side, side_boxes, 1 - h_axis, -1.0 if h_axis == 0 else 1.0),
    ):
        tall = float(bxs[:, 1, 2].max()) if len(bxs) else 1.0
        for i in np.argsort(sign * bxs[:, 1, depth_axis], kind="stable"):
            lo, hi = p.px(bxs[i, 0]), p.px(bxs[i, 1])
            # PIL does not clip: keep each rectangle inside its panel.
            x0, x1 = sorted((lo[0], hi[0]))
            y0, y1 = sorted((lo[1], hi[1]))
            x0, x1 = max(x0, p.ox), min(x1, p.ox + p.w)
            y0, y1 = max(y0, p.oy), min(y1, p.oy + p.h)
            if x1 <= x0 or y1 <= y0:
                continue
            # Seen from above, taller boxes are darker (as in the still views).
            f = 0.55 * bxs[i, 1, 2] / tall if p is top and tall > 0 else 0.0
            d.rectangle(
                [x0, y0, x1, y1], fill=_mix(box_face, box_edge, f), outline=box_edge, width=ss
            )
    for p, label in ((top, "top (x-y)"), (side, f"side ({'xy'[h_axis]}-z)")):
        d.rectangle([p.ox, p.oy, p.ox + p.w, p.oy + p.h], outline=frame_c, width=ss)
        at = (p.ox + 4 * ss, p.oy + 3 * ss)
        d.rectangle(d.textbbox(at, label, font=small), fill=white)
        d.text(at, label, fill=(110, 110, 110), font=small)
    # Scale bar in the top panel's lower right corner.
    bar = step_m * S
    bx1, by = top.ox + top.w - 10 * ss, top.oy + top.h - 10 * ss
    d.line([(bx1 - bar, by), (bx1, by)], fill=(60, 60, 60), width=3 * ss)
    d.text(
        (bx1 - bar / 2, by - 4 * ss), f"{step_m:g} m", fill=(60, 60, 60), font=small, anchor="md"
    )
    if title:
        d.text((margin * ss, 6 * ss), title, fill=(40, 40, 40), font=font)

    r_px = radius_m * S
    trail_r = max(1.2 * ss, 0.2 * r_px)
    z_rest, z_lift = radius_m, radius_m + 2.0 * radius_m  # colour ramp over two diameters
    side_depth = 1 - h_axis
    side_sign = -1.0 if h_axis == 0 else 1.0
    indices = list(range(0, seg.shape[0], stride))
    if indices[-1] != seg.shape[0] - 1:
        indices.append(seg.shape[0] - 1)
    com_top, com_side = top.px(com), side.px(com)
    frames, drawn_until = [], -1
    for i in indices:
        # The trail is permanent: draw it once onto the background.
        for j in range(drawn_until + 1, i + 1):
            for q in (com_top[j], com_side[j]):
                d.ellipse(
                    [q[0] - trail_r, q[1] - trail_r, q[0] + trail_r, q[1] + trail_r], fill=com_c
                )
        drawn_until = i
        im = bg.copy()
        di = ImageDraw.Draw(im)
        body = seg[i]
        lift = np.clip((body[:, 2] - z_rest) / (z_lift - z_rest), 0.0, 1.0)
        for p, key in ((top, body[:, 2]), (side, side_sign * body[:, side_depth])):
            pts = p.px(body)
            for k in np.argsort(key, kind="stable"):
                x, y = pts[k]
                fill = head_c if k == 0 else _mix(body_low, body_high, float(lift[k]))
                di.ellipse(
                    [x - r_px, y - r_px, x + r_px, y + r_px], fill=fill, outline=body_edge, width=ss
                )
        di.text(
            ((out_w - margin) * ss, 6 * ss),
            f"t = {i * dt_control_s:.2f} s",
            fill=(20, 20, 20),
            font=font,
            anchor="ra",
        )
        frames.append(im.reduce(ss))
    # One palette for all frames (sampled from the start, middle and end), so that colours stay
    # put between frames and the encoder only stores what changed.
    sample = Image.new("RGB", (out_w * 3, out_h))
    for k, f in enumerate((frames[0], frames[len(frames) // 2], frames[-1])):
        sample.paste(f, (k * out_w, 0))
    palette = sample.quantize(colors=96, method=Image.Quantize.MEDIANCUT)
    frames = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    duration_ms = round(1000.0 * stride * dt_control_s)
    return frames, duration_ms


def _nice_step(x: float) -> float:
    """The 1, 2 or 5 times a power of ten nearest below ``x`` (metres)."""
    if x <= 0:
        return 1.0
    e = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10**e <= x:
            return m * 10**e
    return 10**e
