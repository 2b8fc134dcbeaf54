"""Run every benchmark in this folder (bench_*.py) and print their tables.
Benchmarks print numbers; they assert nothing about time."""

import platform
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def machine():
    cpu = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{platform.system()} {platform.release()}, {os.cpu_count()} cores, {cpu}, Python {platform.python_version()}"


def main(argv):
    only = set(argv)
    print(f"# StackMold benchmarks on {machine()}\n")
    failed = 0
    for script in sorted(HERE.glob("bench_*.py")):
        if only and script.stem not in only and script.stem[6:] not in only:
            continue
        print(f"## {script.stem}\n", flush=True)
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, str(script)], cwd=HERE.parents[1])
        print(f"\n({script.name}: {time.perf_counter() - t0:.1f} s, exit {r.returncode})\n", flush=True)
        failed += r.returncode != 0
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
