"""STEP and STL writers for the mold parts (OCP / XCAF).

STEP: one assembly, each part a named, coloured component, so CAD tools
and FreeCAD show the part ids. STL: binary, meshed to a fixed deflection.
"""

import os

from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.Quantity import Quantity_Color, Quantity_TOC_RGB
from OCP.STEPCAFControl import STEPCAFControl_Writer
from OCP.STEPControl import STEPControl_AsIs
from OCP.StlAPI import StlAPI_Writer
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDataStd import TDataStd_Name
from OCP.TDocStd import TDocStd_Document
from OCP.XCAFDoc import XCAFDoc_DocumentTool, XCAFDoc_ColorSurf
from OCP.XCAFApp import XCAFApp_Application


def _rgb(hex_color):
    h = hex_color.lstrip("#")
    r, g, b = (int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4))
    return Quantity_Color(r, g, b, Quantity_TOC_RGB)


class _Quiet:
    """The STEP writer prints transfer statistics; keep them off stdout."""

    def __enter__(self):
        from OCP.Message import Message, Message_Gravity
        self.printers = Message.DefaultMessenger_s().Printers()
        self.levels = []
        for i in range(1, self.printers.Size() + 1):
            p = self.printers.Value(i) if hasattr(self.printers, "Value") else self.printers.First()
            self.levels.append((p, p.GetTraceLevel()))
            p.SetTraceLevel(Message_Gravity.Message_Fail)
        return self

    def __exit__(self, *exc):
        for p, lvl in self.levels:
            p.SetTraceLevel(lvl)
        return False


def write_step(items, path, name="mold"):
    with _Quiet():
        _write_step(items, path, name)


def _write_step(items, path, name):
    """items: [(name, shape, '#rrggbb')] -> one STEP assembly at `path`."""
    app = XCAFApp_Application.GetApplication_s()
    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    app.InitDocument(doc)
    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    colors = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    top = shapes.NewShape()
    TDataStd_Name.Set_s(top, TCollection_ExtendedString(name))
    from OCP.TopLoc import TopLoc_Location
    for pname, shape, color in items:
        label = shapes.AddShape(shape, False)
        TDataStd_Name.Set_s(label, TCollection_ExtendedString(pname))
        if color:
            colors.SetColor(label, _rgb(color), XCAFDoc_ColorSurf)
        comp = shapes.AddComponent(top, label, TopLoc_Location())
        TDataStd_Name.Set_s(comp, TCollection_ExtendedString(pname))
    shapes.UpdateAssemblies()
    writer = STEPCAFControl_Writer()
    writer.SetNameMode(True)
    writer.SetColorMode(True)
    Interface_Static.SetCVal_s("write.step.schema", "AP214")
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    if not writer.Transfer(doc, STEPControl_AsIs):
        raise RuntimeError("STEP transfer failed")
    if writer.Write(str(path)) != IFSelect_RetDone:
        raise RuntimeError(f"cannot write STEP file {path}")


def write_stl(shape, path, deflection=0.05, angle=0.3):
    BRepMesh_IncrementalMesh(shape, deflection, False, angle, False)
    w = StlAPI_Writer()
    w.ASCIIMode = False
    if not w.Write(shape, str(path)):
        raise RuntimeError(f"cannot write STL file {path}")
    return os.path.getsize(path)
