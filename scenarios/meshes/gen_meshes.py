#!/usr/bin/env python3
"""Writes the shipped mesh files with Gmsh's own Python API (`pip install gmsh`), and, from the
same API's reading of each mesh, the reference scenarios the host tool's tests compare with
(`cli/tests/data/*-explicit.toml`: the nodes as [[particle]]s, the elements as [[element]]s,
the physical group "left" pinned).

    python3 scenarios/meshes/gen_meshes.py

plate-with-hole.msh: a 1 x 0.4 plate with a hole of radius 0.1 at its centre, triangles of
size about 0.06; physical groups "left" and "right" (its short sides) and "plate".
beam.msh: a 1 x 0.2 x 0.2 beam of tetrahedra of size about 0.1; physical groups "left" and
"right" (its end faces) and "beam".
"""
import os

import gmsh
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "..", "cli", "tests", "data")


def plate():
    gmsh.model.add("plate")
    occ = gmsh.model.occ
    rect = occ.addRectangle(0, 0, 0, 1.0, 0.4)
    hole = occ.addDisk(0.5, 0.2, 0, 0.1, 0.1)
    occ.cut([(2, rect)], [(2, hole)])
    occ.synchronize()
    curves = gmsh.model.getEntities(1)
    left = [c for _, c in curves if abs(gmsh.model.occ.getCenterOfMass(1, c)[0]) < 1e-9]
    right = [c for _, c in curves if abs(gmsh.model.occ.getCenterOfMass(1, c)[0] - 1.0) < 1e-9]
    gmsh.model.addPhysicalGroup(1, left, name="left")
    gmsh.model.addPhysicalGroup(1, right, name="right")
    gmsh.model.addPhysicalGroup(2, [s for _, s in gmsh.model.getEntities(2)], name="plate")
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.06)
    gmsh.model.mesh.generate(2)
    return 2


def beam():
    gmsh.model.add("beam")
    occ = gmsh.model.occ
    occ.addBox(0, 0, 0, 1.0, 0.2, 0.2)
    occ.synchronize()
    faces = gmsh.model.getEntities(2)
    left = [f for _, f in faces if abs(occ.getCenterOfMass(2, f)[0]) < 1e-9]
    right = [f for _, f in faces if abs(occ.getCenterOfMass(2, f)[0] - 1.0) < 1e-9]
    gmsh.model.addPhysicalGroup(2, left, name="left")
    gmsh.model.addPhysicalGroup(2, right, name="right")
    gmsh.model.addPhysicalGroup(3, [v for _, v in gmsh.model.getEntities(3)], name="beam")
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.1)
    gmsh.model.mesh.generate(3)
    return 3


def explicit(name, dims, header):
    """The mesh as Gmsh's API gives it, as particles and elements of a scenario."""
    tags, coords, _ = gmsh.model.mesh.getNodes()
    coords = coords.reshape(-1, 3)
    kind = 2 if dims == 2 else 4
    etags, enodes = gmsh.model.mesh.getElementsByType(kind)
    enodes = enodes.reshape(-1, dims + 1)
    used = sorted(set(enodes.ravel().tolist()), key=lambda t: list(tags).index(t))
    index = {t: i for i, t in enumerate(used)}
    pos = {t: coords[i] for i, t in enumerate(tags)}
    group = [g for g in gmsh.model.getPhysicalGroups(dims - 1) if gmsh.model.getPhysicalName(*g) == "left"][0]
    pinned = set(gmsh.model.mesh.getNodesForPhysicalGroup(*group)[0].tolist())
    lines = [header]
    for t in used:
        p = ", ".join(repr(float(x)) for x in pos[t][:dims])
        lines.append("[[particle]]\nposition = [%s]\n%s" % (p, "pinned = true\n" if t in pinned else ""))
    for e in enodes:
        ids = [index[t] for t in e.tolist()]
        x = np.array([pos[t][:dims] for t in e.tolist()])
        m = (x[1:] - x[0]).T
        if np.linalg.det(m) < 0:
            ids[-2], ids[-1] = ids[-1], ids[-2]
        lines.append("[[element]]\nnodes = %s\n" % ids)
    with open(os.path.join(DATA, name), "w") as f:
        f.write("\n".join(lines))


def main():
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    for make, file, ref in [(plate, "plate-with-hole.msh", "plate-explicit.toml"), (beam, "beam.msh", "beam-explicit.toml")]:
        dims = make()
        gmsh.write(os.path.join(HERE, file))
        header = "# Written by scenarios/meshes/gen_meshes.py from Gmsh's API: %s as particles and elements.\n" % file
        explicit(ref, dims, header)
        gmsh.model.remove()
    gmsh.finalize()


if __name__ == "__main__":
    main()
