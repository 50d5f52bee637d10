"""Run examples/linearisation_study.py headless; it ends in its own numeric checks
(eigenvalues vs analytic libration frequencies to 1e-9·n, nonlinear pitch period to 2e-4)
and exits non-zero on a mismatch."""

import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_linearisation_study_runs_and_passes():
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "linearisation_study.py")],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.strip().endswith("PASS")
    assert "roll-yaw 1" in proc.stdout and "pitch" in proc.stdout
