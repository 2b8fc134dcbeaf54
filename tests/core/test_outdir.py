"""Output folders StackMold owns: a build never deletes or replaces a file it
did not write, refuses places it must not write, keeps a second build out of
a folder being written, and leaves no temp folder or child process behind
when it is stopped by a signal."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

import signals_default  # tests/core is on sys.path
from StackMold import cli
from StackMold.core import outdir
from StackMold.core.outdir import OutputError
from StackMold.core.pipeline import Options
from StackMold.core.fabrication import parts as P, outputs

from test_fabrication import hand_plan

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


@pytest.fixture(scope="module")
def small():
    plan, lay = hand_plan()
    o = Options()
    return P.make_parts(plan, lay, o), plan, o


def build(small, out, **kw):
    mold, plan, o = small
    return outputs.write_outputs(mold, plan, kw.pop("options", o), out, step=False, **kw)


def tree(folder):
    """{relative path: bytes} of every file under folder, dirs as None."""
    out = {}
    for dirpath, dirs, files in os.walk(folder):
        for d in dirs:
            out[os.path.relpath(os.path.join(dirpath, d), folder) + "/"] = None
        for f in files:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, folder)] = open(p, "rb").read()
    return out


def temp_leftovers(*folders):
    """Temp files or folders of StackMold's writers (".NAME.*.tmp", ".stackmold-*.tmp")."""
    found = []
    for top in folders:
        for dirpath, dirs, files in os.walk(top):
            found += [os.path.join(dirpath, n) for n in dirs + files if n.endswith(".tmp")]
    return found


def users_folder(tmp_path):
    d = tmp_path / "work"
    (d / "photos").mkdir(parents=True)
    (d / "photos" / "front.jpg").write_bytes(b"\xff\xd8 a photo")
    (d / "notes.txt").write_text("pour at 22 C\n")
    (d / "model.stl").write_text("solid x\nendsolid x\n")
    return d


# ------------------------------------------------------------------ the manifest

def test_a_build_lists_what_it_wrote_in_a_manifest(small, tmp_path):
    res = build(small, tmp_path / "mold")
    m = outdir.read_manifest(str(tmp_path / "mold"))
    assert m["format"] == outdir.FORMAT
    listed = {e["path"]: e for e in m["files"]}
    assert sorted(listed) == res.files
    for rel, e in listed.items():
        p = tmp_path / "mold" / rel
        assert e["size"] == p.stat().st_size
        assert e["sha256"] == outdir.file_digest(str(p))
    assert temp_leftovers(tmp_path) == []


def test_a_non_empty_folder_stackmold_did_not_write_is_refused_and_untouched(small, tmp_path):
    d = users_folder(tmp_path)
    before = tree(d)
    with pytest.raises(OutputError) as exc:
        build(small, d)
    msg = str(exc.value)
    assert "did not write" in msg and "notes.txt" in msg and "photos/" in msg
    # names a free folder to use instead
    assert str(d / "stackmold-mold") in msg and not (d / "stackmold-mold").exists()
    assert tree(d) == before
    assert temp_leftovers(tmp_path) == []


def test_the_suggested_folder_is_free(tmp_path):
    d = tmp_path / "w"
    (d / "stackmold-mold").mkdir(parents=True)
    (tmp_path / "w-mold").mkdir()
    alt = outdir.free_alternative(str(d))
    assert not os.path.exists(alt) and alt.startswith(str(d))


def test_a_rebuild_replaces_only_its_own_files(small, tmp_path):
    out = tmp_path / "mold"
    first = build(small, out)
    # The user adds notes, a photo folder and a file in StackMold's own sub folder.
    (out / "notes.txt").write_text("cut on the 40 W laser\n")
    (out / "photos").mkdir()
    (out / "photos" / "a.jpg").write_bytes(b"jpg")
    (out / "laser" / "settings.lbrn").write_text("power 60\n")
    mold, plan, o = small
    second = build(small, out, options=o.with_(kerf=0.3))
    assert second.files == first.files
    assert (out / "notes.txt").read_text() == "cut on the 40 W laser\n"
    assert (out / "photos" / "a.jpg").read_bytes() == b"jpg"
    assert (out / "laser" / "settings.lbrn").read_text() == "power 60\n"
    assert temp_leftovers(tmp_path) == []


def test_files_the_last_build_made_and_this_one_does_not_are_removed(small, tmp_path):
    out = tmp_path / "mold"
    build(small, out)
    m = outdir.read_manifest(str(out))
    # Pretend the previous build also wrote an STL that this one no longer makes.
    (out / "print").mkdir(exist_ok=True)
    (out / "print" / "old.stl").write_bytes(b"solid")
    m["files"].append({"path": "print/old.stl", "size": 5, "sha256": outdir.file_digest(str(out / "print" / "old.stl"))})
    (out / outdir.MANIFEST).write_text(json.dumps(m))
    build(small, out)
    assert not (out / "print").exists()
    assert "print/old.stl" not in {e["path"] for e in outdir.read_manifest(str(out))["files"]}


