"""STEP and STL writers for the mold parts (OCP / XCAF).

STEP: one assembly, each part a named, coloured component, so CAD tools
and FreeCAD show the part ids. STL: binary, meshed to a fixed deflection.
"""

import os
import re

from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.Quantity import Quantity_Color, Quantity_TOC_RGB, Quantity_TOC_sRGB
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
    return Quantity_Color(r, g, b, Quantity_TOC_sRGB)   # library colours are sRGB; OCCT keeps linear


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
        comp = shapes.AddComponent(top, label, TopLoc_Location())
        if color:
            # on the instance: set on the part's own label, OCCT's writer
            # left 30 of the figurine's 45 parts without a style
            colors.SetColor(comp, _rgb(color), XCAFDoc_ColorSurf)
        TDataStd_Name.Set_s(comp, TCollection_ExtendedString(pname))
    shapes.UpdateAssemblies()
    writer = STEPCAFControl_Writer()
    writer.SetNameMode(True)
    writer.SetColorMode(True)
    Interface_Static.SetCVal_s("write.step.schema", "AP214")
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    # no p-curves: readers rebuild a face's 2D curves from its edges and
    # surface; they were 60% of the file and half the writing time
    pcurves = Interface_Static.IVal_s("write.surfacecurve.mode")
    Interface_Static.SetIVal_s("write.surfacecurve.mode", 0)
    try:
        if not writer.Transfer(doc, STEPControl_AsIs):
            raise RuntimeError("STEP transfer failed")
    finally:
        Interface_Static.SetIVal_s("write.surfacecurve.mode", pcurves)
    # a fixed time stamp and name: the same mold gives the same bytes
    from OCP.APIHeaderSection import APIHeaderSection_MakeHeader
    from OCP.TCollection import TCollection_HAsciiString
    head = APIHeaderSection_MakeHeader(writer.ChangeWriter().Model())
    head.SetTimeStamp(TCollection_HAsciiString("2000-01-01T00:00:00"))
    head.SetName(TCollection_HAsciiString(name))
    if writer.Write(str(path)) != IFSelect_RetDone:
        raise RuntimeError(f"cannot write STEP file {path}")
    _canonical_occurrence_ids(str(path))
    _canonical_styles(str(path))


_NAUO = re.compile(r"(#\d+ = NEXT_ASSEMBLY_USAGE_OCCURRENCE\()'\d+'(.*?\);)", re.S)


def _canonical_occurrence_ids(path):
    """OCCT numbers assembly occurrences with a counter that lives as long as
    the process, so a second export from one session (FreeCAD) differs from
    the first, in the id and in where the writer wrapped the line. Number
    them 1, 2, ... in file order, each entity on one line."""
    with open(path, "r", encoding="latin-1", newline="") as f:
        text = f.read()
    n = iter(range(1, 1 << 30))
    new = _NAUO.sub(lambda m: f"{m.group(1)}'{next(n)}'" + re.sub(r"\n\s*", "", m.group(2)), text)
    if new != text:
        with open(path, "w", encoding="latin-1", newline="") as f:
            f.write(new)


_STYLE_TYPES = {"MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION", "STYLED_ITEM",
                "PRESENTATION_STYLE_ASSIGNMENT", "SURFACE_STYLE_USAGE", "SURFACE_SIDE_STYLE",
                "SURFACE_STYLE_FILL_AREA", "FILL_AREA_STYLE", "FILL_AREA_STYLE_COLOUR",
                "COLOUR_RGB", "DRAUGHTING_PRE_DEFINED_COLOUR", "PRESENTATION_STYLE_BY_CONTEXT"}
_ENTITY = re.compile(r"#(\d+) = ([A-Z_0-9]+)(\(.*?\));\n", re.S)
_REF = re.compile(r"#(\d+)")


def _canonical_styles(path):
    """OCCT writes the colour styles in the order of a map keyed by memory
    addresses, so two runs differ there. Renumber that trailing block in a
    fixed order (by the geometry each style points at); anything else in
    it and the file is left as written."""
    with open(path, "r", encoding="latin-1", newline="") as f:
        text = f.read()
    start = text.find("= MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION(")
    if start < 0:
        return
    start = text.rfind("\n", 0, start) + 1
    end = text.find("ENDSEC;", start)
    block = text[start:end]
    ents, order = {}, []
    pos = 0
    for m in _ENTITY.finditer(block):
        if m.start() != pos or m.group(2) not in _STYLE_TYPES or "'" in m.group(3).replace("''", "").replace("'color'", ""):
            return
        pos = m.end()
        i = int(m.group(1))
        ents[i] = m.group(2) + m.group(3)
        order.append(i)
    if pos != len(block) or not ents:
        return

    def walk(i, seen, out, outside):
        if i in seen:
            return
        seen.add(i)
        out.append(i)
        for r in _REF.findall(ents[i]):
            r = int(r)
            if r in ents:
                walk(r, seen, out, outside)
            else:
                outside.append(r)

    tops = []
    for i in order:
        if ents[i].startswith("MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION"):
            nodes, outside = [], []
            walk(i, set(), nodes, outside)
            tops.append((outside, [ents[n] for n in nodes if ents[n].startswith("COLOUR_RGB")], i))
    tops.sort()
    seen, visit = set(), []
    for _, _, i in tops:
        walk(i, seen, visit, [])
    if len(visit) != len(ents):
        return
    new = dict(zip(visit, sorted(ents)))
    out = []
    for i in visit:
        body = _REF.sub(lambda m: "#%d" % new.get(int(m.group(1)), int(m.group(1))), ents[i])
        out.append(f"#{new[i]} = {body};\n")
    with open(path, "w", encoding="latin-1", newline="") as f:
        f.write(text[:start] + "".join(out) + text[end:])


