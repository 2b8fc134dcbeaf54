"""StackMold's GUI: commands, view providers, task panels, the step player
and the preferences page. Imported only when FreeCAD.GuiUp."""
