"""The cast-direction advisor: its candidates, its pruning against an
exhaustive run, brush selectors that keep their faces whatever the
direction, and the `orient` / `--direction auto` commands."""

import json

import numpy as np
import pytest

from StackMold import cli
from StackMold.core import orient, pipeline
from StackMold.core.pipeline import Brush, Options, PartSpec
from StackMold.core import brushes as selectors

from meshes import box


BOXES = {  # the figurine: two feet, a body and a head wider than its neck, each split into two colours at x = 0
    "foot_l": ((-8, -4, 0, -2, 4, 4), "resin_black"), "foot_r": ((2, -4, 0, 8, 4, 4), "resin_white"),
    "body_l": ((-6, -4, 4, 0, 4, 16), "resin_black"), "body_r": ((0, -4, 4, 6, 4, 16), "resin_white"),
    "neck_l": ((-2, -2, 16, 0, 2, 20), "resin_black"), "neck_r": ((0, -2, 16, 2, 2, 20), "resin_white"),
    "head_l": ((-7, -7, 20, 0, 7, 30), "resin_black"), "head_r": ((0, -7, 20, 7, 7, 30), "resin_white"),
}


def _tee():
    """Standing up, the head blocks the sheets that the neck's props need
    lifting through; lying on its side each colour is one stack of layers."""
    return [PartSpec(box(*b), mat, name) for name, (b, mat) in BOXES.items()]


OPTS = Options(time_limit=2.0)


@pytest.fixture(scope="module")
def tee_models():
    return pipeline.load_parts(_tee(), OPTS)


def test_candidates_cover_the_grid_and_merge_duplicates(tee_models):
    cands = orient.candidates(tee_models, sphere=10)
    dirs = np.array([d for d, _ in cands])
    assert np.allclose(np.linalg.norm(dirs, axis=1), 1.0)
    for g in orient.grid_directions():
        u = np.array(g, float) / np.linalg.norm(g)
        assert (dirs @ u > 0.9999).sum() == 1, g        # each grid direction once
    # the box's principal axes and face normals are grid axes: merged into them, sources kept
    z = next(s for d, s in cands if np.allclose(d, (0, 0, 1)))
    assert "grid" in z and ("principal" in z or "face" in z)
    cos = dirs @ dirs.T - np.eye(len(dirs))
    assert cos.max() < np.cos(np.radians(orient.SAME_DIRECTION_DEG))
    assert sum(1 for _, s in cands if "sphere" in s) >= 8


def test_advisor_matches_an_exhaustive_run_and_each_direction_planned_alone(tee_models):
    pruned = orient.advise(tee_models, options=OPTS, jobs=1, prune=True)
    full = orient.advise(tee_models, options=OPTS, jobs=1, prune=False)
    assert full.pruned == 0 and pruned.pruned > 0
    best = pruned.best
    assert best.casts == full.best.casts
    assert (best.casts, best.cures) == (full.best.casts, full.best.cures)
    # every grid direction planned on its own with the ordinary pipeline: none beats the advisor
    one_by_one = []
    for g in orient.grid_directions():
        o = OPTS.with_(direction=tuple(float(x) for x in g))
        plan = pipeline.plan(pipeline.make_instance(tee_models, options=o).instance, o)
        one_by_one.append(plan.summary["casts"])
    assert best.casts <= min(one_by_one)
    # standing up the head traps the neck's props; the advisor finds a direction that needs fewer casts
    up = next(e for e in full.evaluations if e.direction == (0.0, 0.0, 1.0))
    assert best.casts < up.casts
    # a pruned candidate could not have won: its bound is above the best found
    for e in pruned.evaluations:
        if e.pruned:
            assert e.lower_bound > best.casts
    ranked = [orient.rank_key(e) for e in pruned.evaluations]
    assert ranked == sorted(ranked)


def test_process_pool_gives_the_same_best(tee_models):
    one = orient.advise(tee_models, options=OPTS, jobs=1)
    two = orient.advise(tee_models, options=OPTS, jobs=2)
    assert two.jobs == 2
    assert (two.best.casts, two.best.cures) == (one.best.casts, one.best.cures)


