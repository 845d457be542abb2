"""Count what the suite checks: ``assert`` statements and ``pytest.raises`` uses in tests/, via ``ast``.

Run from the repository root: ``python tests/count_checks.py`` (add ``--items`` to also count the
collected test items with ``pytest --collect-only``). Used to show that making the suite faster did
not make it check less.
"""

from __future__ import annotations

import ast
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent


def count(path: pathlib.Path) -> tuple[int, int]:
    """Return (assert statements, pytest.raises calls) in one file."""
    asserts = raises = 0
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Assert):
            asserts += 1
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "raises"
              and isinstance(node.func.value, ast.Name) and node.func.value.id == "pytest"):
            raises += 1
    return asserts, raises


def collected_items() -> int:
    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", str(HERE)],
                         capture_output=True, text=True, cwd=HERE.parent).stdout
    return sum(1 for line in out.splitlines() if "::" in line)


def main(argv: list[str]) -> int:
    total_a = total_r = 0
    for path in sorted(HERE.glob("*.py")):
        a, r = count(path)
        total_a, total_r = total_a + a, total_r + r
        if "-v" in argv:
            print(f"{path.name:36s} assert {a:4d}  pytest.raises {r:3d}")
    print(f"assert statements: {total_a}")
    print(f"pytest.raises:     {total_r}")
    if "--items" in argv:
        print(f"collected items:   {collected_items()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
