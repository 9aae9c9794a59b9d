"""Reads granmix VTK output with VTK itself (the library ParaView reads with) and prints every
value with full precision, one line per array, for the Rust test to compare."""
import sys

import vtk


def dump(name, arr):
    n = arr.GetNumberOfTuples() * arr.GetNumberOfComponents()
    vals = [repr(float(arr.GetValue(i))) for i in range(n)]
    print(name, " ".join(vals))


def main():
    vtu, vtp, pvd = sys.argv[1:4]
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(vtu)
    r.Update()
    g = r.GetOutput()
    print("points", g.GetNumberOfPoints(), "cells", g.GetNumberOfCells())
    dump("Points", g.GetPoints().GetData())
    pd = g.GetPointData()
    for name in ("id", "species", "radius", "velocity", "omega"):
        dump(name, pd.GetArray(name))
    m = vtk.vtkXMLPolyDataReader()
    m.SetFileName(vtp)
    m.Update()
    poly = m.GetOutput()
    print("mesh", poly.GetNumberOfPoints(), poly.GetNumberOfPolys())
    dump("MeshPoints", poly.GetPoints().GetData())
    import xml.etree.ElementTree as ET

    sets = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    print("pvd", " ".join(d.get("file") for d in sets))


if __name__ == "__main__":
    main()
