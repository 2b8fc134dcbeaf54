"""Output folders that StackMold owns, and single files it may replace.

A build writes a manifest, `.stackmold-manifest.json`, into its output
folder: the relative path, size and SHA-256 of every file it wrote. A later
build replaces or removes only files of that manifest that are unchanged;
anything else in the folder (the user's notes, photos, edited copies) stays.
A non-empty folder without a manifest is not StackMold's and is refused,
naming a free folder to use instead.

    with OwnedFolder(path) as out:        # checks, creates, locks
        write everything under out.staging
        out.commit(relative_paths)        # renames into place, new manifest

Files are written into a staging folder inside the output folder
(`.stackmold-XXXX.tmp`) and renamed into place only when all are complete;
a failure or a signal removes the staging folder. A lock file
(`.stackmold-lock`, fcntl) keeps a second build out of a folder being
written; the second one is refused, not queued.
"""

import errno
import hashlib
import json
import os
import shutil
import signal
import tempfile

from .errors import StackMoldError

MANIFEST = ".stackmold-manifest.json"
LOCK = ".stackmold-lock"
FORMAT = "stackmold-outputs/1"
STAGING_PREFIX = ".stackmold-"
STAGING_SUFFIX = ".tmp"
PLAN_FORMAT_PREFIX = "stackmold-plan/"
SUBFOLDER = "stackmold-mold"
_OWN = (MANIFEST, LOCK)
_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


class OutputError(StackMoldError):
    """An output path StackMold must not or cannot write."""


class BusyError(OutputError):
    """Another build is writing into the same folder."""


# ---------------------------------------------------------------- checks

def _is_own_name(name):
    return name in _OWN or (name.startswith(STAGING_PREFIX) and name.endswith(STAGING_SUFFIX))


def _foreign_entries(folder):
    """Entries of `folder` that are not StackMold's bookkeeping."""
    return sorted(n for n in os.listdir(folder) if not _is_own_name(n))


def _read_only(path):
    """True for a folder nobody may write (mode bits, as root too) or one on a
    read-only file system."""
    try:
        st = os.stat(path)
        if not st.st_mode & 0o222:
            return True
        if hasattr(os, "statvfs") and os.statvfs(path).f_flag & getattr(os, "ST_RDONLY", 1):
            return True
    except OSError:
        return False
    return not os.access(path, os.W_OK | os.X_OK)


def _check_length(path):
    if len(os.fsencode(path)) >= 4096:
        raise OutputError(f"the output path is too long ({len(path)} characters, more than the system allows)",
                          "choose a shorter path")
    for part in path.split(os.sep):
        if len(os.fsencode(part)) > 255:
            raise OutputError(f"the output path has a name of {len(part)} characters ({part[:24]}...), "
                              "more than the 255 a file system allows", "choose a shorter name")


def _nearest_existing(path):
    p = path
    while p and not os.path.exists(p):
        up = os.path.dirname(p)
        if up == p:
            break
        p = up
    return p


def free_alternative(path):
    """A folder that does not exist yet, for a refused `path`: a sub folder
    `path/stackmold-mold` when `path` is a folder one may write into, else
    the sibling `path-mold`; numbered when taken."""
    path = os.path.abspath(path)
    cands = []
    if os.path.isdir(path) and not _read_only(path) and read_manifest(path) is None:
        cands.append(os.path.join(path, SUBFOLDER))
    cands.append(path.rstrip(os.sep) + "-mold")
    for base in cands:
        if not os.path.exists(base):
            return base
    base = cands[0]
    n = 2
    while os.path.exists(f"{base}-{n}"):
        n += 1
    return f"{base}-{n}"


def read_manifest(folder):
    """The manifest of a StackMold output folder, or None."""
    try:
        with open(os.path.join(folder, MANIFEST), encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("files"), list):
        return None
    return data


def legacy_manifest(folder):
    """A manifest for a folder built before StackMold wrote manifests: its
    report.json (format stackmold-report/...) lists the files of the build,
    and the folder holds those files and nothing else. None otherwise."""
    try:
        with open(os.path.join(folder, "report.json"), encoding="utf-8") as f:
            report = json.load(f)
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(report, dict) or not str(report.get("format", "")).startswith("stackmold-report/"):
        return None
    listed = report.get("files")
    if not isinstance(listed, list) or not all(isinstance(x, str) for x in listed):
        return None
    present = []
    for dirpath, dirs, files in os.walk(folder):
        rel_dir = os.path.relpath(dirpath, folder)
        if rel_dir == ".":
            dirs[:] = [d for d in dirs if not _is_own_name(d)]
            files = [n for n in files if not _is_own_name(n)]
        for n in files:
            present.append(os.path.normpath(os.path.join(rel_dir, n)).replace(os.sep, "/"))
    if not present or not set(present) <= set(listed):
        return None
    return {"format": FORMAT, "files": [{"path": r, "sha256": file_digest(os.path.join(folder, r))}
                                        for r in sorted(present)]}


