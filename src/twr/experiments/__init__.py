"""The paper's experiments as data plus small registered functions.

Each experiment has a scenario file ``scenarios/<name>.toml`` (robot, gains, initial state,
horizon, grids; a ``[quick]`` table overrides any entry for a short CI run) and a function
registered with :func:`register` that turns the scenario into an :class:`ExperimentResult`
(JSON-able metrics and named arrays). Figures are drawn from saved results by the
experiment's plot function, never during the computation.

Results are cached under ``<out>/cache`` by a hash of the scenario, the quick flag and the
code (Python and C sources, the built extension, the numpy/scipy/python-control versions): a
rerun with the same inputs reuses them (floats stored exactly, so a reused result equals a
fresh one), and each finished experiment is written at once, so a later failure loses
nothing.
"""

from __future__ import annotations

import copy
import hashlib
import importlib
import json
import math
import time
import tomllib
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from twr.params import read_toml
from twr.util.serialise import atomic_path, dumps, read_json, write_atomic

__all__ = [
    "ExperimentResult",
    "Experiment",
    "EXPERIMENTS",
    "ORDER",
    "CATALOGUE",
    "NAMES",
    "experiment_id",
    "register",
    "load_scenario",
    "code_version",
    "cache_key",
    "run_experiment",
    "draw_figures",
    "load_result",
]

#: Every experiment once, in report order (the paper's figure order): its short id (the one
#: the report, the scenario file and the cache use), the name that says what it does (either
#: picks it on the command line), and the module that registers it.
CATALOGUE = (
    ("E1", "upright-and-speed-tracking", "e1"),
    ("SS", "fastest-certified-settling", "settling"),
    ("C1", "equal-settling-time", "comparisons"),
    ("C2", "equal-closed-loop-polynomial", "comparisons"),
    ("C3", "equal-initial-torque", "comparisons"),
    ("PF", "lqr-pareto-front", "pareto"),
    ("R", "robustness-to-mass-inertia-height", "robustness"),
    ("T", "torque-limits", "torque"),
    ("S", "stability-region", "stability"),
    ("N", "delay-and-noise", "feedback"),
    ("M", "model-mismatch", "mismatch"),
    ("F", "friction-and-slip", "friction"),
    ("H", "hobby-robot-hardware", "hobby"),
    ("A", "arena-leaderboard", "arena"),
)
#: Experiment ids in report order.
ORDER = tuple(ident for ident, _, _ in CATALOGUE)
#: The name of each experiment id.
NAMES = {ident: name for ident, name, _ in CATALOGUE}
_MODULES = {ident: module for ident, _, module in CATALOGUE}


def experiment_id(name: str) -> str:
    """The id of the experiment ``name`` (its id in any case, or its name); a ``ValueError``
    listing both otherwise."""
    key = str(name).strip()
    by_name = {n: ident for ident, n in NAMES.items()}
    ident = key.upper() if key.upper() in NAMES else by_name.get(key.lower())
    if ident is None:
        known = ", ".join(f"{i} ({n})" for i, n in NAMES.items())
        raise ValueError(f"experiment must be one of {known}; got {name!r}")
    return ident


@dataclass
class ExperimentResult:
    """What one experiment measured: ``metrics`` (JSON-able, every number the report uses),
    ``arrays`` (named numpy arrays for the figures) and ``meta`` (scenario, timing, key)."""

    name: str
    metrics: dict
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def save(self, stem: Path) -> None:
        """Write ``stem.json``, ``stem.npz`` and their checksums ``stem.sha256``, each
        atomically (the checksums last: an entry without them is not served), so a killed
        run leaves no part-written entry and an edited one is recomputed."""
        with atomic_path(stem.with_suffix(".npz")) as tmp:
            np.savez_compressed(tmp, **self.arrays)
        payload = {"name": self.name, "metrics": self.metrics, "meta": self.meta}
        write_atomic(stem.with_suffix(".json"), dumps(payload, indent=1, exact=True))  # bit for bit
        write_atomic(stem.with_suffix(".sha256"), _checksums(stem))


def _checksums(stem: Path) -> str:
    """The SHA-256 of an entry's ``.json`` and ``.npz`` files, one line each."""
    lines = []
    for suffix in (".json", ".npz"):
        digest = hashlib.sha256(stem.with_suffix(suffix).read_bytes()).hexdigest()
        lines.append(f"{digest}  {stem.name}{suffix}\n")
    return "".join(lines)


def load_result(stem: Path) -> ExperimentResult:
    """Read a result written by :meth:`ExperimentResult.save` (``null`` numbers as NaN).

    Raises
    ------
    ValueError
        When the entry's files do not match the checksums saved with them (edited by hand,
        or damaged), or the checksums are missing.
    """
    payload = read_json(stem.with_suffix(".json"))
    with open(stem.with_suffix(".npz"), "rb") as f, np.load(f) as data:  # closed if bad
        arrays = {k: data[k] for k in data.files}
    result = ExperimentResult(payload["name"], payload["metrics"], arrays, payload["meta"])
    try:
        saved = stem.with_suffix(".sha256").read_text()
    except FileNotFoundError:
        raise ValueError("no checksums saved with it") from None
    if saved != _checksums(stem):
        raise ValueError("its files do not match the checksums saved with them")
    return result


