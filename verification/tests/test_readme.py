"""README.md is for users and its answer table is generated (CI tier, no solver): at most 150
lines; the table between its markers is `answer-table` of the committed summary
(docs/report_summary.json, a report's summary.json as written); every docs/ file the index lists
exists and opens with its summary."""
import json
import re

from verification.page import answer_table
from verification.tests.conftest import ROOT

README = ROOT / "README.md"


def test_readme_is_short():
    n = len(README.read_text().splitlines())
    assert n <= 150, f"README.md has {n} lines: the measurements and notes belong in docs/"


def test_the_answer_table_is_generated_from_the_committed_summary():
    text = README.read_text()
    summary = json.loads((ROOT / "docs" / "report_summary.json").read_text())
    assert answer_table.replace_in(text, answer_table.table(summary)) == text, \
        "README's answer table differs from the committed summary's: run " \
        "python3 -m verification answer-table docs/report_summary.json --readme README.md"


def test_every_docs_file_is_listed_and_opens_with_its_summary():
    index = (ROOT / "docs" / "README.md").read_text()
    listed = set(re.findall(r"\]\(([a-z_]+\.md)\)", index))
    present = {p.name for p in (ROOT / "docs").glob("*.md")} - {"README.md"}
    assert listed == present, (listed ^ present)
    for name in sorted(present):
        head = (ROOT / "docs" / name).read_text().split("\n\n", 2)
        assert head[0].startswith("# ") and head[1].startswith("**Summary.**"), name
