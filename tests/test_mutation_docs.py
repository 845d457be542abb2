"""docs/testing.md lists the equivalent mutants exactly as benchmarks/mutation_sample.py's EQUIVALENT holds them
(the score leaves them out, so the reader must see every one and its reason), and every name there belongs to
a package of the scope."""

from __future__ import annotations

import pathlib
import runpy

REPO = pathlib.Path(__file__).resolve().parents[1]
SAMPLE = runpy.run_path(str(REPO / "benchmarks" / "mutation_sample.py"))


def test_the_docs_list_every_equivalent_mutant_with_its_reason():
    doc = (REPO / "docs" / "testing.md").read_text(encoding="utf-8")
    start = doc.index("### Equivalent mutants of the samples")
    section = doc[start:doc.index("\n### ", start + 1)]
    listed = [line for line in section.splitlines() if line.startswith(("* ", "  * "))]
    assert "\n".join(listed) + "\n" == SAMPLE["equivalents_markdown"]()
    assert len([line for line in listed if line.startswith("  * ")]) == len(SAMPLE["EQUIVALENT"])


def test_every_equivalent_mutant_is_in_the_scope_and_has_a_reason():
    for name, reason in SAMPLE["EQUIVALENT"].items():
        assert SAMPLE["package_of"](name) is not None, name
        assert "__mutmut_" in name and len(reason) > 20, name
