#!/usr/bin/python3
"""Reads pileflow's grain snapshot files with readers that share no code with pileflow,
and prints them as one JSON list of frames, for the tests to compare value by value.

  read_snapshots.py vtk DIR      DIR/snapshots.pvd and its .vtp files, through VTK
                                 (Debian python3-vtk9: vtkXMLPolyDataReader)
  read_snapshots.py lammps DIR   DIR/snapshot-*.dump, LAMMPS dump text, parsed here
"""
import glob
import json
import os
import sys
import xml.etree.ElementTree as ET


def vtk_frames(directory):
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    from vtkmodules.util.numpy_support import vtk_to_numpy

    frames = []
    collection = ET.parse(os.path.join(directory, "snapshots.pvd")).getroot().find("Collection")
    for dataset in collection.findall("DataSet"):
        reader = vtkXMLPolyDataReader()
        reader.SetFileName(os.path.join(directory, dataset.get("file")))
        reader.Update()
        poly = reader.GetOutput()
        n = poly.GetNumberOfPoints()
        if n == 0:
            raise SystemExit("VTK read no points from " + dataset.get("file"))
        points = vtk_to_numpy(poly.GetPoints().GetData())
        data = poly.GetPointData()

        def array(name):
            a = data.GetArray(name)
            if a is None:
                raise SystemExit(dataset.get("file") + " has no point data " + name)
            return vtk_to_numpy(a)

        velocity, spin = array("velocity"), array("spin")
        field = poly.GetFieldData()
        verts = poly.GetNumberOfVerts()
        frames.append({
            "file": dataset.get("file"),
            "pvd_t_s": float(dataset.get("timestep")),
            "t_s": float(vtk_to_numpy(field.GetArray("TimeValue"))[0]),
            "step": int(vtk_to_numpy(field.GetArray("step"))[0]),
            "verts": int(verts),
            "id": [int(v) for v in array("id")],
            "floor": [int(v) for v in array("floor")],
            "x": [float(p[0]) for p in points], "y": [float(p[1]) for p in points], "z": [float(p[2]) for p in points],
            "vx": [float(v[0]) for v in velocity], "vy": [float(v[1]) for v in velocity],
            "vz": [float(v[2]) for v in velocity],
            "wx": [float(v[0]) for v in spin], "wy": [float(v[1]) for v in spin], "wz": [float(v[2]) for v in spin],
            "diameter": [float(v) for v in array("diameter")],
            "radius": [float(v) for v in array("radius")],
        })
    return frames


def lammps_frames(directory):
    frames = []
    for path in sorted(glob.glob(os.path.join(directory, "snapshot-*.dump"))):
        with open(path) as f:
            lines = [line.rstrip("\n") for line in f]
        items, i = {}, 0
        while i < len(lines):
            if not lines[i].startswith("ITEM: "):
                raise SystemExit("%s:%d: expected an ITEM line" % (path, i + 1))
            item = lines[i][6:]
            if item.startswith("ATOMS"):
                columns = item.split()[1:]
                rows = [line.split() for line in lines[i + 1:] if line.strip()]
                break
            if item.startswith("BOX BOUNDS"):
                items["box"] = [[float(v) for v in lines[i + 1 + a].split()] for a in range(3)]
                i += 4
            else:
                items[item] = lines[i + 1]
                i += 2
        n = int(items["NUMBER OF ATOMS"])
        if len(rows) != n or any(len(r) != len(columns) for r in rows):
            raise SystemExit(path + ": atom lines disagree with NUMBER OF ATOMS or the columns")
        col = {name: [r[k] for r in rows] for k, name in enumerate(columns)}
        frame = {"file": os.path.basename(path), "t_s": float(items["TIME"]), "step": int(items["TIMESTEP"]),
                 "box": items["box"], "id": [int(v) for v in col["id"]],
                 "floor": [1 if v == "2" else 0 for v in col["type"]]}
        for ours, theirs in (("x", "x"), ("y", "y"), ("z", "z"), ("vx", "vx"), ("vy", "vy"), ("vz", "vz"),
                             ("wx", "omegax"), ("wy", "omegay"), ("wz", "omegaz"), ("diameter", "diameter")):
            frame[ours] = [float(v) for v in col[theirs]]
        frames.append(frame)
    return frames


if __name__ == "__main__":
    kind, directory = sys.argv[1], sys.argv[2]
    print(json.dumps(vtk_frames(directory) if kind == "vtk" else lammps_frames(directory)))