def write_stl(shape, path, deflection=0.05, angle=0.3):
    BRepMesh_IncrementalMesh(shape, deflection, False, angle, False)
    w = StlAPI_Writer()
    w.ASCIIMode = False
    if not w.Write(shape, str(path)):
        raise RuntimeError(f"cannot write STL file {path}")
    _drop_degenerate(path)
    return os.path.getsize(path)


def _drop_degenerate(path):
    """Remove the zero-area triangles the mesher leaves at surface poles
    (two corners in one place): the STL is then a closed, manifold shell."""
    import numpy as np
    with open(path, "rb") as f:
        data = f.read()
    n = int(np.frombuffer(data[80:84], "<u4")[0])
    rec = np.frombuffer(data[84:84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    v = rec["v"].astype(float)
    same = (np.all(v[:, 0] == v[:, 1], axis=1) | np.all(v[:, 1] == v[:, 2], axis=1) |
            np.all(v[:, 2] == v[:, 0], axis=1))
    if not same.any():
        return
    keep = rec[~same]
    with open(path, "wb") as f:
        f.write(data[:80] + np.uint32(len(keep)).tobytes() + keep.tobytes())


# ------------------------------------------------------------- read back

def _hex(c):
    """'#rrggbb' of a Quantity_Color, in sRGB (what the file and the
    library both mean by a colour)."""
    r, g, b = (c.Values(Quantity_TOC_sRGB) if hasattr(c, "Values") else (c.Red(), c.Green(), c.Blue()))
    return "#" + "".join(f"{max(0, min(255, int(round(v * 255)))):02x}" for v in (r, g, b))


def read_step_parts(path):
    """The parts of a STEP assembly as written by write_step: [(name,
    shape, '#rrggbb' or None)], one per component of the top assembly
    (a leaf shape of a flat file when it has no assembly)."""
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TDF import TDF_LabelSequence
    from OCP.XCAFDoc import XCAFDoc_ColorGen, XCAFDoc_ColorCurv
    app = XCAFApp_Application.GetApplication_s()
    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    app.InitDocument(doc)
    reader = STEPCAFControl_Reader()
    reader.SetNameMode(True)
    reader.SetColorMode(True)
    with _Quiet():
        if reader.ReadFile(str(path)) != IFSelect_RetDone or not reader.Transfer(doc):
            raise RuntimeError(f"cannot read STEP file {path}")
    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    colors = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())

    def name_of(label):
        attr = TDataStd_Name()
        if label.FindAttribute(TDataStd_Name.GetID_s(), attr):
            return attr.Get().ToExtString()
        return ""

    def color_of(*labels):
        c = Quantity_Color()
        for lab in labels:
            for kind in (XCAFDoc_ColorSurf, XCAFDoc_ColorGen, XCAFDoc_ColorCurv):
                if colors.GetColor_s(lab, kind, c):
                    return _hex(c)
        return None

    free = TDF_LabelSequence()
    shapes.GetFreeShapes(free)
    out = []
    for i in range(1, free.Length() + 1):
        top = free.Value(i)
        comps = TDF_LabelSequence()
        if shapes.IsAssembly_s(top) and shapes.GetComponents_s(top, comps, False):
            for j in range(1, comps.Length() + 1):
                comp = comps.Value(j)
                ref = comp
                from OCP.TDF import TDF_Label
                ref = TDF_Label()
                if not shapes.GetReferredShape_s(comp, ref):
                    ref = comp
                out.append((name_of(comp) or name_of(ref), shapes.GetShape_s(comp), color_of(comp, ref)))
        else:
            out.append((name_of(top), shapes.GetShape_s(top), color_of(top)))
    return out


def stl_defects(path):
    """How a printed STL fails to be a closed solid: [] when every edge of
    its triangles is shared by exactly two of them, consistently oriented,
    and it encloses a positive volume; else short descriptions."""
    import struct
    with open(path, "rb") as f:
        data = f.read()
    tris = []
    if len(data) >= 84 and 84 + 50 * struct.unpack_from("<I", data, 80)[0] == len(data):
        n = struct.unpack_from("<I", data, 80)[0]
        for i in range(n):
            v = struct.unpack_from("<12f", data, 84 + 50 * i)
            tris.append((v[3:6], v[6:9], v[9:12]))
    else:
        try:
            text = data.decode("ascii")
        except UnicodeDecodeError:
            return ["not a readable STL file"]
        vs = [tuple(float(x) for x in ln.split()[1:4]) for ln in text.splitlines()
              if ln.strip().startswith("vertex")]
        if not vs or len(vs) % 3:
            return ["not a readable STL file"]
        tris = [tuple(vs[i:i + 3]) for i in range(0, len(vs), 3)]
    if not tris:
        return ["no triangles"]
    key = {}

    def vid(p):
        k = tuple(round(c, 5) for c in p)
        return key.setdefault(k, len(key))

    edges = {}
    vol = 0.0
    for a, b, c in tris:
        ia, ib, ic = vid(a), vid(b), vid(c)
        if len({ia, ib, ic}) < 3:
            continue
        for u, v in ((ia, ib), (ib, ic), (ic, ia)):
            edges[(u, v)] = edges.get((u, v), 0) + 1
        vol += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6.0
    out = []
    open_ = sum(1 for (u, v), n in edges.items() if (v, u) not in edges)
    bad = sum(1 for (u, v), n in edges.items() if n > 1 or edges.get((v, u), 0) > 1)
    if open_:
        out.append(f"{open_} open edges (holes in the surface)")
    if bad:
        out.append(f"{bad} edges shared by more than two triangles or flipped")
    if vol <= 0:
        out.append("encloses no volume (inside out or flat)")
    return out