@dataclass(frozen=True)
class Experiment:
    """A registered experiment: its scenario name, what it reproduces, its compute function
    ``run(scenario, quick) -> ExperimentResult`` and
    ``plot(result) -> [(file, Figure, caption)]``."""

    name: str
    title: str
    paper: str
    run: Callable
    plot: Callable


EXPERIMENTS: dict[str, Experiment] = {}


def register(name: str, title: str, paper: str, plot: Callable):
    """Decorator registering ``run`` as the experiment ``name``."""

    def wrap(run):
        EXPERIMENTS[name] = Experiment(name, title, paper, run, plot)
        return run

    return wrap


def _ensure_loaded() -> None:
    for module in sorted(set(_MODULES.values())):
        importlib.import_module(f"{__name__}.{module}")


def get(name: str) -> Experiment:
    _ensure_loaded()
    return EXPERIMENTS[experiment_id(name)]


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load_scenario(
    name: str, quick: bool = False, *, path: str | Path | None = None, robot=None
) -> dict:
    """The scenario of experiment ``name`` (package data), with ``[quick]`` applied if asked.

    ``path``: a user's scenario TOML whose entries override the packaged ones (any table,
    including its own ``[quick]``); ``robot``: a :class:`~twr.params.RobotParams` that
    replaces the scenario's ``[robot]``.
    """
    text = resources.files(__package__).joinpath("scenarios", f"{name.upper()}.toml").read_text()
    data = tomllib.loads(text)
    if path is not None:
        user = read_toml(path, "scenario file")  # regular, UTF-8, at most 1 MiB
        unknown = sorted(set(user) - set(data))
        if unknown:
            raise ValueError(
                f"scenario file {path}: unknown tables {unknown} for {name.upper()}; "
                f"allowed {sorted(data)}"
            )
        _check_entries(path, {k: v for k, v in user.items() if k != "quick"}, data)
        if "quick" in user:  # its [quick] overrides any entry of the quick run it makes
            if not isinstance(user["quick"], dict):
                raise ValueError(f"scenario file {path}: quick must be a table")
            quick_base = _merge({k: v for k, v in data.items() if k != "quick"},
                                data.get("quick", {}))  # fmt: skip
            _check_entries(path, user["quick"], quick_base, "quick.")
    else:
        user = {}
    # the package's scenario, its [quick] (if asked), then the user's entries and their [quick]
    package_quick, user_quick = data.pop("quick", {}), user.pop("quick", {})
    data = _merge(data, package_quick) if quick else data
    data = _merge(data, user)
    data = _merge(data, user_quick) if quick else data
    if robot is not None:
        data["robot"] = {**robot.to_dict(), "plant": data.get("robot", {}).get("plant", "paper")}
    return data


def _check_entries(path, user: dict, base: dict, where: str = "") -> None:
    """A user's scenario names only entries the packaged one has, each of the same kind (a
    number for a number, a table for a table...), so a typo or ``dt_s = "x"`` is an error
    naming the entry instead of being ignored or failing deep inside a run."""
    for key, value in user.items():
        name = f"{where}{key}"
        if key not in base:
            raise ValueError(f"scenario file {path}: unknown entry {name}; allowed {sorted(base)}")
        known = base[key]
        if isinstance(known, dict):
            if not isinstance(value, dict):
                raise ValueError(f"scenario file {path}: {name} must be a table")
            _check_entries(path, value, known, f"{name}.")
        elif isinstance(known, bool) or isinstance(value, bool):
            if type(value) is not type(known):
                raise ValueError(f"scenario file {path}: {name} must be {type(known).__name__}")
        elif isinstance(known, int | float) and not isinstance(value, int | float):
            raise ValueError(f"scenario file {path}: {name} must be a number; got {value!r}")
        elif isinstance(known, int | float):
            _check_number(path, name, key, value, known)
        elif isinstance(known, str) and not isinstance(value, str):
            raise ValueError(f"scenario file {path}: {name} must be a string; got {value!r}")


#: Most a count of a scenario (an ``n_*`` or ``*_steps`` entry) may grow over the packaged
#: value: a grid of 1e9 points is refused before it is allocated.
COUNT_GROWTH = 100