def test_an_output_the_user_changed_is_not_replaced(small, tmp_path):
    out = tmp_path / "mold"
    build(small, out)
    (out / "report.json").write_text("my edited copy\n")
    with pytest.raises(OutputError, match="changed since StackMold wrote them .report.json"):
        build(small, out)
    assert (out / "report.json").read_text() == "my edited copy\n"


def test_a_foreign_file_where_an_output_goes_is_not_replaced(small, tmp_path):
    # An empty folder is fine to build into, but a file the user puts where
    # an output goes (between check and commit) is never overwritten.
    out = tmp_path / "mold"
    out.mkdir()
    build(small, out)
    m = outdir.read_manifest(str(out))
    m["files"] = [e for e in m["files"] if e["path"] != "plan.json"]   # as if plan.json were the user's
    (out / outdir.MANIFEST).write_text(json.dumps(m))
    (out / "plan.json").write_text("the user's plan\n")
    with pytest.raises(OutputError, match="plan.json .not written by StackMold"):
        build(small, out)
    assert (out / "plan.json").read_text() == "the user's plan\n"


def test_a_failed_first_build_leaves_no_folder(small, tmp_path, monkeypatch):
    from StackMold.core.fabrication import manual

    def broken(*a, **k):
        raise RuntimeError("disk full")
    monkeypatch.setattr(manual, "manual_html", broken)
    with pytest.raises(RuntimeError):
        build(small, tmp_path / "new")
    with pytest.raises(RuntimeError):
        build(small, tmp_path / "a" / "b" / "c")     # nor the parents made for it
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(RuntimeError):
        build(small, empty)
    assert sorted(os.listdir(tmp_path)) == ["empty"] and os.listdir(empty) == []


# ------------------------------------------------------------------ places never written

def test_dot_empty_cwd_file_root_and_overlong_are_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "keep.txt").write_text("x")
    for bad, words in ((".", "current folder"), ("", "no output folder"), ("./", "current folder"),
                       (str(tmp_path), "current folder"), ("keep.txt", "is a file"),
                       ("/", "root of the file system"), ("a" * 300, "255"),
                       ("/".join(["abcdefgh"] * 600), "too long"), ("keep.txt/sub", "is a file")):
        with pytest.raises(OutputError, match=words):
            outdir.check_folder(bad)
    assert os.listdir(tmp_path) == ["keep.txt"]


def test_the_inputs_own_folder_is_refused(tmp_path):
    d = tmp_path / "proj"
    d.mkdir()
    (d / "body.stl").write_text("solid\n")
    with pytest.raises(OutputError, match="holds the input"):
        outdir.check_folder(str(d), inputs=[str(d / "body.stl")])
    # even when it is a StackMold folder
    with pytest.raises(OutputError, match="holds the input"):
        outdir.check_folder(str(tmp_path), inputs=[str(d / "body.stl")])


def test_read_only_folders_are_refused(small, tmp_path):
    out = tmp_path / "mold"
    build(small, out)
    before = tree(out)
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(out, 0o555)
    os.chmod(ro, 0o555)
    try:
        with pytest.raises(OutputError, match="read-only"):
            build(small, out)
        with pytest.raises(OutputError, match="read-only"):
            build(small, ro / "new")
        assert tree(out) == before and os.listdir(ro) == []
    finally:
        os.chmod(out, 0o755)
        os.chmod(ro, 0o755)


def test_cli_refuses_before_planning_with_exit_2(tmp_path, capsys, monkeypatch):
    d = users_folder(tmp_path)
    before = tree(d)
    monkeypatch.chdir(d)
    for out in (".", "", str(d), "notes.txt"):
        assert cli.main(["build", "--example", "four-layer-ab", "--no-step", "--out", out]) == 2
        err = capsys.readouterr().err
        assert err.startswith("stackmold build: ") and "Traceback" not in err
    # an input's own folder
    monkeypatch.chdir(tmp_path)
    stl = d / "model.stl"
    assert cli.main(["build", f"{stl}:resin_black", "--out", str(d)]) == 2
    assert "holds" in capsys.readouterr().err
    assert tree(d) == before


# ------------------------------------------------------------------ plan --json FILE

