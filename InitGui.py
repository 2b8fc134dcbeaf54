# StackMold workbench: GUI registration. FreeCAD runs this file at start-up;
# everything heavy is imported only when the workbench is first activated.
import FreeCADGui as Gui


class StackMoldWorkbench(Gui.Workbench):
    MenuText = "StackMold"
    ToolTip = "Multi-material, multi-stage laser-cut molds and their casting procedure"

    def __init__(self):
        # FreeCAD runs this file in its own namespace: import here, not at the top.
        import StackMold
        self.__class__.Icon = StackMold.icon("StackMold")
        try:   # the workbench's translations (resources/translations), in the user's language
            from StackMold.gui import i18n
            i18n.add_language_path(Gui)
        except Exception as exc:
            import FreeCAD
            FreeCAD.Console.PrintWarning(f"StackMold: translations not loaded: {exc}\n")

    def Initialize(self):
        # First activation: without cadquery/OCP/shapely/svgwrite/ezdxf (an Addon
        # Manager install), offer to install the pinned set into FreeCAD's
        # AdditionalPythonPackages folder; the commands need them.
        import FreeCAD
        from StackMold.gui import install_dialog
        if not install_dialog.offer(Gui.getMainWindow()):
            import StackMold.deps
            FreeCAD.Console.PrintError(
                "StackMold: missing Python packages " + ", ".join(StackMold.deps.missing())
                + "; restart FreeCAD and activate StackMold to install them.\n")
            return
        import StackMold.gui.commands as commands
        commands.register()
        self.__class__.ready = True
        self.appendToolbar("StackMold", commands.TOOLBAR)
        self.appendMenu("StackMold", commands.MENU)

    def ContextMenu(self, recipient):
        if not getattr(self, "ready", False):
            return
        import StackMold.gui.commands as commands
        if recipient == "Tree":
            self.appendContextMenu("StackMold", commands.TOOLBAR)

    def Activated(self):
        pass

    def Deactivated(self):
        pass

    def GetClassName(self):
        return "Gui::PythonWorkbench"


Gui.addWorkbench(StackMoldWorkbench())