def _check_number(path, name: str, key: str, value, known) -> None:
    """A user's number: finite (TOML has nan and inf), a count an integer in [1,
    :data:`COUNT_GROWTH` x the packaged one], a step (``*_step*``) > 0 (0 never ends a
    range)."""
    where = f"scenario file {path}: {name}"
    if not math.isfinite(value):
        raise ValueError(f"{where} must be a finite number; got {value!r}")
    if key.startswith("n_") or key.endswith("_steps"):
        high = COUNT_GROWTH * max(int(known), 10)
        if not (isinstance(value, int) and 1 <= value <= high):
            raise ValueError(f"{where} must be an integer in [1, {high}]; got {value!r}")
    if "_step" in key and not key.endswith("_steps") and not value > 0:
        raise ValueError(f"{where} must be a number > 0; got {value!r}")


#: What reading a damaged cache entry raises (truncated zip or JSON, missing keys...).
UNREADABLE = (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile)

#: The libraries whose versions enter the code version: their numerics make the results.
NUMERIC_LIBRARIES = ("numpy", "scipy", "control")


def _extension_file() -> Path | None:
    """The built C extension ``twr._libtwr`` (found without importing it), or None."""
    import importlib.util

    spec = importlib.util.find_spec("twr._libtwr")
    return Path(spec.origin) if spec is not None and spec.origin else None


def _c_source_files() -> list[Path]:
    """libtwr's C sources and headers (source checkout or shipped copy), or [] without."""
    from twr.firmware.export import csrc_dir

    try:
        root = csrc_dir()
    except FileNotFoundError:
        return []
    return sorted(p for p in root.rglob("*") if p.suffix in (".c", ".h") and p.is_file())


def _library_versions() -> dict[str, str]:
    from importlib import metadata

    versions = {}
    for name in NUMERIC_LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "absent"
    return versions


def code_version() -> str:
    """Hash of everything the results depend on besides the scenario: the package's Python
    sources and data files, libtwr's C sources and the built extension (a rebuilt or edited
    C engine invalidates the cache), and the versions of numpy, scipy and python-control."""
    from twr import __version__

    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256(__version__.encode())
    for path in sorted(root.rglob("*")):
        if path.suffix in (".py", ".toml") and "__pycache__" not in path.parts:
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
    for path in _c_source_files():
        h.update(path.name.encode())
        h.update(path.read_bytes())
    extension = _extension_file()
    h.update(b"extension:" + (extension.read_bytes() if extension else b"none"))
    h.update(json.dumps(_library_versions(), sort_keys=True).encode())
    return h.hexdigest()[:16]


def cache_key(name: str, scenario: dict, quick: bool, version: str | None = None) -> str:
    """Hash of everything an experiment's result depends on: its name, scenario, quick flag
    and the code version; a rerun with the same key reuses the cached result."""
    text = json.dumps(
        {"name": name, "scenario": scenario, "quick": quick, "code": version or code_version()},
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_experiment(
    name: str,
    *,
    quick: bool = False,
    out: Path | None = None,
    use_cache: bool = True,
    version: str | None = None,
    scenario_path: str | Path | None = None,
    robot=None,
) -> ExperimentResult:
    """Run experiment ``name`` (or reuse its cached result under ``out/cache``), optionally
    on a user's scenario file or robot (see :func:`load_scenario`)."""
    exp = get(name)
    scenario = load_scenario(exp.name, quick, path=scenario_path, robot=robot)
    key = cache_key(exp.name, scenario, quick, version)
    stem, note = None, None
    if out is not None:
        cache = Path(out) / "cache"
        cache.mkdir(parents=True, exist_ok=True)
        stem = cache / f"{exp.name}-{key}"
        if use_cache and stem.with_suffix(".json").exists() and stem.with_suffix(".npz").exists():
            try:
                result = load_result(stem)
            except UNREADABLE as exc:  # a truncated or edited entry is recomputed
                note = (
                    f"cache entry {stem.name} was unreadable ({type(exc).__name__}: {exc}); "
                    "recomputed"
                )
            else:
                result.meta["cached"] = True
                return result
    start = time.perf_counter()
    result = exp.run(scenario, quick)
    if note:
        result.meta["cache_note"] = note
    result.meta.update(
        {
            "scenario": scenario,
            "quick": quick,
            "key": key,
            "cached": False,
            "seconds": time.perf_counter() - start,
            "title": exp.title,
            "paper": exp.paper,
        }
    )
    if stem is not None:
        result.save(stem)
    return result


def draw_figures(result: ExperimentResult) -> tuple[list[tuple[str, bytes, str]], str | None]:
    """The figures of ``result`` as ``[(file name, PNG bytes, caption)]`` and None, or ``[]``
    and the error (``"Type: message"``) when its plot function fails: a figure that cannot be
    drawn (say after a failed matching) is reported like a failed computation."""
    from twr.figures.plotting import figure_png

    try:
        return [
            (f, figure_png(fig), caption) for f, fig, caption in get(result.name).plot(result)
        ], None
    except Exception as exc:  # any failure of one experiment's figures; the others go on
        return [], f"{type(exc).__name__}: {exc}"
