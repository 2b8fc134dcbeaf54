"""One small interface for reporting progress from slow stages.

The CLI prints it; FreeCAD maps it onto Base.ProgressIndicator. `report`
returns False when the user asked to stop: the stage then returns its best
result so far (the planner) or raises `Cancelled`.
"""


class Cancelled(Exception):
    pass


class Progress:
    def stage(self, name, total=None):
        """A new stage starts (slicing, planning, parts, export...)."""

    def report(self, done, message=""):
        """Work done within the stage; False asks the caller to stop."""
        return True


class NullProgress(Progress):
    pass


class PrintProgress(Progress):
    def __init__(self, stream=None):
        import sys
        self.stream = stream or sys.stderr
        self.name = ""

    def stage(self, name, total=None):
        self.name = name
        print(f"[{name}]", file=self.stream, flush=True)

    def report(self, done, message=""):
        return True


NULL = NullProgress()
