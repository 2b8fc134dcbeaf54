"""Castability benchmark: per built-in example and per public model (when
../shared/models is there), the casts, cures, props, sprues, vents, the
smallest cast (ml), elements narrower than min_feature, what the verifier
says, and the time to slice and plan.

    .venv/bin/python tests/benchmarks/bench_castability.py [--time-limit S] [NAME ...]

(the public models come from ../shared/models beside the repository, or
$STACKMOLD_MODELS)

Prints one table; asserts nothing.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))

from StackMold import cli  # noqa: E402
from StackMold.core import pipeline  # noqa: E402
from StackMold.core.progress import NULL  # noqa: E402

# the public models: ../shared/models beside the repository, or $STACKMOLD_MODELS
MODELS = os.environ.get("STACKMOLD_MODELS") or os.path.abspath(
    os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "models"))


def cases():
    from StackMold.core import examples
    out = [(n, ["plan", "--example", n]) for n in examples.NAMES]
    out.append(("tube 1.5 mm wall", "tube"))
    out.append(("demo(figurine+led5)", ["plan", "--example", "figurine", "--component", "led5:0,0,44:0,0,1"]))
    if os.path.isdir(MODELS):
        out.append(("teapot 2 mat", ["plan", os.path.join(MODELS, "teapot.stl") + ":resin_white", "--repair",
                                     "--brush", "0:top:25:silicone_red:3"]))
        out.append(("featuretype top", ["plan", os.path.join(MODELS, "featuretype.STEP") + ":resin_white",
                                        "--brush", "0:top:30:silicone_blue"]))
    return out


def thin_elements(inst, width):
    if width <= 0:
        return 0
    n = 0
    for e in inst.elements():
        a = e.polygon.area
        if a <= 0:
            continue
        opened = e.polygon.buffer(-width / 2, join_style="mitre").buffer(width / 2, join_style="mitre")
        if opened.intersection(e.polygon).area < 0.99 * a:
            n += 1
    return n


def _tube_layered(time_limit):
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "core"))
    import meshes
    V, F = meshes.tube(10.0, 8.5, 0.0, 36.0)
    opts = pipeline.Options(time_limit=time_limit)
    models = pipeline.load_parts([pipeline.PartSpec((V, F), "resin_black", "tube")], opts)
    return pipeline.make_instance(models, options=opts), opts


def row(name, argv, time_limit):
    t0 = time.perf_counter()
    if argv == "tube":
        layered, opts = _tube_layered(time_limit)
    else:
        args = cli.parser().parse_args(argv + ["--time-limit", str(time_limit)])
        layered, opts = cli._layered(args, NULL)
    t1 = time.perf_counter()
    plan = pipeline.plan(layered.instance, opts, NULL)
    t2 = time.perf_counter()
    res = pipeline.verify(plan)
    inst = plan.instance
    spill = getattr(opts, "spillage", 0.15)
    casts_ml = []
    for s in plan.steps:
        if s.get("op") == "cast":
            emap = {e.id: e for e in inst.elements()}
            ml = sum(emap[i].area * inst.sheet_thickness for i in s["elements"]) / 1000.0 * (1 + spill)
            casts_ml.append(ml)
    min_batch = getattr(opts, "min_batch_ml", 1.0)
    extra = plan.extra or {}
    return {
        "case": name,
        "layers": len(inst.layers),
        "elements": sum(len(l.elements) for l in inst.layers),
        "casts": plan.summary.get("casts"),
        "cures": plan.summary.get("cures"),
        "props": plan.count("insert_prop"),
        "sprues": len(extra.get("sprues", []) or []),
        "vents": len(extra.get("vents", []) or []),
        "min_ml": round(min(casts_ml), 3) if casts_ml else 0,
        "small": sum(1 for v in casts_ml if v < min_batch),
        "thin": thin_elements(inst, getattr(opts, "min_feature", 1.0) if getattr(opts, "min_feature", 0) >= 1.0
                              else 1.0),
        "rules": plan.summary.get("rules"),
        "verify": "ok" if res.ok else f"FAIL {res.op}",
        "slice_s": round(t1 - t0, 2),
        "plan_s": round(t2 - t1, 2),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("names", nargs="*")
    a = ap.parse_args()
    cols = ["case", "layers", "elements", "casts", "cures", "props", "sprues", "vents", "min_ml", "small",
            "thin", "rules", "verify", "slice_s", "plan_s"]
    print(" | ".join(cols))
    for name, argv in cases():
        if a.names and not any(n in name for n in a.names):
            continue
        try:
            r = row(name, argv, a.time_limit)
            print(" | ".join(str(r[c]) for c in cols), flush=True)
        except Exception as exc:   # a benchmark reports, it does not stop
            print(f"{name} | error: {type(exc).__name__}: {exc}", flush=True)


if __name__ == "__main__":
    main()
