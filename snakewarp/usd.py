"""Export a Snakebot trajectory as an animated USD stage (for usdview, Omniverse, Blender).

Needs ``usd-core`` (``pip install snakewarp[usd]``); everything else in snakewarp works without it.

Stage layout (Z up, metres, one time code per control step)::

    /World                  default prim (Xform)
    /World/Ground           square Mesh at z = 0 covering the trajectory
    /World/Snake/Segment_00 Sphere, translate op time-sampled at every step (00 = head)
    ...
    /World/Obstacles/Box_000  Cube of size 1, translated to the box centre and scaled to its size
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from snakewarp.render import RenderError, _check_inputs

__all__ = ["USD_INSTALL_HINT", "write_usd"]

USD_INSTALL_HINT = "pip install snakewarp[usd]  (or: pip install usd-core)"

_HEAD_RGB = (0.85, 0.28, 0.06)
_BODY_RGB = (0.17, 0.42, 0.69)
_BOX_RGB = (0.85, 0.78, 0.66)
_GROUND_RGB = (0.62, 0.62, 0.62)


def _import_pxr():
    try:
        from pxr import Gf, Usd, UsdGeom, Vt
    except ImportError as exc:
        raise ImportError(
            f"writing a USD stage needs the 'pxr' module of usd-core: {USD_INSTALL_HINT}"
        ) from exc
    return Gf, Usd, UsdGeom, Vt


def write_usd(
    segments: np.ndarray,
    radius_m: float,
    dt_control_s: float,
    boxes: np.ndarray | None,
    path: str | os.PathLike,
) -> Path:
    """Write the gait as a USD stage; returns ``path``.

    segments [steps+1, n_segments, 3] m (segment 0 = head), boxes [n_boxes, 2, 3] m (min, max
    corners) or None. Time code k is control step k; timeCodesPerSecond = 1 / dt_control_s, so the
    stage plays in real time. The format follows the suffix: ``.usda`` text, ``.usd``/``.usdc``
    binary crate. Raises ImportError naming ``pip install snakewarp[usd]`` without usd-core.
    """
    Gf, Usd, UsdGeom, Vt = _import_pxr()
    seg, _, bx = _check_inputs(segments, None, radius_m, dt_control_s, boxes)
    out = Path(path)
    if out.suffix not in (".usd", ".usda", ".usdc"):
        raise RenderError(f"path: expected a .usd, .usda or .usdc file name, got {str(out)!r}")
    out.parent.mkdir(parents=True, exist_ok=True)

    n_times, n_segments, _ = seg.shape
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetTimeCodesPerSecond(1.0 / dt_control_s)
    stage.SetFramesPerSecond(1.0 / dt_control_s)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(n_times - 1)

    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())

    # Ground: a rectangle under the body's whole path and the obstacles, half a body length
    # beyond them.
    margin = radius_m * n_segments
    lo = seg[..., :2].reshape(-1, 2).min(axis=0) - margin
    hi = seg[..., :2].reshape(-1, 2).max(axis=0) + margin
    if len(bx):
        lo = np.minimum(lo, bx[:, 0, :2].min(axis=0))
        hi = np.maximum(hi, bx[:, 1, :2].max(axis=0))
    ground = UsdGeom.Mesh.Define(stage, "/World/Ground")
    ground.CreatePointsAttr(
        Vt.Vec3fArray(
            [
                Gf.Vec3f(float(lo[0]), float(lo[1]), 0.0),
                Gf.Vec3f(float(hi[0]), float(lo[1]), 0.0),
                Gf.Vec3f(float(hi[0]), float(hi[1]), 0.0),
                Gf.Vec3f(float(lo[0]), float(hi[1]), 0.0),
            ]
        )
    )
    ground.CreateFaceVertexCountsAttr(Vt.IntArray([4]))
    ground.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2, 3]))
    ground.CreateNormalsAttr(Vt.Vec3fArray([Gf.Vec3f(0, 0, 1)] * 4))
    ground.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    ground.CreateExtentAttr(
        Vt.Vec3fArray(
            [Gf.Vec3f(float(lo[0]), float(lo[1]), 0.0), Gf.Vec3f(float(hi[0]), float(hi[1]), 0.0)]
        )
    )
    ground.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*_GROUND_RGB)]))

    UsdGeom.Scope.Define(stage, "/World/Snake")
    for s in range(n_segments):
        sphere = UsdGeom.Sphere.Define(stage, f"/World/Snake/Segment_{s:02d}")
        sphere.CreateRadiusAttr(float(radius_m))
        sphere.CreateExtentAttr(
            Vt.Vec3fArray([Gf.Vec3f(-float(radius_m)), Gf.Vec3f(float(radius_m))])
        )
        colour = _HEAD_RGB if s == 0 else _BODY_RGB
        sphere.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*colour)]))
        translate = sphere.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble)
        attr = translate.GetAttr()
        for k in range(n_times):
            p = seg[k, s]
            attr.Set(Gf.Vec3d(float(p[0]), float(p[1]), float(p[2])), Usd.TimeCode(k))

    if len(bx):
        UsdGeom.Scope.Define(stage, "/World/Obstacles")
    for i, (bmin, bmax) in enumerate(bx):
        cube = UsdGeom.Cube.Define(stage, f"/World/Obstacles/Box_{i:03d}")
        cube.CreateSizeAttr(1.0)
        cube.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*_BOX_RGB)]))
        centre, extent = 0.5 * (bmin + bmax), np.maximum(bmax - bmin, 1e-9)
        cube.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*map(float, centre)))
        cube.AddScaleOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*map(float, extent)))

    # Export to a temporary name with the same suffix (it picks the format), then rename.
    tmp = out.with_name(f".{out.stem}.{os.getpid()}.tmp{out.suffix}")
    try:
        if not stage.GetRootLayer().Export(str(tmp)):
            raise OSError(f"{out}: USD export failed")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out
