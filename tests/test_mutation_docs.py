"""docs/testing.md lists the equivalent mutants exactly as benchmarks/mutation_sample.py's EQUIVALENT holds them
(the score leaves them out, so the reader must see every one and its reason), and every name there belongs to
a package of the scope."""

from __future__ import annotations

import json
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


def _meta(folder: pathlib.Path, module: str, codes: dict, hashes: dict) -> None:
    path = folder.joinpath(*module.split(".")).with_suffix(".py.meta")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"exit_code_by_key": codes, "hash_by_function_name": hashes}))


def test_a_full_run_keeps_an_earlier_clones_kills_only_where_the_function_is_unchanged(tmp_path, monkeypatch):
    # two clones' mutmut folders written here: the kept verdicts are the earlier clone's kills (exit 1, a
    # timeout) of functions whose hash is the same in both; a survivor, a changed function's kill and an
    # unknown function's kill are not kept, and a package's own functions (__init__.py) are named without it
    here, there = tmp_path / "here" / "mutants", tmp_path / "there" / "mutants"
    m = "errbudget.plant.voyage"
    _meta(here, m, {f"{m}.x_a__mutmut_1": None, f"{m}.x_b__mutmut_1": None}, {"x_a": "1", "x_b": "2"})
    _meta(there, m, {f"{m}.x_a__mutmut_1": 1, f"{m}.x_a__mutmut_2": 0, f"{m}.x_b__mutmut_1": 1,
                     f"{m}.x_c__mutmut_1": 1}, {"x_a": "1", "x_b": "changed", "x_c": "3"})
    _meta(here, "errbudget.alignment.__init__", {"errbudget.alignment.x_d__mutmut_1": None}, {"x_d": "4"})
    _meta(there, "errbudget.alignment.__init__", {"errbudget.alignment.x_d__mutmut_1": -24}, {"x_d": "4"})
    scope = SAMPLE["keep_kills_from"].__globals__
    monkeypatch.setitem(scope, "MUTANTS", here)
    monkeypatch.setitem(scope, "RECORD", here / "sample-results.json")
    assert SAMPLE["keep_kills_from"](there.parent) == 2
    assert json.loads((here / "sample-results.json").read_text()) == {
        f"{m}.x_a__mutmut_1": 1, "errbudget.alignment.x_d__mutmut_1": -24}


def test_a_sample_of_named_packages_draws_only_from_them_and_as_many_as_asked():
    names = [f"{prefix}.x_f__mutmut_{i}" for prefix in SAMPLE["PACKAGES"].values() for i in range(1, 200)]
    whole = SAMPLE["draw"](names, 30, 40)
    part = SAMPLE["draw"](names, 30, 40, ["stochastic/", "plant/"])
    assert list(part) == ["plant/", "stochastic/"] and list(whole) == list(SAMPLE["PACKAGES"])
    for label, drawn in part.items():
        assert len(drawn) == len(set(drawn)) == 40
        assert all(SAMPLE["package_of"](n) == label for n in drawn)
    assert part["plant/"] == whole["plant/"]          # the first package's draw does not depend on the rest


def test_every_equivalent_mutant_is_stamped_with_its_function_hash():
    # benchmarks/equivalent_stamps.json holds mutmut's hash of each entry's function when it was classified
    # (`mutation_sample.py stamp`); an entry without a stamp could never be told stale
    stamped = json.loads((REPO / "benchmarks" / "equivalent_stamps.json").read_text())
    assert set(stamped) == set(SAMPLE["EQUIVALENT"])
    assert all(len(h) == 12 and int(h, 16) >= 0 for h in stamped.values())


def test_an_equivalent_whose_function_changed_or_went_is_stale_and_counted_as_a_mutant(tmp_path, monkeypatch):
    # mutmut numbers a function's mutants in order: once the function is edited an entry's name can denote
    # another edit, so an entry whose function's hash differs from its stamp (or that has no stamp, or whose
    # function is gone) is not left out of the score; stamp() stamps only the entries without a stamp
    scope = SAMPLE["stale_equivalents"].__globals__
    m = "errbudget.plant.voyage"
    monkeypatch.setitem(scope, "EQUIVALENT", {f"{m}.x_a__mutmut_1": "r", f"{m}.x_b__mutmut_2": "r",
                                              f"{m}.x_c__mutmut_3": "r", f"{m}.x_d__mutmut_4": "r"})
    monkeypatch.setitem(scope, "STAMPS", tmp_path / "stamps.json")
    hashes = {f"{m}.x_a": "aaaaaaaaaaaa", f"{m}.x_b": "bbbbbbbbbbbb", f"{m}.x_d": "dddddddddddd"}
    stamped = {f"{m}.x_a__mutmut_1": "aaaaaaaaaaaa", f"{m}.x_b__mutmut_2": "b0b0b0b0b0b0",
               f"{m}.x_c__mutmut_3": "cccccccccccc"}
    assert SAMPLE["stale_equivalents"](hashes, stamped) == [f"{m}.x_b__mutmut_2", f"{m}.x_c__mutmut_3",
                                                            f"{m}.x_d__mutmut_4"]
    (tmp_path / "stamps.json").write_text(json.dumps(stamped))
    assert SAMPLE["stamp"](hashes) == [f"{m}.x_d__mutmut_4"]
    assert json.loads((tmp_path / "stamps.json").read_text()) == {**stamped, f"{m}.x_d__mutmut_4": "dddddddddddd"}
    assert SAMPLE["stale_equivalents"](hashes, SAMPLE["stamps"]()) == [f"{m}.x_b__mutmut_2", f"{m}.x_c__mutmut_3"]
