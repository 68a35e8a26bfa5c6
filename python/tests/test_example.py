"""The README's example script runs and draws its figure."""

import pathlib
import subprocess
import sys

from conftest import REPO


def test_the_example_designs_walks_and_plots(tmp_path):
    script = REPO / "python" / "examples" / "design_and_walk.py"
    done = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "J = 163.80 N^2 m s" in done.stdout
    assert "20 steps" in done.stdout
    png = pathlib.Path(tmp_path) / "walk.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
