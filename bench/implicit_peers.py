#!/usr/bin/env python3
"""Marching cubes peers on the fields bench/implicit_bench wrote: VTK's vtkFlyingEdges3D and
vtkMarchingCubes (python3-vtk9) and scikit-image's marching_cubes (python3-skimage), each the
best of a few runs on the same float32 samples; prints the Markdown table with Facet's and
OpenVDB's timings from facet.json.

    implicit_peers.py DIR [IMPLICIT_BENCH]

Facet's extraction time is measured again here, by `IMPLICIT_BENCH --extract` (default
build-bench/bench/implicit_bench) right before and right after Flying Edges on one thread,
and the better of the two is shown, so that a change in the machine's speed between the two
programs does not enter the ratio.
"""
import json
import subprocess
import sys
import time

import numpy as np
import vtk
from vtk.util import numpy_support
from skimage import measure


def best(reps, fn):
    t = 1e30
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        t = min(t, time.perf_counter() - t0)
    return t


def image(vol, spacing, origin):
    nz, ny, nx = vol.shape
    img = vtk.vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetSpacing(spacing, spacing, spacing)
    img.SetOrigin(*origin)
    arr = numpy_support.numpy_to_vtk(vol.ravel(), deep=True, array_type=vtk.VTK_FLOAT)
    img.GetPointData().SetScalars(arr)
    return img


def vtk_time(cls, img, reps, threads):
    vtk.vtkSMPTools.Initialize(threads)
    f = cls()
    f.SetInputData(img)
    f.SetValue(0, 0.0)
    f.ComputeNormalsOff()
    f.ComputeGradientsOff()
    f.ComputeScalarsOff()
    def run():
        f.Modified()
        f.Update()
    t = best(reps, run)
    return t, f.GetOutput().GetNumberOfCells()


def facet_time(exe, r, reps):
    nx, ny, nz = r["samples"]
    out = subprocess.run([exe, "--extract", r["raw"], str(nx), str(ny), str(nz), str(reps)],
                         check=True, capture_output=True, text=True).stdout.split()
    return float(out[0]), int(out[1])


def main():
    d = sys.argv[1]
    exe = sys.argv[2] if len(sys.argv) > 2 else "build-bench/bench/implicit_bench"
    rows = json.load(open(d + "/facet.json"))
    backend = vtk.vtkSMPTools.GetBackend()
    print("| marching cubes | grid | triangles | Facet (1 thread) | Flying Edges 1 thread | Flying Edges all | vtkMarchingCubes | skimage | OpenVDB 1 thread | OpenVDB all | Facet / Flying Edges (1 thread) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "raw" not in r:
            continue  # a scene-meshing row
        nx, ny, nz = r["samples"]
        vol = np.fromfile(r["raw"], dtype=np.float32).reshape(nz, ny, nx)
        img = image(vol, r["spacing"], r["origin"])
        reps = 5 if r["n"] >= 256 else 10
        before, tris = facet_time(exe, r, reps)
        fe1, fe_tris = vtk_time(vtk.vtkFlyingEdges3D, img, reps, 1)
        after, _ = facet_time(exe, r, reps)
        facet = min(before, after)
        fen, _ = vtk_time(vtk.vtkFlyingEdges3D, img, reps, 0)
        mc, _ = vtk_time(vtk.vtkMarchingCubes, img, reps, 1)
        sk = best(reps, lambda: measure.marching_cubes(vol, 0.0, spacing=(r["spacing"],) * 3))
        ms = lambda s: f"{s * 1e3:.1f} ms"
        print(f"| {r['field']} | {nx}×{ny}×{nz} | {tris} (FE {fe_tris}) | {ms(facet)} | {ms(fe1)} | {ms(fen)} | {ms(mc)} | {ms(sk)} "
              f"| {ms(r['openvdb_1_s'])} | {ms(r['openvdb_n_s'])} | {facet / fe1:.2f} |")
    print()
    print(f"VTK SMP backend: {backend}. Scene meshing at 256 samples along the longest side (sampling on all cores, then extraction; best of 3, interleaved):")
    print()
    print("| scene | grid | dense sampling + extraction | with empty-space skipping | samples evaluated | speed-up |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        if "scene_skip_s" in r:
            nx, ny, nz = r["samples"]
            print(f"| {r['field']} | {nx}×{ny}×{nz} | {r['scene_dense_s'] * 1e3:.0f} ms | {r['scene_skip_s'] * 1e3:.0f} ms | {100 * r['scene_evaluated']:.1f}% | {r['scene_dense_s'] / r['scene_skip_s']:.1f}× |")


if __name__ == "__main__":
    main()
