"""USD export: the stage reopens with one animated sphere per segment, one cube per box."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from snakewarp.render import RenderError
from snakewarp.usd import write_usd

RADIUS_M = 0.05
DT_S = 0.05
BOXES = np.array([[[-0.3, 0.5, 0.0], [0.3, 0.6, 0.05]], [[0.5, -0.2, 0.0], [0.6, 0.0, 0.02]]])


def trajectory(steps: int = 12, n_segments: int = 6) -> np.ndarray:
    """A wave along x moving sideways: [steps+1, n_segments, 3] m."""
    t = np.arange(steps + 1)[:, None] * DT_S
    s = np.arange(n_segments)[::-1] * 2 * RADIUS_M
    seg = np.empty((steps + 1, n_segments, 3))
    seg[..., 0] = s[None] + 0.0 * t
    seg[..., 1] = 0.1 * np.sin(5 * s[None] - 4 * t) + 0.3 * t
    seg[..., 2] = RADIUS_M + 0.02 * np.clip(np.cos(5 * s[None] - 4 * t), 0, None)
    return seg


def test_missing_pxr_names_the_extra(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pxr", None)  # makes `from pxr import ...` fail
    with pytest.raises(ImportError, match=r"pip install snakewarp\[usd\]"):
        write_usd(trajectory(), RADIUS_M, DT_S, None, tmp_path / "g.usda")


@pytest.mark.parametrize("suffix", [".usda", ".usdc", ".usd"])
def test_stage_reopens_with_animated_spheres_and_boxes(tmp_path, suffix):
    Usd = pytest.importorskip("pxr.Usd")
    UsdGeom = pytest.importorskip("pxr.UsdGeom")
    seg = trajectory()
    out = write_usd(seg, RADIUS_M, DT_S, BOXES, tmp_path / f"gait{suffix}")
    assert out == tmp_path / f"gait{suffix}"
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary left behind

    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetTimeCodesPerSecond() == pytest.approx(1 / DT_S)
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, 12)
    assert stage.GetDefaultPrim().GetPath() == "/World"

    prims = list(stage.Traverse())
    spheres = [p for p in prims if p.IsA(UsdGeom.Sphere)]
    cubes = [p for p in prims if p.IsA(UsdGeom.Cube)]
    meshes = [p for p in prims if p.IsA(UsdGeom.Mesh)]
    assert len(spheres) == 6 and len(cubes) == 2 and len(meshes) == 1
    for s, prim in enumerate(spheres):
        assert prim.GetName() == f"Segment_{s:02d}"
        assert UsdGeom.Sphere(prim).GetRadiusAttr().Get() == pytest.approx(RADIUS_M)
        ops = UsdGeom.Xformable(prim).GetOrderedXformOps()
        assert ops[0].GetAttr().GetNumTimeSamples() == 13
        for k in (0, 7, 12):
            p = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(k).ExtractTranslation()
            np.testing.assert_allclose(list(p), seg[k, s], atol=1e-9)
    for i, prim in enumerate(cubes):
        box = UsdGeom.Imageable(prim).ComputeWorldBound(0, UsdGeom.Tokens.default_)
        r = box.ComputeAlignedRange()
        np.testing.assert_allclose(list(r.GetMin()), BOXES[i, 0], atol=1e-6)
        np.testing.assert_allclose(list(r.GetMax()), BOXES[i, 1], atol=1e-6)


def test_stage_without_boxes(tmp_path):
    Usd = pytest.importorskip("pxr.Usd")
    UsdGeom = pytest.importorskip("pxr.UsdGeom")
    out = write_usd(trajectory(steps=3), RADIUS_M, 0.1, None, tmp_path / "g.usda")
    stage = Usd.Stage.Open(str(out))
    assert not any(p.IsA(UsdGeom.Cube) for p in stage.Traverse())
    assert stage.GetTimeCodesPerSecond() == pytest.approx(10.0)


def test_rejects_bad_suffix_and_shapes(tmp_path):
    pytest.importorskip("pxr")
    with pytest.raises(RenderError, match="path"):
        write_usd(trajectory(), RADIUS_M, DT_S, None, tmp_path / "g.png")
    with pytest.raises(RenderError, match="segments"):
        write_usd(np.zeros((3, 4)), RADIUS_M, DT_S, None, tmp_path / "g.usda")
