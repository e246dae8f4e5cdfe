"""The walk-through runs as written: it had indexed `test_scores_` by output
name after the scores moved under "metrics", and nothing ran it."""

import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "train_and_track.py"


def test_train_and_track_runs(tmp_path):
    r = subprocess.run([sys.executable, str(EXAMPLE)], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "held-out accuracy" in r.stdout and "KNN with history: clockwise circle" in r.stdout
    assert (tmp_path / "knn.json").exists()
