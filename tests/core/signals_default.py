"""Signal dispositions for a CLI under test that is sent a signal.

A suite started under nohup passes SIGHUP to its children ignored, and one
started in the background by a non-interactive shell passes SIGINT ignored;
the CLI rightly keeps a signal ignored that its caller ignores. A test that
sends the build a signal starts it with the dispositions of an ordinary
shell (Popen's preexec_fn), however the suite itself was started."""

import os
import signal


def reset():
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)


PREEXEC = reset if os.name == "posix" else None
