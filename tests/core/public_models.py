"""The public test models (teapot, bunny, suzanne, featuretype.STEP...) live
in the repository, in tests/data/models with their MIT licence, so every clone
runs the model tests (tests/core is on sys.path: `from public_models import MODELS`)."""

from pathlib import Path

MODELS = Path(__file__).resolve().parents[1] / "data" / "models"
NAMES = ("20mm-xyz-cube.stl", "bunny.ply", "busted.STL", "featuretype.STEP", "multibody.stl", "soup.stl",
         "suzanne.ply", "teapot.stl")

_gone = [n for n in NAMES if not (MODELS / n).is_file()]
if _gone:   # a broken checkout must fail the model tests, not skip them
    raise FileNotFoundError(f"test models missing from {MODELS}: {', '.join(_gone)}; "
                            "restore them with `git checkout -- tests/data/models`")
