"""Errors a user can cause. Each names the cause and a fix; the CLI prints them
without a traceback and FreeCAD shows them on the planner's status line."""


class StackMoldError(Exception):
    """Base class: `str(err)` is the whole message, cause then fix."""

    def __init__(self, cause, fix=None):
        self.cause = cause
        self.fix = fix
        super().__init__(cause if not fix else f"{cause}; {fix}")


class InputError(StackMoldError):
    """A model, instance or plan file that cannot be read or is not usable."""


class ParameterError(StackMoldError):
    """A parameter out of its physical range (thickness, direction, scale...)."""


class MeshError(InputError):
    """A mesh that is not a closed, manifold, non-self-intersecting surface."""


class PlanFileError(InputError):
    """A plan or layered-instance JSON that is unreadable or inconsistent."""