def test_thickness_list_and_json(tee_models):
    adv = orient.advise(tee_models, options=OPTS, thicknesses=[3.0, 6.0], jobs=1)
    assert {e.thickness for e in adv.evaluations} == {3.0, 6.0}
    d = adv.to_json()
    assert d["format"] == "stackmold-orient/1"
    assert d["best"]["casts"] == adv.best.casts and len(d["candidates"]) == len(adv.evaluations)
    assert all(len(c["direction"]) == 3 for c in d["candidates"])
    assert set(d["pareto"]) <= set(range(len(adv.evaluations)))
    svg = orient.chart_svg(adv)
    assert svg.startswith("<svg") and svg.count("<circle") >= len(adv.evaluations)


def test_brush_selector_paints_the_same_faces_whatever_the_direction(tee_models):
    head = list(BOXES).index("head_l")
    brush = Brush(head, selectors.parse("normal:-x:10"), "silicone_red", 2.0)
    m = tee_models[head].mesh
    T = m.vertices[m.triangles]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    expected = sorted(np.nonzero(n[:, 0] < -0.9 * np.linalg.norm(n, axis=1))[0].tolist())
    assert expected
    assert orient.resolve_brushes(tee_models, [brush])[0].faces == expected
    for d in [(0, 0, 1), (0, 1, 0), (0, -1, 1)]:
        # brush geometry, not batches: the 2 mm band is far below a batch
        layered = pipeline.make_instance(tee_models, [brush], options=OPTS.with_(direction=d, min_batch_ml=0))
        assert "silicone_red" in layered.instance.used_materials(), d
        note = next(w for w in layered.warnings if "normal:-x:10" in w)
        assert f"paints {len(expected)} triangles of part 'head_l'" in note, (d, note)


def test_cli_orient_and_direction_auto(tmp_path, capsys):
    from meshes import write_stl
    parts = []
    for name, (b, mat) in BOXES.items():
        write_stl(tmp_path / f"{name}.stl", *box(*b))
        parts.append(f"{tmp_path / name}.stl:{mat}")
    out = tmp_path / "orient.json"
    assert cli.main(["orient", *parts, "--thickness", "3", "--jobs", "1", "--json", str(out),
                     "--chart", str(tmp_path / "c.svg")]) == 0
    text = capsys.readouterr().out
    assert "best: --direction" in text
    best = json.loads(out.read_text())["best"]
    plan_file = tmp_path / "plan.json"
    assert cli.main(["plan", *parts, "--direction", "auto", "--json", str(plan_file)]) == 0
    err = capsys.readouterr().err
    assert "cast direction: auto ->" in err
    summary = json.loads(plan_file.read_text())["summary"]
    assert summary["casts"] == best["casts"]
    assert summary["orientation"]["casts"] == best["casts"]
    assert summary["orientation"]["plus_z_casts"] > best["casts"]


def _figurine_stl(tmp_path):
    from meshes import write_stl
    parts = []
    for name, (b, mat) in BOXES.items():
        write_stl(tmp_path / f"{name}.stl", *box(*b))
        parts.append(f"{tmp_path / name}.stl:{mat}")
    return parts