def manifest_of(folder):
    """The manifest of an output folder StackMold wrote (also one written
    before manifests existed), or None."""
    return read_manifest(folder) or legacy_manifest(folder)


def check_folder(path, inputs=(), what="output folder"):
    """The absolute output folder for a user-given `path`, or OutputError
    naming why not and what to use instead. Writes nothing.

    Refused: "" and "." (say which folder), the current folder, a file, a
    folder holding one of `inputs`, a non-empty folder without a StackMold
    manifest, a read-only or unwritable place, an overlong path."""
    if path is None or str(path).strip() == "":
        raise OutputError(f"no {what} given", f"name a new folder, e.g. --out {SUBFOLDER}")
    text = os.fspath(path)
    if "\0" in text:
        raise OutputError(f"the {what} name contains a NUL character", "give an ordinary folder name")
    if text.strip() in (".", "./", ".\\"):
        raise OutputError(f"the {what} '{text}' is the current folder, whose files StackMold would mix with its own",
                          f"name a new folder, e.g. --out {SUBFOLDER}")
    _check_length(os.path.abspath(text))
    out = os.path.realpath(os.path.abspath(text))
    if out == os.path.realpath(os.getcwd()):
        raise OutputError(f"the {what} {out} is the current folder", f"name a new folder, e.g. --out {SUBFOLDER}")
    if out == os.path.dirname(out):
        raise OutputError(f"the {what} {out} is the root of the file system", "name a new folder")
    for inp in inputs or ():
        ip = os.path.realpath(os.path.abspath(os.fspath(inp)))
        if ip == out or ip.startswith(out.rstrip(os.sep) + os.sep):
            raise OutputError(f"the {what} {out} holds the input {ip}",
                              f"write the mold elsewhere, e.g. --out {free_alternative(out)}")
    if os.path.lexists(out) and not os.path.isdir(out):
        raise OutputError(f"{out} exists and is a file, not a folder",
                          f"give a folder path for the outputs, e.g. {out}-mold")
    if os.path.isdir(out):
        if _read_only(out):
            raise OutputError(f"the {what} {out} is read-only",
                              "make it writable or choose a folder you can write to")
        foreign = _foreign_entries(out)
        manifest = manifest_of(out) if foreign else None
        if manifest is not None:
            changed = changed_files(out, manifest)
            if changed:
                raise OutputError(f"{out} holds outputs changed since StackMold wrote them ({', '.join(changed[:5])}); "
                                  "a new build would replace them",
                                  f"move them out of the folder (or delete them), or use {free_alternative(out)}")
        if foreign and manifest is None:
            shown = ", ".join(n + ("/" if os.path.isdir(os.path.join(out, n)) else "") for n in foreign[:5])
            more = f" and {len(foreign) - 5} more" if len(foreign) > 5 else ""
            raise OutputError(
                f"the {what} {out} already holds files StackMold did not write ({shown}{more}); "
                "it replaces only its own outputs",
                f"use a new folder instead, e.g. {free_alternative(out)}")
    else:
        base = _nearest_existing(os.path.dirname(out))
        if not os.path.isdir(base):
            raise OutputError(f"cannot create the {what} {out}: {base} is a file", "choose another folder")
        if _read_only(base):
            raise OutputError(f"cannot create the {what} {out}: {base} is read-only",
                              "choose a folder you can write to")
    return out


def changed_files(folder, manifest):
    """Files of the manifest that are there but no longer as written."""
    out = []
    for e in manifest.get("files", []):
        rel = e.get("path") if isinstance(e, dict) else None
        if not isinstance(rel, str):
            continue
        p = os.path.join(folder, rel)
        if not os.path.lexists(p):
            continue
        ok = {e.get("sha256")} | set(e.get("previous") or ())
        if os.path.islink(p) or not os.path.isfile(p) or file_digest(p) not in ok:
            out.append(rel)
    return out


