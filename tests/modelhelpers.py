"""Test helpers: build small model files in memory (import as ``from modelhelpers import make``)."""

from __future__ import annotations

from errbudget.model.modelfile import loads


def toml_value(v):
    if isinstance(v, str):
        return '"' + v.replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v)


def model_text(mechanisation="type1", sources=(), name="test", **sections) -> str:
    """TOML text of a model: ``sections`` maps section name -> {key: value}."""
    lines = [f'name = "{name}"', f'mechanisation = "{mechanisation}"']
    if not sources:
        lines.append("sources = []")
    for sec, table in sections.items():
        lines.append(f"[{sec}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in table.items()]
    for s in sources:
        lines.append("[[sources]]")
        lines += [f"{k} = {toml_value(v)}" for k, v in s.items()]
    return "\n".join(lines) + "\n"


def make(mechanisation="type1", sources=(), **sections):
    """A validated Model built from keyword sections."""
    return loads(model_text(mechanisation, sources, **sections), source="test.toml")

