"""Opening the files a user names: only regular files, never more than a
stated size, so a FIFO, a device or a symlink to /dev/zero is refused at
once instead of blocking or filling memory."""

import os
import stat

from .errors import InputError

MIB = 1 << 20
MAX_MODEL_BYTES = 1024 * MIB     # a 1 GiB STL is 20 million triangles: far past any sheet stack
MAX_TEXT_BYTES = 64 * MIB        # plan, instance and material files


def check_regular(path, what="file", limit=MAX_MODEL_BYTES):
    """The size of `path` if it is a regular file no larger than `limit`;
    InputError naming the problem otherwise."""
    path = os.fspath(path)
    try:
        st = os.stat(path)          # follows symlinks: the target is what gets read
    except OSError as exc:
        raise InputError(f"cannot read {what} {path}: {exc.strerror or exc}",
                         "check the path and permissions") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{what} {path} is a folder, not a file", "name the file inside it")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a named pipe" if stat.S_ISFIFO(st.st_mode) else
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise InputError(f"{what} {path} is {kind}, not a regular file",
                         "save the model to a file first and name that file")
    if st.st_size > limit:
        raise InputError(f"{what} {path} is {st.st_size / MIB:.0f} MiB, more than the {limit / MIB:.0f} MiB "
                         f"StackMold reads", "simplify or decimate the model, or split it into parts")
    return st.st_size


def read_bytes(path, what="file", limit=MAX_MODEL_BYTES):
    """The whole content of a regular file of at most `limit` bytes."""
    check_regular(path, what, limit)
    path = os.fspath(path)
    try:
        # O_NONBLOCK: a file swapped for a FIFO after the check still cannot block the open
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise InputError(f"{what} {path} is not a regular file", "name a saved file")
            data = f.read(limit + 1)
    except OSError as exc:
        raise InputError(f"cannot read {what} {path}: {exc.strerror or exc}",
                         "check the path and permissions") from None
    if len(data) > limit:
        raise InputError(f"{what} {path} is more than the {limit / MIB:.0f} MiB StackMold reads",
                         "simplify or decimate the model")
    return data
