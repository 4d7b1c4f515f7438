"""Opens a .usda written by `motes run` with the real USD library (usd-core) and checks it.

Usage: python read_usd.py FILE.usda PRIM_TYPE N_POINTS N_FRAMES [N_FACES]
Prints the first and last frame's first point; exits non-zero on any mismatch.
"""
import sys

from pxr import Usd, UsdGeom

path, prim_type, n_points, n_frames = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
stage = Usd.Stage.Open(path)
assert stage, f"cannot open {path}"
prim = stage.GetDefaultPrim()
assert prim and prim.GetTypeName() == prim_type, f"default prim {prim} is not a {prim_type}"
assert stage.GetStartTimeCode() == 0, stage.GetStartTimeCode()
assert stage.GetEndTimeCode() == n_frames - 1, (stage.GetEndTimeCode(), n_frames)
assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0, UsdGeom.GetStageMetersPerUnit(stage)
geom = UsdGeom.PointBased(prim)
points = geom.GetPointsAttr()
samples = points.GetTimeSamples()
assert len(samples) == n_frames, (len(samples), n_frames)
first, last = points.Get(samples[0]), points.Get(samples[-1])
assert len(first) == n_points and len(last) == n_points, (len(first), n_points)
extent = geom.GetExtentAttr().Get(samples[-1])
lo, hi = extent[0], extent[1]
for p in last:
    for k in range(3):
        assert lo[k] - 1e-6 <= p[k] <= hi[k] + 1e-6, (p, lo, hi)
if prim_type == "Points":
    widths = UsdGeom.Points(prim).GetWidthsAttr().Get()
    expected = UsdGeom.Points.ComputeExtent(last, widths)
    for k in range(3):
        assert abs(expected[0][k] - lo[k]) < 1e-6 and abs(expected[1][k] - hi[k]) < 1e-6, (expected, lo, hi)
if prim_type == "Mesh":
    mesh = UsdGeom.Mesh(prim)
    counts = mesh.GetFaceVertexCountsAttr().Get()
    indices = mesh.GetFaceVertexIndicesAttr().Get()
    assert len(counts) == int(sys.argv[5]), (len(counts), sys.argv[5])
    assert sum(counts) == len(indices) and max(indices) < n_points
print(f"ok {path}: {prim_type}, {n_points} points, {n_frames} frames, first {tuple(first[0])}, last {tuple(last[0])}")
