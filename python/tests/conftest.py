import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli():
    """The stresslet command line: $STRESSLET_BIN, or built here with cargo."""
    exe = os.environ.get("STRESSLET_BIN")
    if not exe:
        subprocess.run(
            ["cargo", "build", "--release", "-q", "-p", "stresslet-cli"], cwd=ROOT, check=True
        )
        exe = str(ROOT / "target" / "release" / "stresslet")
    return exe