def test_build_direction_auto_writes_the_chart_report_and_manual(tmp_path, capsys):
    from StackMold.core import outdir
    parts = _figurine_stl(tmp_path)
    # an earlier auto choice in the same process must not leak into a later build
    assert cli.main(["plan", *parts, "--direction", "auto"]) == 0
    plain = tmp_path / "plain"
    assert cli.main(["build", *parts, "--out", str(plain), "--no-step"]) == 0
    assert not (plain / "orientation.svg").exists()
    assert "orientation" not in json.loads((plain / "report.json").read_text())
    assert 'id="orientation"' not in (plain / "manual" / "index.html").read_text()

    out = tmp_path / "auto"
    assert cli.main(["build", *parts, "--direction", "auto", "--out", str(out), "--no-step"]) == 0
    capsys.readouterr()
    chart = (out / "orientation.svg").read_text()
    assert chart.startswith("<?xml") and "<svg" in chart and "casts per cast direction" in chart
    assert "orientation.svg" in [e["path"] for e in outdir.manifest_of(str(out))["files"]]
    report = json.loads((out / "report.json").read_text())
    o = report["orientation"]
    assert "orientation.svg" in report["files"] and o["chart"] == "orientation.svg"
    assert o["casts"] == report["counts"]["casts"] and o["plus_z_casts"] > o["casts"]
    assert "chart_svg" not in o
    html = (out / "manual" / "index.html").read_text()
    d = ",".join(f"{x:g}" for x in (round(v, 3) + 0.0 for v in o["chosen"]))
    assert (f"Cast direction chosen automatically: {d}, {o['casts']} casts" in html
            and f"+Z would need {'' if o['plus_z_planned'] else 'at least '}{o['plus_z_casts']}" in html)
    assert 'href="../orientation.svg"' in html and html.count("casts per cast direction") == 1
    # plan.json carries the choice but not the picture, and still verifies
    plan = json.loads((out / "plan.json").read_text())
    assert plan["summary"]["orientation"]["chosen"] == pytest.approx(o["chosen"], abs=1e-3)
    assert "orientation_chart_svg" not in plan and "<svg" not in (out / "plan.json").read_text()
    assert cli.main(["verify", str(out / "plan.json")]) == 0
    assert cli.main(["verify", str(out)]) == 0       # the folder reads back with the chart in it


def _ids(adv):
    return [(e.direction, e.thickness) for e in adv.evaluations if e.planned]


@pytest.mark.parametrize("jobs", [1, 2])
def test_screened_ranking_picks_the_best_of_the_full_evaluation(tee_models, jobs):
    # few deviation samples, so that the ranking's sampled maximum is not the exact one
    screened = orient.advise(tee_models, options=OPTS, jobs=jobs, samples=20)
    full = orient.advise(tee_models, options=OPTS, jobs=jobs, samples=20, prune=False, screen=False)
    b = screened.best
    assert (b.direction, b.thickness) == (full.best.direction, full.best.thickness)
    # the candidates both planned come in the same order
    both = set(_ids(screened))
    assert _ids(screened) == [k for k in _ids(full) if k in both]
    # the rest were ranked on plans without the castability rules ...
    assert any(e.planned and e.problems is None for e in screened.evaluations[1:])
    # ... the best was evaluated fully: its figures are those of the full evaluation of its direction
    ref = orient.evaluate(tee_models, [], [], OPTS.checked(), b.direction, b.thickness, time_limit=2.0, samples=0)
    assert b.exact and ref.problems is not None
    assert (b.casts, b.cures, b.problems, b.proven) == (ref.casts, ref.cures, ref.problems, ref.proven)
    assert (full.best.problems, full.best.proven) == (ref.problems, ref.proven)
    assert b.max_deviation_mm == pytest.approx(ref.max_deviation_mm)
    assert b.mean_deviation_mm == pytest.approx(ref.mean_deviation_mm)
    assert b.max_deviation_mm >= b.sampled_deviation_mm


def test_manual_says_when_a_row_other_than_the_best_was_picked():
    from types import SimpleNamespace
    from StackMold.core.fabrication import manual
    plan = SimpleNamespace(extra={})
    o = {"chosen": [1.0, 0.0, 0.0], "casts": 3, "cures": 2, "candidates": 26, "rank": 1, "best_casts": 3,
         "plus_z_casts": 7, "plus_z_planned": True}
    best = " ".join(manual._orientation_section(plan, {"orientation": o}))
    assert "chosen automatically: 1,0,0, 3 casts, 2 cures (the best of 26 candidates)" in best
    second = " ".join(manual._orientation_section(plan, {"orientation": dict(o, rank=2, casts=4, best_casts=3)}))
    assert "chosen automatically" not in second and "the best of" not in second
    assert "picked from the cast-direction advisor&#x27;s table: 1,0,0, 4 casts, 2 cures (number 2 of 26 " \
           "candidates; the first needs 3 casts)" in second.replace("&#39;", "&#x27;")
