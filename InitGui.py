# StackMold workbench: GUI registration. Heavy imports wait for Initialize().
import FreeCADGui as Gui


class StackMoldWorkbench(Gui.Workbench):
    MenuText = "StackMold"
    ToolTip = "Multi-material, multi-stage laser-cut molds and their casting procedure"

    def __init__(self):
        import StackMold
        self.__class__.Icon = StackMold.icon("StackMold")

    def Initialize(self):
        import StackMold.gui.commands as commands
        commands.register()
        self.appendToolbar("StackMold", commands.TOOLBAR)
        self.appendMenu("StackMold", commands.MENU)

    def Activated(self):
        pass

    def Deactivated(self):
        pass

    def GetClassName(self):
        return "Gui::PythonWorkbench"


Gui.addWorkbench(StackMoldWorkbench())
