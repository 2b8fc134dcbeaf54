"""The one place for OCP (OpenCASCADE) calls: shapes and exact sections here,
solids and exports beside them. Nothing else in the core imports OCP."""

import importlib


class _Lazy:
    """An occ submodule imported on first use. Loading OCP takes about
    0.6 s; a build from a mesh that writes only laser files never needs
    it, so the fabrication modules reach OCCT through these."""

    def __init__(self, name):
        self._name = name
        self._module = None

    def __getattr__(self, attr):
        if self._module is None:
            self._module = importlib.import_module(f"{__name__}.{self._name}")
        return getattr(self._module, attr)


def lazy(name):
    return _Lazy(name)
