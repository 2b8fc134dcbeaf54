"""StackMold's FreeCAD-free core: slicing, planning, verification, mold
parts and outputs. Nothing under this package imports FreeCAD."""
