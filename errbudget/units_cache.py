"""The on-disk caches behind :mod:`errbudget.units`: pint's parsed definitions and parsed quantities.

Both live in the user cache folder (or ``$ERRBUDGET_CACHE_DIR``; empty turns
them off), are written atomically (a temporary file, then a rename; a manifest
written last), are keyed by errbudget's and pint's versions and sources, and
any failure falls back to parsing with pint: a cache can make a run faster,
never different.
"""

from __future__ import annotations

import math
import os
import pathlib
import shutil
import sys
import tempfile

from . import __version__

#: Environment variable naming the folder of the parsed-definitions cache; empty disables the cache.
CACHE_ENV = "ERRBUDGET_CACHE_DIR"



def default_cache_dir() -> pathlib.Path | None:
    """``$ERRBUDGET_CACHE_DIR`` if set (empty: no cache), else the user cache folder of errbudget."""
    if CACHE_ENV in os.environ:
        return pathlib.Path(os.environ[CACHE_ENV]) if os.environ[CACHE_ENV] else None
    try:
        import platformdirs  # a dependency of pint

        return platformdirs.user_cache_path("errbudget", appauthor=False)
    except Exception:  # pragma: no cover - no home folder, or no platformdirs
        return None


_MANIFEST = "manifest.txt"
_DEFINITIONS_FILE = "errbudget_units.txt"


def cached_registry(pint, text: str, cache_dir: pathlib.Path):
    """The registry through pint's disk cache in a folder named by pint's version and our definitions."""
    import hashlib  # with pint: only when the registry is built

    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
    folder = cache_dir / f"pint-{pint.__version__}-{digest}"
    manifest = folder / _MANIFEST
    try:
        names = manifest.read_text(encoding="ascii").split()
    except OSError:
        names = []
    if names and all((folder / n).is_file() for n in names):
        return pint.UnitRegistry(folder / _DEFINITIONS_FILE, cache_folder=folder)
    folder.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=".tmp-", dir=folder))
    try:
        (tmp / _DEFINITIONS_FILE).write_text(text, encoding="utf-8")
        ureg = pint.UnitRegistry(tmp / _DEFINITIONS_FILE, cache_folder=tmp)  # parses and fills the cache
        names = sorted(p.name for p in tmp.iterdir() if p.is_file())
        for name in names:
            os.replace(tmp / name, folder / name)
        (tmp / _MANIFEST).write_text("\n".join(names) + "\n", encoding="ascii")
        os.replace(tmp / _MANIFEST, manifest)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return ureg


#: Most entries the parsed-quantity cache keeps (the most recently added; about 100 bytes each).
PARSED_CACHE_SIZE = 512
_PARSED_FORMAT = 1


