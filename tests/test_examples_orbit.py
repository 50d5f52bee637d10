"""Runs examples/propagators_orsted.py headless with a short span and checks its outputs."""

from __future__ import annotations

import pytest

from tests._examples import load_example


@pytest.fixture(scope="module")
def example():
    return load_example("propagators_orsted")


def test_example_runs_and_passes_its_check(example, tmp_path, capsys):
    assert example.main(["--span", "3h", "--step", "120s", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "check: |Kepler − SGP4| after one orbit" in out and "OK" in out
    png = tmp_path / "propagators_orsted.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_example_check_can_fail(example, tmp_path, monkeypatch):
    """The numeric check is live: an impossible band makes the script return 1."""
    monkeypatch.setattr(example, "KEPLER_BAND_KM", (0.0, 1.0))
    assert example.main(["--span", "2h", "--step", "300s", "--out", str(tmp_path)]) == 1
