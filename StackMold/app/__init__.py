"""StackMold's FreeCAD document objects: the planner (one mold) and the parts
it produces (sheets, props, brackets, box panels, fixtures, inserts, fills).

Needs FreeCAD and Part, never FreeCADGui: view providers are attached only
when the GUI is up (see StackMold.gui.viewproviders).
"""
