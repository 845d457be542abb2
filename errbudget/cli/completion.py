"""Shell completion: click's, with file names and the shipped model names where a command takes them.

click completes commands, options and choices; a plain text parameter gets
nothing, and its bash script registers ``complete -F`` without ``-o default``,
so that even bash's own file-name completion is lost. Here:

* every parameter that names a file (a metavar with ``FILE``, ``DIR`` or
  ``.json``, or a model argument) completes file names, and a model argument
  (``MODEL``, gate's ``[MODEL]...``) the shipped model names too;
* the bash script registers ``complete -o nosort -o default -F``, and answers a
  file item with ``compgen -f`` beside the names (click's drops the names there).

:func:`install` registers the three shells' classes with click (``bash``, ``zsh``,
``fish``); the command group calls it at import, which costs no import beyond click.
"""

from __future__ import annotations

import click
from click.shell_completion import (BashComplete, CompletionItem, FishComplete, ZshComplete, _resolve_context,
                                    _resolve_incomplete, add_completion_class)

from ..model.files import shipped_models

#: Parameters that take a model file or a shipped model's name.
MODEL_PARAMS = ("model", "models")
#: Metavar fragments of parameters that take a file or folder name.
PATH_METAVARS = ("FILE", "DIR", ".json")


def _takes_path(param) -> bool:
    if not isinstance(param, click.Parameter) or not isinstance(param.type, click.types.StringParamType):
        return False
    if param.name in MODEL_PARAMS:
        return True
    metavar = param.metavar or ""
    return any(m in metavar for m in PATH_METAVARS)


def path_completions(param, incomplete: str) -> list[CompletionItem] | None:
    """The completions of a file (or model) parameter: matching shipped model names, then a ``file``
    item (the shell lists the files); None for any other parameter (click's own completion)."""
    if not _takes_path(param):
        return None
    items = []
    if param.name in MODEL_PARAMS:
        items = [CompletionItem(name, help="shipped model") for name in sorted(shipped_models())
                 if name.startswith(incomplete)]
    return items + [CompletionItem(incomplete, type="file")]


class _Paths:
    """The completion of a file parameter by :func:`path_completions`, else click's."""

    def get_completions(self, args, incomplete):
        try:
            ctx = _resolve_context(self.cli, self.ctx_args, self.prog_name, args)
            obj, rest = _resolve_incomplete(ctx, args, incomplete)
        except Exception:      # click's own completion decides (and stays silent) on what it cannot parse
            return super().get_completions(args, incomplete)
        items = path_completions(obj, rest)
        return items if items is not None else super().get_completions(args, incomplete)


class Bash(_Paths, BashComplete):
    """Bash: ``-o default`` registered, file items answered by ``compgen -f`` beside the names."""

    source_template = """\
%(complete_func)s() {
    local IFS=$'\\n'
    local response

    response=$(env COMP_WORDS="${COMP_WORDS[*]}" COMP_CWORD=$COMP_CWORD %(complete_var)s=bash_complete $1)

    for completion in $response; do
        IFS=',' read type value <<< "$completion"

        if [[ $type == 'dir' ]]; then
            compopt -o dirnames 2>/dev/null
            COMPREPLY+=($(compgen -d -- "$value"))
        elif [[ $type == 'file' ]]; then
            compopt -o filenames 2>/dev/null
            COMPREPLY+=($(compgen -f -- "$value"))
        elif [[ $type == 'plain' ]]; then
            COMPREPLY+=($value)
        fi
    done

    return 0
}

%(complete_func)s_setup() {
    complete -o nosort -o default -F %(complete_func)s %(prog_name)s
}

%(complete_func)s_setup;
"""


class Zsh(_Paths, ZshComplete):
    """Zsh: click's script (it lists files for a file item itself)."""


class Fish(_Paths, FishComplete):
    """Fish: click's script (it lists files for a file item itself)."""


def install() -> None:
    """Register the completion classes with click, for ``_ERRBUDGET_COMPLETE=bash_source`` and the others."""
    for cls in (Bash, Zsh, Fish):
        add_completion_class(cls, cls.name)