# ---------------------------------------------------------------- hashing, signals

def file_digest(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class _SignalsHeld:
    """Hold SIGINT/SIGTERM/SIGHUP during a few renames, so that a signal
    does not leave a folder half old, half new; delivered on exit."""

    def __enter__(self):
        self.old = None
        if hasattr(signal, "pthread_sigmask"):
            try:
                self.old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
            except (OSError, ValueError):
                self.old = None
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.old)
        return False


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


# ---------------------------------------------------------------- the folder

class OwnedFolder:
    """An output folder for one build: checked, created if missing, locked,
    with a staging folder (`self.staging`) to write into. `commit(files)`
    moves the files into place; leaving the block without a commit (an
    error, a signal) removes the staging folder and, if this build created
    the output folder, the folder too."""

    def __init__(self, path, inputs=()):
        self.requested = path
        self.inputs = tuple(inputs or ())
        self.path = None
        self.staging = None
        self._created = False
        self._made_below = None
        self._lock_created = False
        self._lock_fd = None
        self.committed = False

    def __enter__(self):
        self.path = check_folder(self.requested, self.inputs)
        try:
            if not os.path.isdir(self.path):
                self._made_below = _nearest_existing(os.path.dirname(self.path))
                os.makedirs(self.path)
                self._created = True
            self._lock()
            check_folder(self.path, self.inputs)   # again, now that nobody else writes here
            self.staging = tempfile.mkdtemp(prefix=STAGING_PREFIX, suffix=STAGING_SUFFIX, dir=self.path)
            os.chmod(self.staging, 0o777 & ~_umask())   # mkdtemp makes it private; the outputs are not
        except BaseException as exc:
            self._cleanup()
            if isinstance(exc, OSError):
                raise OutputError(f"cannot write into the output folder {self.path}: {exc.strerror}",
                                  "choose a folder you can write to") from None
            raise
        return self

    def __exit__(self, exc_type, exc, tb):
        self._cleanup()
        return False

    def _lock(self):
        try:
            import fcntl
        except ImportError:      # not POSIX: no lock, the rest still holds
            self._lock_fd = -1
            return
        lock = os.path.join(self.path, LOCK)
        self._lock_created = not os.path.exists(lock)
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            self._lock_created = False
            if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise BusyError(f"another StackMold build is writing into {self.path} right now",
                                "wait until it has finished, or write into another folder") from None
            raise
        self._lock_fd = fd

    def _cleanup(self):
        if self.staging and os.path.isdir(self.staging):
            shutil.rmtree(self.staging, ignore_errors=True)
        self.staging = None
        if self._lock_fd is not None:
            if not self.committed and read_manifest(self.path) is None and self._lock_created:
                # Leave the folder as it was found: no lock file, and no folder
                # at all if this build made it.
                try:
                    os.unlink(os.path.join(self.path, LOCK))
                except OSError:
                    pass
                if self._created:
                    # the folder, and the parents made for it, if still empty
                    p = self.path
                    while p and p != self._made_below and p != os.path.dirname(p):
                        try:
                            os.rmdir(p)
                        except OSError:
                            break
                        p = os.path.dirname(p)
            if self._lock_fd >= 0:
                os.close(self._lock_fd)      # releases the lock
            self._lock_fd = None

    def commit(self, files):
        """Move the staged `files` (paths relative to the staging folder) into
        the output folder, remove the files of the previous build that this
        one no longer makes, and write the new manifest. Files the user put
        or changed in the folder are never replaced: the commit is refused
        before anything moves."""
        files = sorted(set(files))
        old = manifest_of(self.path) or {"files": []}
        old_hash = {}
        for e in old["files"]:
            if isinstance(e, dict) and isinstance(e.get("path"), str):
                old_hash[e["path"]] = {e.get("sha256")} | set(e.get("previous") or ())
        new = []
        for rel in files:
            src = os.path.join(self.staging, rel)
            new.append({"path": rel, "size": os.path.getsize(src), "sha256": file_digest(src)})
        conflicts = []
        for rel in sorted(set(files) | set(old_hash)):
            dst = os.path.join(self.path, rel)
            if not os.path.lexists(dst):
                continue
            if rel not in old_hash or not os.path.isfile(dst) or os.path.islink(dst):
                conflicts.append(f"{rel} (not written by StackMold)")
            elif file_digest(dst) not in old_hash[rel]:
                conflicts.append(f"{rel} (changed since StackMold wrote it)")
        if conflicts:
            raise OutputError(f"{self.path} holds files StackMold would have to replace: " + ", ".join(conflicts[:5])
                              + (f" and {len(conflicts) - 5} more" if len(conflicts) > 5 else ""),
                              "move them out of the folder (or delete them), or write into another folder, e.g. "
                              + free_alternative(self.path))
        with _SignalsHeld():
            # Until the last rename the manifest accepts both the old and the
            # new content of each file, so an interrupted commit stays ours.
            both = [dict(e, previous=sorted(h for h in old_hash.get(e["path"], ()) if h)) for e in new]
            both += [{"path": p, "sha256": None, "previous": sorted(h for h in hs if h)}
                     for p, hs in old_hash.items() if p not in files]
            self._write_manifest(both)
            for rel in files:
                dst = os.path.join(self.path, rel)
                os.makedirs(os.path.dirname(dst), exist_ok=True)
                os.replace(os.path.join(self.staging, rel), dst)
            for rel in sorted(set(old_hash) - set(files)):
                try:
                    os.unlink(os.path.join(self.path, rel))
                except FileNotFoundError:
                    pass
                self._prune(os.path.dirname(rel))
            self._write_manifest(new)
            self.committed = True
        return [e["path"] for e in new]

    def _prune(self, rel_dir):
        # Sub folders a previous build made and left empty now.
        while rel_dir:
            try:
                os.rmdir(os.path.join(self.path, rel_dir))
            except OSError:
                return
            rel_dir = os.path.dirname(rel_dir)

    def _write_manifest(self, entries):
        from .. import __version__
        data = {"format": FORMAT, "written_by": f"StackMold {__version__}",
                "note": "Files StackMold wrote here; a new build replaces only these.",
                "files": entries}
        write_atomic(os.path.join(self.path, MANIFEST), json.dumps(data, indent=1, sort_keys=True) + "\n")


