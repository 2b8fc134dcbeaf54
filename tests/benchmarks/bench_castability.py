"""Castability benchmark, before and after: per built-in example and per
public model (when ../shared/models is there), the casts, cures, props,
pins, sprues, the smallest cast (ml), casts below the minimum batch, what
`stackmold verify DIR` says of the build folder, and the time of the whole
`stackmold build` (slice, plan, parts, laser files, STEP, manual).

    .venv/bin/python tests/benchmarks/bench_castability.py [--before REV] [--repeat N] [--time-limit S] [NAME ...]

"before" is the repository at REV (default ff32c54, the main branch this
work started from), taken with `git archive` into a temporary folder (no
checkout: the worktree is not touched); "after" is this tree. Each case is
built by both, one after the other, in fresh processes, so that a busy
machine slows both alike (--repeat N: N builds per side, alternating, the
fastest counts). --side before|after builds one side only.

(the public models come from shared/models beside the repository or its
worktree folder, or $STACKMOLD_MODELS)

Prints one table; asserts nothing.
"""

import argparse
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from contextlib import redirect_stderr, redirect_stdout

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
BEFORE = "ff32c54"
# the public models: ../shared/models beside the repository, or $STACKMOLD_MODELS
def _models():
    if os.environ.get("STACKMOLD_MODELS"):
        return os.environ["STACKMOLD_MODELS"]
    d = REPO
    for _ in range(3):       # a worktree lies one folder deeper than the main checkout
        d = os.path.dirname(d)
        if os.path.isdir(os.path.join(d, "shared", "models")):
            return os.path.join(d, "shared", "models")
    return os.path.join(os.path.dirname(REPO), "shared", "models")


MODELS = _models()
PUBLIC = [("teapot 2 mat", ["teapot.stl:resin_white", "--repair", "--brush", "0:top:25:silicone_red:3"]),
          ("featuretype top", ["featuretype.STEP:resin_white", "--brush", "0:top:30:silicone_blue"]),
          ("20mm cube", ["20mm-xyz-cube.stl:resin_black"]),
          # mesh files carry no units: these are scaled to about 100 mm
          ("suzanne x40", ["suzanne.ply:resin_black", "--repair", "--scale", "40"]),
          ("bunny x800", ["bunny.ply:resin_black", "--repair", "--scale", "800"]),
          ("multibody x300", ["multibody.stl:resin_black", "--repair", "--scale", "300"]),
          ("soup", ["soup.stl:resin_black", "--repair"]),
          ("busted", ["busted.STL:resin_black", "--repair"])]


def cases():
    """[(name, argv of `stackmold build` without --out, or a tube (wall, core))]."""
    if "StackMold" not in sys.modules:
        sys.path.append(REPO)       # the parent; a child has its own tree first
    from StackMold.core import examples
    out = [(n, ["--example", n]) for n in examples.NAMES]
    out.append(("demo (figurine, LED, insert)", ["demo"]))      # `stackmold demo`: the README's demo
    out.append(("tube 1.5 mm wall", ("tube", 1.5, None, ())))
    for wall in (0.5, 0.8):
        out.append((f"tube {wall} mm wall, wax core", ("tube", wall, "beeswax", ())))
    # a laser that cuts the wall
    out.append(("tube 0.5 mm wall, wax core, min_feature 0.4", ("tube", 0.5, "beeswax", ("--min-feature", "0.4"))))
    out.append(("tube 0.8 mm wall, wax core, min_feature 0.5", ("tube", 0.8, "beeswax", ("--min-feature", "0.5"))))
    if os.path.isdir(MODELS):
        for name, argv in PUBLIC:
            f, _, rest = argv[0].partition(":")
            if os.path.isfile(os.path.join(MODELS, f)):
                out.append((name, [os.path.join(MODELS, f) + ":" + rest] + argv[1:]))
    return out


def _cylinder(r, z0, z1, n=48):
    import numpy as np
    a = 2 * np.pi * np.arange(n) / n
    V = [[r * np.cos(t), r * np.sin(t), z] for z in (z0, z1) for t in a] + [[0, 0, z0], [0, 0, z1]]
    F = []
    for i in range(n):
        j = (i + 1) % n
        F += [(i, j, n + j), (i, n + j, n + i), (2 * n, j, i), (2 * n + 1, n + i, n + j)]
    return np.array(V, float), np.array(F)


def _tube_argv(wall, core, tmp):
    sys.path.insert(0, os.path.join(REPO, "tests", "core"))
    import meshes
    r = 10.0
    path = os.path.join(tmp, "tube.stl")
    meshes.write_stl(path, *meshes.tube(r, r - wall, 0.0, 36.0))
    argv = [path + ":resin_black"]
    if core:
        cpath = os.path.join(tmp, "core.stl")
        meshes.write_stl(cpath, *_cylinder(r - wall, 0.0, 36.0))
        argv.append(cpath + ":" + core)
    return argv


