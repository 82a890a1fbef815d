"""The C++ tests' tiers (tests/tiers.hpp) and the Python ones (verification/analysis/tiers.py) are the same
three numbers: the header's text is parsed, so a change to one file alone fails here."""
import re
from pathlib import Path

from verification.analysis import tiers

HEADER = Path(__file__).resolve().parents[2] / "tests" / "tiers.hpp"
PAIRS = {"kernel": "KERNEL", "regression": "REGRESSION", "cross_method": "CROSS_METHOD"}


def header_constants(text: str) -> dict[str, float]:
    """`inline constexpr double NAME = VALUE;` of the header (comments stripped), by name."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    found = re.findall(r"inline\s+constexpr\s+double\s+(\w+)\s*=\s*([-+0-9.eE]+)\s*;", text)
    names = [n for n, _ in found]
    assert len(names) == len(set(names)), f"a tier declared twice in {HEADER}: {names}"
    return {n: float(v) for n, v in found}


def test_header_declares_exactly_the_three_tiers_of_tiers_py():
    cpp = header_constants(HEADER.read_text())
    assert set(cpp) == set(PAIRS), f"{HEADER} declares {sorted(cpp)}, expected {sorted(PAIRS)}"
    for cname, pyname in PAIRS.items():
        assert cpp[cname] == getattr(tiers, pyname), (cname, cpp[cname], pyname, getattr(tiers, pyname))


def test_the_parser_sees_a_changed_value():
    text = HEADER.read_text().replace("regression = 1e-10;", "regression = 1e-9;")
    assert header_constants(text)["regression"] == 1e-9 != tiers.REGRESSION
