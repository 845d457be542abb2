"""Shell completion: the generated bash function, run in bash, offers files and the shipped model names.

Oracle: the folder's own listing and the package's shipped model names (errbudget.model.files), against
what bash's COMPREPLY holds after the completion function that ``_ERRBUDGET_COMPLETE=bash_source`` prints.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys

import pytest

from clihelpers import run
from errbudget.model.files import shipped_models

pytestmark = pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")


@pytest.fixture(scope="module")
def complete(tmp_path_factory):
    """``complete(words)`` -> COMPREPLY of the bash completion of ``errbudget WORDS`` (the last one being
    completed), in a folder holding mymodel.toml, data.csv and a sub-folder runs/."""
    folder = tmp_path_factory.mktemp("completion")
    for name in ("mymodel.toml", "data.csv", "other.json"):
        (folder / name).write_text("x")
    (folder / "runs").mkdir()
    script = run(env={"_ERRBUDGET_COMPLETE": "bash_source"}).stdout
    (folder / "complete.bash").write_text(script)
    # the completion calls the program by the name it completes: a wrapper running this tree's errbudget
    wrapper = folder / "bin" / "errbudget"
    wrapper.parent.mkdir()
    wrapper.write_text(f'#!/bin/sh\nexec {sys.executable} -m errbudget "$@"\n')
    wrapper.chmod(0o755)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path), "PATH": f"{wrapper.parent}{os.pathsep}{os.environ['PATH']}"}

    def complete(*words):
        quoted = " ".join(shlex.quote(w) for w in ("errbudget", *words))    # '' for an empty last word
        program = (f"source complete.bash\nCOMP_WORDS=({quoted})\nCOMP_CWORD={len(words)}\n"
                   '_errbudget_completion errbudget\nprintf "%s\\n" "${COMPREPLY[@]}"\n')
        r = subprocess.run(["bash", "--norc", "-c", program], cwd=folder, env=env, capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 0, r.stderr
        return sorted(x for x in r.stdout.splitlines() if x)

    return complete


def test_the_script_keeps_bash_file_completion():
    script = run(env={"_ERRBUDGET_COMPLETE": "bash_source"}).stdout
    assert "complete -o nosort -o default -F _errbudget_completion errbudget" in script


def test_model_completes_shipped_names_and_files(complete):
    assert complete("budget", "type1") == sorted(n for n in shipped_models() if n.startswith("type1"))
    assert complete("budget", "my") == ["mymodel.toml"]
    everything = complete("gate", "")
    assert set(shipped_models()) <= set(everything) and {"mymodel.toml", "data.csv", "runs"} <= set(everything)


@pytest.mark.parametrize("words, expected", [
    (("budget", "-o", "d"), ["data.csv"]),
    (("allan", "d"), ["data.csv"]),
    (("diff", "o"), ["other.json"]),
    (("diff", "other.json", "m"), ["mymodel.toml"]),
    (("gate", "--junit", "r"), ["runs"]),
    (("optimize", "--catalog", "m"), ["mymodel.toml"]),
    (("report", "--out-dir", "r"), ["runs"]),               # a folder: folders only
    (("report", "--models", "d"), []),                       # data.csv is no folder
    (("filter", "--design", "type2"), sorted(n for n in shipped_models() if n.startswith("type2"))),
])
def test_file_parameters_complete_files(complete, words, expected):
    assert complete(*words) == expected


def test_options_and_commands_still_complete(complete):
    assert complete("budget", "--ev") == ["--every"]
    assert "diff" in complete("di")


def test_zsh_gets_the_names_and_a_file_item():
    """click's zsh script lists files itself for a ``file`` item: the names come first, then that item."""
    r = run(env={"_ERRBUDGET_COMPLETE": "zsh_complete", "COMP_WORDS": "errbudget budget type2", "COMP_CWORD": "2"})
    lines = r.stdout.splitlines()
    triples = [tuple(lines[i:i + 3]) for i in range(0, len(lines), 3)]
    names = sorted(n for n in shipped_models() if n.startswith("type2"))
    assert [v for t, v, _ in triples if t == "plain"] == names and ("file", "type2", "_") in triples


def test_every_file_parameter_completes_files():
    """Walk every command: a parameter whose metavar names a file, a folder or a model answers with a file
    (or dir) item through click's public Parameter.shell_complete; a time or a requirement with none."""
    import click

    from errbudget.cli import cli

    ctx = click.Context(cli)
    seen = set()
    for name in cli.list_commands(ctx):
        command = cli.get_command(ctx, name)
        for param in command.params:
            metavar = param.metavar or ""
            kinds = {item.type for item in param.shell_complete(click.Context(command, parent=ctx), "x")}
            if "DIR" in metavar:
                assert kinds == {"dir"}, (name, param.name)
            elif "MODEL" in metavar or "FILE" in metavar or metavar.endswith((".json", ".toml")):
                assert "file" in kinds, (name, param.name)
                seen.add(param.name)
            elif metavar in ("TIME", "REQUIREMENT"):
                assert kinds == set(), (name, param.name)
    assert {"model", "models", "output", "plot_path", "record", "old", "new", "catalog_path", "design_path"} <= seen


def test_completion_uses_no_private_click_name():
    import ast
    import pathlib

    import errbudget.cli.completion as completion

    tree = ast.parse(pathlib.Path(completion.__file__).read_text())
    imported = [(node.module, a.name) for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                and (node.module or "").startswith("click") for a in node.names]
    assert imported and not [n for _, n in imported if n.startswith("_")], imported