def test_plan_json_replaces_only_plans(tmp_path, capsys):
    plan = tmp_path / "plan.json"
    argv = ["plan", "--example", "four-layer-ab", "--json"]
    assert cli.main(argv + [str(plan)]) == 0
    first = json.loads(plan.read_text())
    assert first["format"].startswith("stackmold-plan/")
    assert cli.main(argv + [str(plan)]) == 0            # its own plan: replaced
    foreign = tmp_path / "data.json"
    foreign.write_text('{"mine": true}')
    capsys.readouterr()
    assert cli.main(argv + [str(foreign)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert foreign.read_text() == '{"mine": true}'
    assert cli.main(argv + [str(foreign), "--overwrite"]) == 0
    assert json.loads(foreign.read_text())["format"].startswith("stackmold-plan/")
    for bad, words in ((tmp_path, "is a folder"), (tmp_path / "no" / "p.json", "does not exist"), ("", "no plan file")):
        assert cli.main(argv + [str(bad)]) == 2
        assert words in capsys.readouterr().err
    assert temp_leftovers(tmp_path) == []


def test_plan_json_never_overwrites_its_input(tmp_path, capsys):
    inst = tmp_path / "inst.json"
    assert cli.main(["plan", "--example", "four-layer-ab", "--json", str(inst)]) == 0
    before = inst.read_bytes()
    assert cli.main(["plan", str(inst), "--json", str(inst)]) == 2
    assert "also an input" in capsys.readouterr().err
    assert inst.read_bytes() == before


# ------------------------------------------------------------------ concurrency and signals

def _cli(out, hold=None, extra=()):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT, os.environ.get("PYTHONPATH", "")]))
    if hold:
        env["STACKMOLD_TEST_SLOW_OUTPUT"] = str(hold)
    return subprocess.Popen([sys.executable, "-m", "StackMold", "build", "--example", "four-layer-ab",
                             "--out", str(out), *extra], cwd=str(out.parent), env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=signals_default.PREEXEC)


def _staging(out):
    return [n for n in os.listdir(out) if n.startswith(outdir.STAGING_PREFIX) and n.endswith(".tmp")] \
        if os.path.isdir(out) else []


def _wait_for(cond, proc, limit=120):
    t0 = time.monotonic()
    while not cond():
        if proc.poll() is not None:
            raise AssertionError("the build ended early: " + proc.stderr.read())
        if time.monotonic() - t0 > limit:
            raise AssertionError("gave up waiting")
        time.sleep(0.05)


def _children(pid):
    out = []
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(name))
    return out


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_two_builds_into_one_folder_give_one_success_and_one_clear_refusal(tmp_path):
    out = tmp_path / "mold"
    first = _cli(out, hold=3)
    _wait_for(lambda: _staging(out), first)
    second = _cli(out)
    _, err2 = second.communicate(timeout=300)
    _, err1 = first.communicate(timeout=300)
    assert first.returncode == 0, err1
    assert second.returncode == 2, err2
    assert "another StackMold build is writing into" in err2 and "Traceback" not in err2
    assert outdir.read_manifest(str(out)) is not None and temp_leftovers(tmp_path) == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_a_signal_while_writing_leaves_no_temp_folder_and_no_child(tmp_path, sig):
    out = tmp_path / "mold"
    proc = _cli(out, hold=30)
    # the staging folder exists and the STEP writer (a forked child) is running
    _wait_for(lambda: _staging(out) and _children(proc.pid), proc)
    kids = _children(proc.pid)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    assert f"stopped by signal {int(sig)}" in err and "Traceback" not in err
    assert temp_leftovers(tmp_path) == []
    assert not out.exists()          # a first build that did not finish leaves nothing
    for k in kids:
        assert not _alive(k), f"STEP writer {k} survived"


def test_a_signal_during_a_rebuild_keeps_the_previous_outputs(tmp_path):
    out = tmp_path / "mold"
    p = _cli(out)
    assert p.wait(timeout=300) == 0
    before = tree(out)
    proc = _cli(out, hold=30, extra=("--kerf", "0.3"))
    _wait_for(lambda: _staging(out), proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert tree(out) == before and temp_leftovers(tmp_path) == []


def test_several_builds_at_once_never_crash(tmp_path):
    out = tmp_path / "mold"
    procs = [_cli(out, extra=("--no-step",)) for _ in range(4)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    for code, err in results:
        assert "Traceback" not in err, err
        assert code == 0 or (code == 2 and "another StackMold build is writing into" in err), err
    assert any(code == 0 for code, _ in results)
    m = outdir.read_manifest(str(out))
    assert m is not None and outdir.changed_files(str(out), m) == []
    assert temp_leftovers(tmp_path) == []


def test_a_folder_built_before_manifests_is_still_stackmolds(small, tmp_path):
    out = tmp_path / "stackmold-demo"
    build(small, out)
    os.unlink(out / outdir.MANIFEST)          # as an older StackMold left it
    os.unlink(out / outdir.LOCK)
    res = build(small, out)
    assert outdir.read_manifest(str(out)) is not None and "report.json" in res.files
    # but not once anything else is in it
    os.unlink(out / outdir.MANIFEST)
    (out / "laser" / "mine.svg").write_text("<svg/>")
    with pytest.raises(OutputError, match="did not write"):
        build(small, out)
    assert (out / "laser" / "mine.svg").exists()