# ---------------------------------------------------------------- single files

def write_atomic(path, data):
    """Write `data` (str or bytes) to a temp file beside `path`, then rename:
    `path` is either the old file or the whole new one."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=STAGING_SUFFIX, dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
        os.chmod(tmp, 0o666 & ~_umask())    # mkstemp makes 0600; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def is_plan_file(path):
    """True for a JSON file StackMold wrote as a plan (its `format` field)."""
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, ValueError, UnicodeDecodeError):
        return False
    return isinstance(data, dict) and str(data.get("format", "")).startswith(PLAN_FORMAT_PREFIX)


def check_file(path, inputs=(), overwrite=False, what="plan file", is_ours=is_plan_file):
    """The absolute path for a single output file, or OutputError: refused are
    "", a folder, a missing parent folder, a read-only place, one of the
    `inputs`, and an existing file StackMold did not write (unless
    `overwrite`). Writes nothing."""
    if path is None or str(path).strip() == "":
        raise OutputError(f"no {what} name given", "name a file, e.g. --json plan.json")
    text = os.fspath(path)
    if "\0" in text:
        raise OutputError(f"the {what} name contains a NUL character", "give an ordinary file name")
    _check_length(os.path.abspath(text))
    out = os.path.abspath(text)
    if text.endswith(("/", os.sep)) or os.path.isdir(out):
        raise OutputError(f"the {what} {out} is a folder", f"name a file in it, e.g. {os.path.join(out, 'plan.json')}")
    parent = os.path.dirname(out)
    if not os.path.isdir(parent):
        raise OutputError(f"the folder of the {what} {out} does not exist", f"create {parent} first or name another file")
    if _read_only(parent):
        raise OutputError(f"cannot write the {what} {out}: {parent} is read-only", "choose a folder you can write to")
    real = os.path.realpath(out)
    for inp in inputs or ():
        if os.path.realpath(os.path.abspath(os.fspath(inp))) == real:
            raise OutputError(f"the {what} {out} is also an input", "name another file for the output")
    if os.path.lexists(out):
        if not os.path.isfile(out):
            raise OutputError(f"{out} exists and is not a regular file", "name another file")
        if not overwrite and not is_ours(out):
            raise OutputError(f"{out} exists and is not a file StackMold wrote",
                              "name another file, or add --overwrite to replace it")
        if not os.access(out, os.W_OK) or not os.stat(out).st_mode & 0o222:
            raise OutputError(f"{out} is read-only", "make it writable or name another file")
    return out