def build_row(name, argv, time_limit):
    """Build one case with the StackMold on sys.path; the figures from its
    build folder."""
    from StackMold import cli
    from StackMold.core import planfile, readback
    tmp = tempfile.mkdtemp(prefix="bench_cast_")
    try:
        if isinstance(argv, tuple):
            argv = _tube_argv(argv[1], argv[2], tmp) + list(argv[3])
        out = os.path.join(tmp, "mold")
        sink = io.StringIO()
        t0 = time.perf_counter()
        with redirect_stdout(sink), redirect_stderr(sink):
            cmd = argv if argv[:1] == ["demo"] else ["build"] + argv
            code = cli.main(cmd + ["--time-limit", str(time_limit), "--out", out])
        build_s = time.perf_counter() - t0
        if code != 0 or not os.path.isfile(os.path.join(out, "plan.json")):
            last = [ln for ln in sink.getvalue().splitlines() if ln.strip()][-1:] or ["?"]
            return {"case": name, "error": last[0][:120], "build_s": round(build_s, 1)}
        plan = planfile.read(os.path.join(out, "plan.json"))
        inst = plan.instance
        emap = inst.element_map()
        spill = 0.15
        ml = [sum(emap[i].polygon.area for i in s["elements"]) * inst.sheet_thickness / 1000.0 * (1 + spill)
              for s in plan.steps if s.get("op") == "cast"]
        extra = dict(inst.extra or {}, **(plan.extra or {}))
        with redirect_stdout(sink), redirect_stderr(sink):
            vcode, _ = readback.verify_folder(out)
        return {
            "case": name, "layers": len(inst.layers), "casts": plan.summary.get("casts"),
            "cures": plan.summary.get("cures"), "props": plan.count("insert_prop"),
            "pins": len(extra.get("pins") or []), "sprues": len(extra.get("sprues") or []),
            "min_ml": round(min(ml), 3) if ml else 0, "small": sum(1 for v in ml if v < 1.0),
            "verify": "ok" if vcode == 0 else "FAIL", "build_s": round(build_s, 1)}
    except Exception as exc:      # a benchmark reports, it does not stop
        return {"case": name, "error": f"{type(exc).__name__}: {exc}"[:120]}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _side(root, names, time_limit):
    """Child: build each named case with the StackMold in `root`, one JSON line each."""
    sys.path.insert(0, root)
    for name, argv in cases():
        if names and name not in names:
            continue
        print(json.dumps(build_row(name, argv, time_limit)), flush=True)


def _before_tree(rev):
    tmp = tempfile.mkdtemp(prefix="stackmold_before_")
    arch = subprocess.run(["git", "-C", REPO, "archive", "--format=tar", rev], check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", tmp], input=arch.stdout, check=True)
    return tmp


def _child(root, name, time_limit):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    cmd = [sys.executable, os.path.abspath(__file__), "--side-root", root, "--time-limit", str(time_limit),
           "--exact", name]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=root)
    rows = [json.loads(ln) for ln in r.stdout.splitlines() if ln.startswith("{")]
    return rows[0] if rows else {"case": name, "error": (r.stderr.strip().splitlines() or ["no output"])[-1][:120]}


COLS = ["casts", "cures", "props", "pins", "sprues", "min_ml", "small", "verify", "build_s"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", default=BEFORE, help="git revision of 'before' (default %(default)s)")
    ap.add_argument("--side", choices=("before", "after"), help="build one side only")
    ap.add_argument("--side-root", help=argparse.SUPPRESS)
    ap.add_argument("--exact", action="append", help=argparse.SUPPRESS)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=1, help="builds per side and case, the fastest counts")
    ap.add_argument("names", nargs="*")
    a = ap.parse_args()
    if a.side_root:
        _side(a.side_root, a.exact or [], a.time_limit)
        return
    chosen = [n for n, _ in cases() if not a.names or any(s in n for s in a.names)]
    sides = [a.side] if a.side else ["before", "after"]
    roots = {"after": REPO}
    if "before" in sides:
        roots["before"] = _before_tree(a.before)
    try:
        head = ["case"] + [f"{c} ({s[0]})" for c in COLS for s in sides]
        if len(sides) == 2:
            head.append("time a/b")
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for name in chosen:
            rows = {}
            for _ in range(max(1, a.repeat)):
                for s in sides:      # alternating, so that the load of the machine falls on both
                    r = _child(roots[s], name, a.time_limit)
                    if s not in rows or ("build_s" in r and r.get("build_s", 1e9) < rows[s].get("build_s", 1e9)):
                        rows[s] = r
            cells = [name]
            for c in COLS:
                for s in sides:
                    r = rows[s]
                    cells.append(str(r.get(c, "")) if "error" not in r else ("error" if c == "casts" else ""))
            if len(sides) == 2:
                tb, ta = rows["before"].get("build_s"), rows["after"].get("build_s")
                cells.append(f"{ta / tb:.2f}" if tb and ta else "")
            print("| " + " | ".join(cells) + " |", flush=True)
            for s in sides:
                if "error" in rows[s]:
                    print(f"  {name} ({s}): {rows[s]['error']}", flush=True)
    finally:
        if "before" in roots:
            shutil.rmtree(roots["before"], ignore_errors=True)


if __name__ == "__main__":
    main()
