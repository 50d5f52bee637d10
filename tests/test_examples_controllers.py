"""Runs examples/pointing_pd_vs_mpc.py headless (short) and checks its outputs."""

from __future__ import annotations

import json

import pytest

from tests._examples import load_example


@pytest.fixture(scope="module")
def example():
    return load_example("pointing_pd_vs_mpc")


def test_example_runs_and_passes_its_check(example, tmp_path, capsys):
    assert example.main(["--duration", "150", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "check: both within 0.5 deg RMS" in out and "OK" in out
    png = tmp_path / "pointing_pd_vs_mpc.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((tmp_path / "mpc_summary.json").read_text())
    assert summary["fallback_count"] == 0 and summary["solves"] == 150


def test_example_check_can_fail(example, tmp_path, monkeypatch):
    """The numeric check is live: an impossible accuracy makes the script return 1."""
    monkeypatch.setattr(example, "RMS_LIMIT_DEG", 1e-6)
    assert example.main(["--duration", "120", "--out", str(tmp_path)]) == 1
