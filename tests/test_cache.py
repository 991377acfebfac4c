"""The reproduction's cache: its key covers everything a result depends on (Python and C
sources, the built extension, the numeric libraries' versions, the scenario), and the report
says which commit produced it."""

from __future__ import annotations

import json
import shutil

import pytest

import twr.experiments as experiments
import twr.firmware.export
from twr.experiments import code_version, run_experiment
from twr.util.provenance import git_commit
from twr.util.serialise import jsonable


@pytest.fixture
def c_sources(tmp_path, monkeypatch):
    """A copy of libtwr's sources that the code version reads instead of the real ones."""
    copy = tmp_path / "csrc"
    shutil.copytree(twr.firmware.export.csrc_dir(), copy)
    monkeypatch.setattr(twr.firmware.export, "csrc_dir", lambda: copy)
    return copy


def test_an_edited_c_source_changes_the_code_version(c_sources):
    before = code_version()
    source = sorted((c_sources / "src").glob("*.c"))[0]
    source.write_text(source.read_text() + "\n/* changed */\n")
    assert code_version() != before


def test_a_rebuilt_extension_changes_the_code_version(tmp_path, monkeypatch):
    built = tmp_path / "_libtwr.so"
    built.write_bytes(b"build one")
    monkeypatch.setattr(experiments, "_extension_file", lambda: built)
    before = code_version()
    built.write_bytes(b"build two")
    assert code_version() != before


def test_the_extension_found_is_the_one_the_engine_loads():
    import twr._libtwr

    assert experiments._extension_file().samefile(twr._libtwr.__file__)


@pytest.mark.parametrize("library", ["numpy", "scipy", "control"])
def test_a_numeric_library_version_changes_the_code_version(monkeypatch, library):
    from importlib import metadata

    before = code_version()
    real = metadata.version
    monkeypatch.setattr(
        metadata, "version", lambda name: "0.0.1" if name == library else real(name)
    )
    assert code_version() != before


def test_a_rebuilt_c_engine_is_not_served_from_the_cache(tmp_path, monkeypatch):
    built = tmp_path / "_libtwr.so"
    built.write_bytes(b"build one")
    monkeypatch.setattr(experiments, "_extension_file", lambda: built)
    out = tmp_path / "out"
    first = run_experiment("T", quick=True, out=out)
    assert not first.meta["cached"]
    assert run_experiment("T", quick=True, out=out).meta["cached"]
    built.write_bytes(b"build two")
    again = run_experiment("T", quick=True, out=out)
    assert not again.meta["cached"] and again.meta["key"] != first.meta["key"]


def test_the_report_names_the_git_commit(tmp_path):
    from twr.report import reproduce

    reproduce(tmp_path, quick=True, names=("T",), progress=False)
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert doc["git_commit"] == git_commit()
    if git_commit() is None:
        pytest.skip("not a git checkout: no commit to print")
    assert f"git commit {git_commit()}" in (tmp_path / "report.md").read_text()


def _entry(out, name):
    (json_file,) = (out / "cache").glob(f"{name}-*.json")
    return json_file, json_file.with_suffix(".npz")


@pytest.mark.parametrize(
    ("damage", "words"),
    [
        ("truncate npz", "BadZipFile"),
        ("truncate json", "JSONDecodeError"),
        ("empty npz", ""),
        ("json without metrics", "KeyError"),
    ],
)
def test_an_unreadable_cache_entry_is_recomputed_and_says_so(tmp_path, damage, words):
    fresh = run_experiment("T", quick=True, out=tmp_path)
    json_file, npz_file = _entry(tmp_path, "T")
    if damage == "truncate npz":
        npz_file.write_bytes(npz_file.read_bytes()[:40])
    elif damage == "truncate json":
        json_file.write_text(json_file.read_text()[:50])
    elif damage == "empty npz":
        npz_file.write_bytes(b"")
    else:
        json_file.write_text('{"name": "T", "meta": {}}')
    again = run_experiment("T", quick=True, out=tmp_path)
    assert not again.meta["cached"]
    note = again.meta["cache_note"]
    assert note.startswith(f"cache entry {json_file.stem} was unreadable (") and words in note
    assert note.endswith("recomputed")
    assert jsonable(again.metrics, exact=True) == jsonable(fresh.metrics, exact=True)  # NaN as null
    # the recomputed entry replaced the damaged one: the next run reuses it
    assert run_experiment("T", quick=True, out=tmp_path).meta["cached"]


def test_the_command_line_reports_a_recomputed_entry_on_one_line(tmp_path, capsys):
    from twr.cli import main

    assert main(["experiment", "T", "--quick", "--out", str(tmp_path)]) == 0
    _, npz_file = _entry(tmp_path, "T")
    npz_file.write_bytes(b"PK\x03\x04 truncated")
    capsys.readouterr()
    assert main(["experiment", "T", "--quick", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "was unreadable" in err[0] and "recomputed" in err[0]


def test_a_cache_entry_is_written_through_temporary_names(tmp_path, monkeypatch):
    """A write that fails half-way leaves no entry (and no temporary file) behind."""
    import numpy as np

    def fail(path, **arrays):
        with open(path, "wb") as f:
            f.write(b"PK half")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", fail)
    with pytest.raises(OSError, match="disk full"):
        run_experiment("T", quick=True, out=tmp_path)
    assert list((tmp_path / "cache").iterdir()) == []


@pytest.mark.parametrize("edit", ["metric", "array", "checksums gone"])
def test_an_edited_cache_entry_is_recomputed_not_served(tmp_path, edit):
    """A metric changed by hand came back with "cached": true; the checksums saved with the
    entry catch it, and the recomputed result is the fresh one."""
    fresh = run_experiment("T", quick=True, out=tmp_path)
    json_file, npz_file = _entry(tmp_path, "T")
    if edit == "metric":
        payload = json.loads(json_file.read_text())
        name = sorted(payload["metrics"])[0]
        payload["metrics"][name] = 12345.0
        json_file.write_text(json.dumps(payload, indent=1))
    elif edit == "array":
        import numpy as np

        with np.load(npz_file) as data:
            arrays = {k: data[k] for k in data.files}
        key = sorted(arrays)[0]
        arrays[key] = arrays[key] + 1.0
        np.savez_compressed(npz_file, **arrays)
    else:
        json_file.with_suffix(".sha256").unlink()
    again = run_experiment("T", quick=True, out=tmp_path)
    assert not again.meta["cached"]
    assert "checksums" in again.meta["cache_note"] and "recomputed" in again.meta["cache_note"]
    assert jsonable(again.metrics, exact=True) == jsonable(fresh.metrics, exact=True)
    assert run_experiment("T", quick=True, out=tmp_path).meta["cached"]
