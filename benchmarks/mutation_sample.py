"""Mutation score of the physics core from a random sample of mutants (docs/testing.md, "Mutation testing").

A full mutmut run over the packages of ``[tool.mutmut]`` is thousands of mutants, hours on two cores; a
uniform random sample of each package's mutants gives its score with a binomial confidence interval::

    python benchmarks/mutation_sample.py run            # draw the sample (seed 24), run it, print the table
    python benchmarks/mutation_sample.py run --per-package 80 --seed 7
    python benchmarks/mutation_sample.py report         # the table from the last results, no run
    python benchmarks/mutation_sample.py names          # the sampled mutant names, one a line

``run`` first makes mutmut generate the mutants (``mutmut run`` of one mutant: the generation and, the
first time, the stats run that records which tests cover each function), then lists every mutant name
of the ``mutants/`` folder, draws ``--per-package`` names per package with ``random.Random(seed)``
from the sorted names, and runs exactly those with one ``mutmut run NAME ...``. The score is
killed / (killed + survived), the mutants listed in :data:`EQUIVALENT` left out; a timeout counts as
killed (the mutant changed the behaviour), "no tests" (no selected test calls the function) as
survived. The interval is Clopper-Pearson's exact 95 % interval of a binomial proportion.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import random
import shutil
import subprocess
import sys

from scipy.stats import beta

ROOT = pathlib.Path(__file__).resolve().parent.parent
MUTANTS = ROOT / "mutants"

#: package label -> prefix of its mutant names (the scope of docs/testing.md)
PACKAGES = {
    "plant/": "errbudget.plant.",
    "stochastic/": "errbudget.stochastic.",
    "engine/budget.py": "errbudget.engine.budget.",
    "engine/horizontal.py": "errbudget.engine.horizontal.",
    "filtering/": "errbudget.filtering.",
    "alignment/": "errbudget.alignment.",
}

#: Mutants no test can kill: same behaviour, reason given (docs/testing.md lists them).
EQUIVALENT: dict[str, str] = {}

KILLED = {1, 3, 24, -24, 152, 255, 36}        # test failure, pytest internal error, timeouts
SURVIVED = {0, 33, 5}                         # tests pass; no test covers the function


def mutant_names() -> list[str]:
    """Every generated mutant name (the keys of mutmut's ``.meta`` files), sorted."""
    names = []
    for meta in MUTANTS.rglob("*.py.meta"):
        names.extend(json.loads(meta.read_text())["exit_code_by_key"])
    return sorted(names)


def results() -> dict[str, int | None]:
    """Exit code of every mutant run so far (None: not run)."""
    out: dict[str, int | None] = {}
    for meta in MUTANTS.rglob("*.py.meta"):
        out.update(json.loads(meta.read_text())["exit_code_by_key"])
    return out


def package_of(name: str) -> str | None:
    for label, prefix in PACKAGES.items():
        if name.startswith(prefix):
            return label
    return None


def draw(names: list[str], seed: int, per_package: int) -> dict[str, list[str]]:
    """``per_package`` names drawn uniformly without replacement from each package's sorted mutants."""
    rng = random.Random(seed)
    sample = {}
    for label in PACKAGES:
        population = [n for n in names if package_of(n) == label]
        sample[label] = sorted(rng.sample(population, min(per_package, len(population))))
    return sample


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a binomial proportion k/n."""
    a = (1.0 - level) / 2.0
    lo = 0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1.0 - a, k + 1, n - k))
    return lo, hi


def mutmut() -> list[str]:
    exe = shutil.which("mutmut")
    if exe is None:
        sys.exit("mutmut is not installed: pip install '.[mutation]'")
    return [exe]


def table(sample: dict[str, list[str]], codes: dict[str, int | None]) -> str:
    rows = ["| scope | mutants | sampled | killed | survived | equivalent | not run | score | 95 % interval |",
            "|---|--:|--:|--:|--:|--:|--:|--:|--:|"]
    population = mutant_names()
    survivors = []
    for label, names in sample.items():
        killed = survived = equivalent = not_run = 0
        for name in names:
            code = codes.get(name)
            if name in EQUIVALENT:
                equivalent += 1
            elif code in KILLED:
                killed += 1
            elif code in SURVIVED:
                survived += 1
                survivors.append(name)
            else:
                not_run += 1
        n = killed + survived
        total = sum(1 for p in population if package_of(p) == label)
        score = f"{100.0 * killed / n:.0f} %" if n else "-"
        lo, hi = clopper_pearson(killed, n) if n else (0.0, 1.0)
        rows.append(f"| `{label}` | {total} | {len(names)} | {killed} | {survived} | {equivalent} | {not_run} "
                    f"| {score} | {100 * lo:.0f}-{100 * hi:.0f} % |")
    if survivors:
        rows.append("")
        rows.append("survived: " + " ".join(survivors))
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("run", "report", "names"))
    parser.add_argument("--seed", type=int, default=24)
    parser.add_argument("--per-package", type=int, default=60)
    parser.add_argument("--max-children", type=int, default=2)
    args = parser.parse_args(argv)

    if not any(MUTANTS.rglob("*.py.meta")):
        # generate the mutants and make the stats run (once); one cheap mutant runs
        subprocess.run(mutmut() + ["run", "--max-children", "1", "errbudget.plant.channels.x_acts_on_axes__mutmut_1"],
                       cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    names = mutant_names()
    sample = draw(names, args.seed, args.per_package)
    print(f"seed {args.seed}, {args.per_package} mutants drawn per package from {len(names)}", file=sys.stderr)
    chosen = [n for group in sample.values() for n in group]
    if args.action == "names":
        print("\n".join(chosen))
        return 0
    if args.action == "run":
        to_run = [n for n in chosen if n not in EQUIVALENT]
        subprocess.run(mutmut() + ["run", "--max-children", str(args.max_children)] + to_run, cwd=ROOT, check=True)
    print(table(sample, results()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
