"""Shell completion on click's public API: file names and the shipped model names where a command takes them.

click completes commands, options and choices by itself; a plain text
parameter gets nothing, and its bash script registers ``complete -F`` without
``-o default``, so that even bash's own file-name completion is lost. Here:

* each parameter that names a file or folder is declared with
  ``shell_complete=`` one of :func:`complete_file`, :func:`complete_dir` or —
  a model argument (``MODEL``, gate's ``[MODEL]...``, ``--design MODEL2``) —
  :func:`complete_model`, which offers the shipped model names beside the files
  (click calls them through :meth:`click.Parameter.shell_complete`);
* :class:`Bash` (a :class:`click.shell_completion.BashComplete` with its own
  ``source_template``) registers ``complete -o nosort -o default -F`` and answers
  a ``file`` item with ``compgen -f`` *beside* the plain items (click's script
  empties the list there, dropping the model names); zsh and fish keep click's
  scripts, which list files for a ``file`` item themselves.

:func:`install` registers :class:`Bash` for ``_ERRBUDGET_COMPLETE=bash_source``
(:func:`click.shell_completion.add_completion_class`); the command group calls it at
import, which costs no import beyond click.
"""

from __future__ import annotations

from click.shell_completion import BashComplete, CompletionItem, add_completion_class

from ..model.files import shipped_models


def complete_file(ctx, param, incomplete: str) -> list[CompletionItem]:
    """Completion of a file parameter: one ``file`` item, the shell lists the matching files."""
    return [CompletionItem(incomplete, type="file")]


def complete_dir(ctx, param, incomplete: str) -> list[CompletionItem]:
    """Completion of a folder parameter: one ``dir`` item, the shell lists the matching folders."""
    return [CompletionItem(incomplete, type="dir")]


def complete_model(ctx, param, incomplete: str) -> list[CompletionItem]:
    """Completion of a model argument: the shipped model names that start with ``incomplete``, then
    the files (a model file)."""
    names = [CompletionItem(name, help="shipped model") for name in sorted(shipped_models())
             if name.startswith(incomplete)]
    return names + complete_file(ctx, param, incomplete)


class Bash(BashComplete):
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


def install() -> None:
    """Register :class:`Bash` with click, for ``_ERRBUDGET_COMPLETE=bash_source`` (zsh and fish: click's)."""
    add_completion_class(Bash, Bash.name)
