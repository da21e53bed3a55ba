#!/usr/bin/env python3
"""Runs the README's command blocks as written, in order, in a scratch directory that sees the
repository's configs/: the main job of the set-up block (`cargo run ... --` standing for the
built `stresslet`), every line of the shell blocks after it, and the Python blocks with the
given interpreter. A line may exit non-zero only with the code its own comment names
("exit 4"); anything else fails the check.

    python3 .ci/readme_blocks.py target/release/stresslet [path/to/venv/python]
"""

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def blocks(text):
    """(language, body) of each fenced block, in order."""
    return re.findall(r"```(\w+)\n(.*?)```", text, flags=re.S)


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    binary = Path(sys.argv[1]).resolve()
    python = sys.argv[2] if len(sys.argv) > 2 else None
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    work = Path(tempfile.mkdtemp(prefix="readme-"))
    (work / "configs").symlink_to(ROOT / "configs")
    bindir = work / "bin"
    bindir.mkdir()
    (bindir / "stresslet").symlink_to(binary)
    env = dict(os.environ, PATH=f"{bindir}:{os.environ.get('PATH', '')}", STRESSLET_PROGRESS_SECONDS="0")
    failures = []
    ran = 0
    start = time.monotonic()
    for lang, body in blocks(readme):
        if lang == "sh":
            for line in body.splitlines():
                cmd = line.split("#", 1)[0].strip()
                if not cmd or cmd.startswith(("pip ", "cargo test", "cargo install")):
                    continue  # installs, and the test suite this check is part of
                if cmd.startswith("cargo run"):
                    cmd = "stresslet " + cmd.split(" -- ", 1)[1]
                comment = line.split("#", 1)[1] if "#" in line else ""
                allowed = {0} | {int(c) for c in re.findall(r"exit (\d+)", comment)}
                r = subprocess.run(cmd, shell=True, cwd=work, env=env, capture_output=True, text=True)
                ran += 1
                if r.returncode not in allowed:
                    failures.append(f"{cmd}\n  exit {r.returncode} (allowed {sorted(allowed)}): {r.stderr.strip()[-400:]}")
        elif lang == "python" and python is not None:
            script = work / f"block{ran}.py"
            script.write_text(body, encoding="utf-8")
            r = subprocess.run([python, str(script)], cwd=work, env=env, capture_output=True, text=True, timeout=900)
            ran += 1
            if r.returncode != 0:
                failures.append(f"python block {script.name}\n  exit {r.returncode}: {r.stderr.strip()[-800:]}")
    took = time.monotonic() - start
    if failures:
        print(f"README blocks: {len(failures)} of {ran} failed (scratch directory kept: {work})")
        for f in failures:
            print(" -", f)
        sys.exit(1)
    print(f"README blocks: all {ran} ran as written ({took:.0f} s)")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
