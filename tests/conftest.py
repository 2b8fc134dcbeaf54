"""Shared by every test level. Its being here puts tests/ on sys.path, so any
test can `import freecad_env` (which FreeCAD to run: tests/freecad_env.py)."""
