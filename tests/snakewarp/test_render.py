"""Pictures of synthetic gaits: files written, decodable, and showing what they should."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from snakewarp.render import (
    RenderError,
    _pick_side_axis,
    render_central_segment,
    render_gif,
    render_views,
)

RADIUS_M = 0.05
DT_S = 0.05
HEAD_RGB = np.array([217, 72, 15])


def sidewinder(steps: int = 40, n_segments: int = 8, lift_m: float = 0.06):
    """A sine-wave body along x drifting sideways (+y) with a travelling lift, head at +x.

    Returns segments [steps+1, n_segments, 3] m and com [steps+1, 3] m.
    """
    t = np.arange(steps + 1)[:, None] * DT_S
    s = (np.arange(n_segments)[::-1] - (n_segments - 1) / 2) * 2 * RADIUS_M
    phase = 2 * np.pi * (s[None] / (n_segments * 2 * RADIUS_M) - 0.8 * t)
    seg = np.empty((steps + 1, n_segments, 3))
    seg[..., 0] = s[None] + 0.0 * t
    seg[..., 1] = 0.1 * np.sin(phase) + 0.3 * t
    seg[..., 2] = RADIUS_M + lift_m * np.clip(np.cos(phase), 0.0, None)
    return seg, seg.mean(axis=1)


BOXES = np.array([[[-0.3, 0.5, 0.0], [0.3, 0.6, 0.05]], [[0.5, -0.2, 0.0], [0.6, 0.0, 0.02]]])


def _rgb(path) -> np.ndarray:
    with Image.open(path) as im:
        im.load()
        return np.asarray(im.convert("RGB"))


def _count_near(img: np.ndarray, rgb: np.ndarray, tol: int = 30) -> int:
    return int(np.sum(np.all(np.abs(img.astype(int) - rgb) <= tol, axis=-1)))


def test_views_write_top_and_side_pngs(tmp_path):
    seg, com = sidewinder()
    paths = render_views(
        seg, com, RADIUS_M, DT_S, out_dir=tmp_path / "v", stem="g", boxes=BOXES, title="t"
    )
    assert set(paths) == {"top", "side"}
    assert paths["top"] == tmp_path / "v" / "g_top.png"
    assert paths["side"] == tmp_path / "v" / "g_side.png"
    for p in paths.values():
        img = _rgb(p)
        assert img.shape[0] > 100 and img.shape[1] > 300
        # Heads (orange) and the centre-of-mass trail (near black) are drawn.
        assert _count_near(img, HEAD_RGB) > 20
        assert _count_near(img, np.array([26, 26, 26]), tol=20) > 20
    # Only the two PNGs: temporary files were renamed away.
    assert sorted(p.name for p in (tmp_path / "v").iterdir()) == ["g_side.png", "g_top.png"]


def test_views_fade_from_light_to_dark(tmp_path):
    seg, com = sidewinder()
    img = _rgb(render_views(seg, com, RADIUS_M, DT_S, out_dir=tmp_path, moments=3)["top"])
    light = _count_near(img, np.array([198, 219, 239]), tol=6)  # first moment
    dark = _count_near(img, np.array([8, 48, 107]), tol=6)  # last moment
    assert light > 200 and dark > 200


def test_views_single_moment_and_no_boxes(tmp_path):
    seg, com = sidewinder(steps=3)
    paths = render_views(seg, com, RADIUS_M, DT_S, out_dir=tmp_path, moments=1, side_axis="x")
    assert all(p.stat().st_size > 1000 for p in paths.values())


def test_side_axis_looks_across_travel():
    _, com = sidewinder()
    assert _pick_side_axis(com, "auto") == 1  # travel along +y: look from +x at the y-z plane
    turned = com[:, [1, 0, 2]]
    assert _pick_side_axis(turned, "auto") == 0
    with pytest.raises(RenderError, match="side_axis"):
        _pick_side_axis(com, "z")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"segments": np.zeros((5, 4))}, "segments"),
        ({"com": np.zeros((3, 3))}, "com"),
        ({"radius_m": 0.0}, "radius_m"),
        ({"dt_control_s": -1.0}, "dt_control_s"),
        ({"boxes": np.zeros((2, 3))}, "boxes"),
        ({"boxes": np.array([[[0, 0, 0.1], [1, 1, 0.0]]])}, r"boxes\[0\]"),
        ({"moments": 0}, "moments"),
    ],
)
def test_views_reject_bad_inputs(tmp_path, kwargs, match):
    seg, com = sidewinder(steps=4)
    args = {"segments": seg, "com": com, "radius_m": RADIUS_M, "dt_control_s": DT_S}
    args.update(kwargs)
    with pytest.raises(RenderError, match=match):
        render_views(**args, out_dir=tmp_path)


def test_views_reject_non_finite(tmp_path):
    seg, com = sidewinder(steps=4)
    seg[2, 1, 0] = np.nan
    with pytest.raises(RenderError, match=r"segments: non-finite value at index \(2, 1, 0\)"):
        render_views(seg, com, RADIUS_M, DT_S, out_dir=tmp_path)


def test_central_segment_figure(tmp_path):
    seg, com = sidewinder()
    out = render_central_segment(
        seg, com, DT_S, out_path=tmp_path / "fig10" / "cs.png", radius_m=RADIUS_M, title="t"
    )
    assert out == tmp_path / "fig10" / "cs.png"
    img = _rgb(out)
    assert img.shape[1] > img.shape[0] > 300  # two panels side by side
    assert _count_near(img, np.array([8, 48, 107]), tol=40) > 50  # the trajectory is drawn


def test_gif_has_one_frame_per_control_step(tmp_path):
    seg, com = sidewinder(steps=180, n_segments=15)
    out = render_gif(seg, com, RADIUS_M, DT_S, out_path=tmp_path / "g.gif", boxes=BOXES)
    assert out.stat().st_size < 3_000_000
    with Image.open(out) as im:
        assert im.n_frames == 181
        assert im.info["duration"] == 50
        assert im.size[0] <= 720 and im.size[1] <= 720
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(180)
        last = np.asarray(im.convert("RGB"))
    assert first.shape == last.shape
    assert np.mean(np.any(first != last, axis=-1)) > 0.002  # the body moved, the clock changed
    assert _count_near(last, HEAD_RGB) > 10


def test_gif_decimates_for_lower_fps_and_keeps_last_step(tmp_path):
    seg, com = sidewinder(steps=41)
    out = render_gif(seg, com, RADIUS_M, DT_S, out_path=tmp_path / "g.gif", fps=10, size=(320, 320))
    with Image.open(out) as im:
        assert im.n_frames == 22  # steps 0, 2, ..., 40 and the last one, 41
        assert im.info["duration"] == 100
        assert max(im.size) <= 320


def test_gif_shrinks_to_max_bytes(tmp_path):
    seg, com = sidewinder(steps=60)
    full = render_gif(seg, com, RADIUS_M, DT_S, out_path=tmp_path / "a.gif", size=(300, 300))
    budget = full.stat().st_size // 3
    small = render_gif(
        seg, com, RADIUS_M, DT_S, out_path=tmp_path / "b.gif", size=(300, 300), max_bytes=budget
    )
    assert small.stat().st_size <= budget
    with Image.open(full) as a, Image.open(small) as b:
        assert b.n_frames < a.n_frames


def test_gif_rejects_bad_options(tmp_path):
    seg, com = sidewinder(steps=4)
    with pytest.raises(RenderError, match="fps"):
        render_gif(seg, com, RADIUS_M, DT_S, out_path=tmp_path / "g.gif", fps=0)
    with pytest.raises(RenderError, match="size"):
        render_gif(seg, com, RADIUS_M, DT_S, out_path=tmp_path / "g.gif", size=(10, 10))
