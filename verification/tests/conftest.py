import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def build_dir() -> Path:
    b = Path(os.environ.get("WAVE_BUILD_DIR", "build"))
    return b if b.is_absolute() else ROOT / b


def executable(name: str) -> Path:
    p = build_dir() / "bin" / name
    if not p.exists():
        pytest.fail(f"{p} is not built: run ./suite build (or ./suite test, which builds)")
    return p


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: full-resolution runs, not in CI (./suite test skips them)")
