"""Checks granmix-io's VTK files against VTK itself (the library ParaView reads with).

usage: vtk_compat.py PARTICLES.vtu MAP.vti OUT_DIR

Reads the .vti with VTK and prints its grid and every cell array with full precision (one line
each); re-saves the .vtu and the .vti the ways ParaView can save them (ascii, inline binary with
UInt64 headers, raw appended) into OUT_DIR, for the Rust test to read back."""
import os
import sys

import vtk


def main():
    vtu, vti, out = sys.argv[1:4]
    r = vtk.vtkXMLImageDataReader()
    r.SetFileName(vti)
    r.Update()
    img = r.GetOutput()
    print("dims", *img.GetDimensions())
    print("origin", *(repr(v) for v in img.GetOrigin()))
    print("spacing", *(repr(v) for v in img.GetSpacing()))
    cd = img.GetCellData()
    print("cells", img.GetNumberOfCells(), "arrays", cd.GetNumberOfArrays())
    for k in range(cd.GetNumberOfArrays()):
        a = cd.GetArray(k)
        vals = [repr(float(a.GetValue(i))) for i in range(a.GetNumberOfTuples())]
        print("array", a.GetName(), *vals)

    g = vtk.vtkXMLUnstructuredGridReader()
    g.SetFileName(vtu)
    g.Update()
    for mode in ("ascii", "binary64", "appended"):
        for reader, writer, ext in ((g, vtk.vtkXMLUnstructuredGridWriter(), "vtu"), (r, vtk.vtkXMLImageDataWriter(), "vti")):
            writer.SetInputData(reader.GetOutput())
            writer.SetFileName(os.path.join(out, f"{mode}.{ext}"))
            writer.SetCompressorTypeToNone()
            if mode == "ascii":
                writer.SetDataModeToAscii()
            elif mode == "binary64":
                writer.SetDataModeToBinary()
                writer.SetHeaderTypeToUInt64()
            else:
                writer.SetDataModeToAppended()
                writer.EncodeAppendedDataOff()
            if writer.Write() != 1:
                sys.exit(f"VTK could not write {mode}.{ext}")


if __name__ == "__main__":
    main()
