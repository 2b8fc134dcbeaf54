"""One small interface for reporting progress from slow stages.

The CLI prints it (TerminalProgress); FreeCAD maps it onto
Base.ProgressIndicator. `report` returns False when the user asked to stop:
the stage then returns its best result so far (the planner) or raises
`Cancelled`. Once asked, a progress stays cancelled, so every later stage
stops too.
"""

import time


class Cancelled(Exception):
    pass


class Progress:
    def stage(self, name, total=None):
        """A new stage starts (slicing, planning, parts, export...)."""

    def report(self, done, message=""):
        """Work done within the stage; False asks the caller to stop."""
        return True


class NullProgress(Progress):
    pass


class PrintProgress(Progress):
    def __init__(self, stream=None):
        import sys
        self.stream = stream or sys.stderr
        self.name = ""

    def stage(self, name, total=None):
        self.name = name
        print(f"[{name}]", file=self.stream, flush=True)

    def report(self, done, message=""):
        return True


def _is_tty(stream):
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


class TerminalProgress(Progress):
    """Stage names and a count (a percent when the total is known) on a
    stream: one line rewritten in place on a terminal, plain lines
    otherwise (a stage line, then at most one count line every few
    seconds). `cancel()` (e.g. from a signal) makes the next report say
    stop. `where()` names the stage and count, for a message."""

    def __init__(self, stream=None, tty=None, every=None, clock=time.monotonic):
        import sys
        self.stream = stream or sys.stderr
        self.tty = _is_tty(self.stream) if tty is None else bool(tty)
        self.every = every if every is not None else (0.1 if self.tty else 5.0)
        self.clock = clock
        self.name, self.total, self.done, self.message = "", None, 0, ""
        self.cancelled = False
        self._last = None
        self._open = False     # a line in place is showing

    def _text(self):
        if not self.name:
            return ""
        if self.total:
            pct = min(100, int(100 * self.done / self.total))
            count = f" {self.done}/{self.total} ({pct}%)"
        else:
            count = f" {self.done}" if self.done else ""
        msg = f" {self.message}" if self.message and self.tty else ""
        return f"{self.name}{count}{msg}"

    def _show(self, force=False):
        now = self.clock()
        if not force and self._last is not None and now - self._last < self.every:
            return
        self._last = now
        if self.tty:
            self._open = True      # first: a signal may land as soon as the text is out
            self.stream.write("\r\033[K" + self._text()[:150])
        elif self.done:
            self.stream.write(f"  {self._text()}\n")
        self.stream.flush()

    def stage(self, name, total=None):
        self.end_line()
        self.name, self.total, self.done, self.message = name, total, 0, ""
        if self.tty:
            self._show(force=True)
        else:
            self.stream.write(f"[{name}]\n")
            self.stream.flush()
            self._last = self.clock()

    def report(self, done, message=""):
        self.done, self.message = done, str(message or "")
        self._show()
        return not self.cancelled

    def cancel(self):
        self.cancelled = True

    def where(self):
        """'planning 3/10' or '' before any stage."""
        if not self.name:
            return ""
        return f"{self.name}" + (f" {self.done}/{self.total}" if self.total else "")

    def end_line(self):
        """Leave the line in place (ends it) so that what follows starts afresh."""
        if self._open:
            self._open = False
            self.stream.write("\r\033[K" + self._text()[:150] + "\n")    # the stage's last count stays
            self.stream.flush()

    close = end_line


NULL = NullProgress()