class ParsedCache:
    """A disk cache of finished conversions, so that a repeat run need not import pint (0.2 s).

    Maps ``("parse", text, expected)`` to what :func:`parse` returns for that
    string and tuple of expected units, ``(si_value, unit)``, ``("scale", unit,
    expected)`` to the SI value of one ``unit`` of a multiplicative unit (so that
    ``"<number> <unit>"`` is the number times it, however many numbers), and
    ``("factor", from_unit, (to_unit,))`` to :func:`factor`'s number. Only successes are
    stored (an error is raised afresh, by pint, every time), and only finite
    values; the result of a conversion depends on nothing but its arguments,
    the definitions and the code, so the file is named by a digest of
    errbudget's version, this module's source (the definitions and the
    aliases), pint's version and the identity of pint's files; a change of any
    of them starts a new file. The file records that header and is used only
    when the header matches and every entry is well formed; otherwise it is
    ignored as a whole.

    New entries are written once, at exit: the file is re-read, merged (the
    newest entries last, at most :data:`PARSED_CACHE_SIZE` kept), written to
    a temporary file in the same folder and renamed over the old one (atomic),
    so a concurrent reader sees the old or the new file, never a partial one;
    concurrent writers may lose each other's new entries, which are then
    simply parsed again. Any failure (no cache folder, read-only, corrupt,
    unreadable) falls back to parsing with pint; the results are the same
    either way.
    """

    def __init__(self):
        self.entries = None       # key -> (value, unit); None until loaded
        self.new = {}
        self.path = None
        self.header = None

    def get(self, key):
        if self.entries is None:
            self._load()
        return self.entries.get(key)

    def put(self, key, value: float, unit: str) -> None:
        if self.entries is None or self.path is None or not isinstance(value, float) or not math.isfinite(value):
            return   # (no cache folder: nothing is kept, so that memory stays bounded in a long process)
        if len(self.new) >= PARSED_CACHE_SIZE:
            return
        if not self.new:
            import atexit

            atexit.register(self.save)
        self.entries[key] = self.new[key] = (value, unit)

    def _load(self) -> None:
        self.entries = {}
        try:
            folder = default_cache_dir()
            if folder is None:
                return
            self.header = _parsed_header()
            if self.header is None:
                return
            import hashlib
            import json

            digest = hashlib.sha256(json.dumps(self.header, sort_keys=True).encode()).hexdigest()[:16]
            self.path = pathlib.Path(folder) / f"parsed-{digest}.json"
            self.entries = self._read()
        except Exception:  # the cache is an optimisation only
            self.entries = {}

    def _read(self) -> dict:
        import json

        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}
        if not isinstance(data, dict) or data.get("header") != self.header:
            return {}
        out = {}
        rows = data.get("entries")
        if not isinstance(rows, list):
            return {}
        for row in rows[-PARSED_CACHE_SIZE:]:   # (a file written with a larger limit reads as its newest rows)
            if not (isinstance(row, list) and len(row) == 5):
                return {}
            kind, text, expected, value, unit = row
            if not (kind in ("parse", "scale", "factor") and isinstance(text, str) and isinstance(expected, list)
                    and all(isinstance(u, str) for u in expected) and isinstance(value, float)
                    and math.isfinite(value) and isinstance(unit, str)
                    and (unit == "" and len(expected) == 1 if kind == "factor" else unit in expected)):
                return {}
            out[(kind, text, tuple(expected))] = (value, unit)
        return out

    def save(self) -> None:
        """Merge the new entries into the file (atomic rename); errors are ignored."""
        if not self.new or self.path is None:
            return
        try:
            import json

            merged = self._read()
            for key in self.new:
                merged.pop(key, None)
            merged.update(self.new)
            rows = [[k[0], k[1], list(k[2]), v[0], v[1]] for k, v in merged.items()][-PARSED_CACHE_SIZE:]
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".tmp-parsed-", suffix=".json", dir=self.path.parent)
            try:
                with os.fdopen(fd, "w", encoding="utf-8") as fh:
                    json.dump({"header": self.header, "entries": rows}, fh, separators=(",", ":"))
                os.replace(tmp, self.path)
            except BaseException:
                os.unlink(tmp)
                raise
            self.new = {}
        except Exception:
            pass


def _parsed_header() -> dict | None:
    """What a parse result depends on besides its arguments, found without importing pint (None: unknown)."""
    import hashlib
    import importlib.util

    spec = importlib.util.find_spec("pint")
    if spec is None or not spec.origin:
        return None
    here = pathlib.Path(spec.origin).parent
    versions = sorted(p.name[5:-10] for p in here.parent.glob("pint-*.dist-info"))
    if len(versions) != 1:
        return None
    files = []
    for name in ("__init__.py", "default_en.txt", "constants_en.txt"):
        st = (here / name).stat()
        files.append([name, st.st_size, st.st_mtime_ns])

    return {"format": _PARSED_FORMAT, "errbudget": __version__, "pint": versions[0], "pint_path": str(here),
            "pint_files": files, "units_source": hashlib.sha256((pathlib.Path(__file__).parent / "units.py").read_bytes() + pathlib.Path(__file__).read_bytes()).hexdigest(),
            "python": list(sys.version_info[:2])}
