"""tricept.measured: the documents' measured figures, rendered from the JSON that measured them.

Small synthetic documents and JSON files in tmp_path; no study is run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import tricept.measured as m
from tricept.errors import InputError

DATA = {
    "date": "2026-01-02 03:04 UTC",
    "machine": {"cpu": "Test CPU", "cores": 2, "python": "3.11", "cc": None},
    "ratio": 0.123456,
    "count": 1234567,
    "instructions": 16800,
    "error": -0.0228,
    "rows": [{"name": "a", "value": 1.5}, {"name": "b", "value": 2.5}, {"psi_deg": 1.0, "value": 7.0}],
    "nested": {"B x_p rows": {"max": 0.035}, "wrench noise 0.5 N / 0.05 N m": {"std": 0.53}},
    "label": "legs.IyzR",
}

TABLES = """# Tables

| a | b |
| --- | --- |
| 1 | 2 |

text between

| c |
| --- |
| 3 |
"""


@pytest.fixture
def root(tmp_path: Path) -> Path:
    (tmp_path / "docs" / "study").mkdir(parents=True)
    (tmp_path / "docs" / "study" / "s.json").write_text(json.dumps(DATA))
    (tmp_path / "docs" / "study" / "tables.md").write_text(TABLES)
    return tmp_path


def inline(path: str, fmt: str, unit: str = "") -> str:
    return f"<!-- m: docs/study/s.json | {path} | {fmt}{' | ' + unit if unit else ''} -->OLD<!-- /m -->"


def render(root: Path, text: str, where: str = "doc.md") -> str:
    return m.render_text(text, m.Sources(root), where)


def body(rendered: str) -> str:
    """The rendered values alone, the markers stripped."""
    import re
    return re.sub(r"<!-- /?m(easured)?:?[^>]*-->", "", rendered)


@pytest.mark.parametrize("path, fmt, unit, want", [
    ("ratio", ".3g", "", "0.123"),
    ("ratio", ".1%", "", "12.3%"),
    ("ratio", ".1f", "*100", "12.3"),
    ("count", ",.0f", "", "1,234,567"),
    ("count", "d", "", "1234567"),
    ("instructions", ".0f", "/168", "100"),
    ("error", ".2g", "*-1", "0.023"),
    ("label", "", "", "legs.IyzR"),
    ("rows.1.value", "g", "", "2.5"),
    ("rows.name=a.value", "g", "", "1.5"),
    ("rows.psi_deg=1.0.value", "g", "", "7"),
    ("nested.B x_p rows.max", ".3f", "", "0.035"),
    ("nested.wrench noise 0.5 N / 0.05 N m.std", ".2f", "", "0.53"),
])
def test_inline_values_formats_units_and_lookups(root, path, fmt, unit, want):
    out = render(root, f"before {inline(path, fmt, unit)} after\n")
    assert out == f"before <!-- m: docs/study/s.json | {path} | {fmt}{' | ' + unit if unit else ''} -->{want}<!-- /m --> after\n"


def test_provenance_and_missing_stamp(root):
    out = render(root, "Measured <!-- m: docs/study/s.json | @measured -->x<!-- /m -->.")
    assert body(out) == "Measured 2026-01-02 03:04 UTC, Test CPU, 2 cores."
    (root / "docs" / "study" / "bare.json").write_text("{}")
    with pytest.raises(InputError, match=r"doc\.md:1: .*records no date and machine"):
        render(root, "<!-- m: docs/study/bare.json | @measured -->x<!-- /m -->")


def test_table_renderer(root):
    doc = "intro\n<!-- measured: table docs/study/tables.md 2 -->\n| stale |\n<!-- /measured -->\nend\n"
    assert render(root, doc) == "intro\n<!-- measured: table docs/study/tables.md 2 -->\n| c |\n| --- |\n| 3 |\n<!-- /measured -->\nend\n"
    first = render(root, doc.replace("tables.md 2", "tables.md 1"))
    assert "| 1 | 2 |" in first and "| c |" not in first
    with pytest.raises(InputError, match=r"doc\.md:2: renderer table .*has 2 tables, not 3"):
        render(root, doc.replace("tables.md 2", "tables.md 3"))


def test_rendering_is_idempotent(root):
    doc = f"a {inline('ratio', '.3g')}\n<!-- measured: table docs/study/tables.md 1 -->\n<!-- /measured -->\n"
    once = render(root, doc)
    assert render(root, once) == once


def test_unknown_renderer_names_file_and_line(root):
    doc = "line 1\nline 2\n<!-- measured: no-such-renderer x -->\n<!-- /measured -->\n"
    with pytest.raises(InputError, match=r"docs/page\.md:3: unknown renderer 'no-such-renderer' \(known: .*table"):
        render(root, doc, "docs/page.md")


@pytest.mark.parametrize("path", ["nothing", "rows.name=zz.value", "rows.7.value", "nested.B x_p rows.min"])
def test_missing_key_names_file_and_line(root, path):
    doc = f"one\ntwo\nthree {inline(path, 'g')}\n"
    with pytest.raises(InputError, match=rf"docs/page\.md:3: docs/study/s\.json \| {path} \| g: "):
        render(root, doc, "docs/page.md")


def test_missing_file_and_bad_unit(root):
    with pytest.raises(InputError, match="missing"):
        render(root, "<!-- m: docs/study/none.json | ratio | g -->x<!-- /m -->")
    with pytest.raises(InputError, match=r"doc\.md:1: .*a unit change is \*N or /N"):
        render(root, inline("ratio", "g", "+3"))


def test_stale_document_detected_and_rewritten(root):
    page = root / "docs" / "page.md"
    page.write_text(f"# Page\n\nratio {inline('ratio', '.3g')}\n")
    (root / "docs" / "plain.md").write_text("no markers, 0.5 typed in\n")
    stale = m.stale_documents(root)
    assert len(stale) == 1 and stale[0].startswith("docs/page.md: measured figures differ from their JSON (1 line(s))")
    assert m.write_documents(root) == [page]
    assert "-->0.123<!-- /m -->" in page.read_text()
    assert m.stale_documents(root) == [] and m.write_documents(root) == []
    # a new measurement makes the page stale again
    (root / "docs" / "study" / "s.json").write_text(json.dumps({**DATA, "ratio": 0.5}))
    assert [s.split(":")[0] for s in m.stale_documents(root)] == ["docs/page.md"]
