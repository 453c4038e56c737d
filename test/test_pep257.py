"""Docstring style (PEP 257, ament's convention) as ``ros2 pkg create`` tests it."""
from pathlib import Path

from ament_pep257.main import main
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=[str(ROOT / p) for p in ('cable_hexapod_planner', 'test', 'bench')])
    assert rc == 0, 'Found code style errors / warnings'
