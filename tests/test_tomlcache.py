"""The trusted cache of parsed data files (fivelink/io/tomlcache.py): a file parsed once is
read back as the same document, an edited file is parsed again, and nothing is read from, or
written to, a cache that is not the caller's own."""

from __future__ import annotations

import datetime
import math
import os

import pytest

from fivelink.exceptions import DataFileError
from fivelink.io import tomlcache
from fivelink.io.toml import read_toml

DOC = """name = "X"
count = 3
ratio = 3.0
tiny = -0.0
big = inf
flags = [true, false]
nested = [[1, 2.5], ["a"]]

[[points]]
name = "p"
position_mm = [1e-300, 2.0, 1.0000000000000002]
"""


@pytest.fixture
def cache(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("FIVELINK_CACHE_DIR", str(d))
    monkeypatch.setattr(tomlcache, "_checked", {})
    return d


def _entries(cache):
    return sorted((cache / tomlcache.SUBDIR).glob("*.json"))


def _same(a, b) -> bool:
    """Equal values of the same types (1 is not 1.0, -0.0 is not 0.0)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) and isinstance(b, float):
        return math.copysign(1, a) == math.copysign(1, b) and a == b
    return type(a) is type(b) and a == b


def test_a_file_read_twice_is_parsed_once_and_read_back_the_same(cache, tmp_path):
    f = tmp_path / "x.toml"
    f.write_text(DOC)
    first = read_toml(f)
    (entry,) = _entries(cache)
    assert entry.stat().st_mode & 0o777 == 0o600
    assert tomlcache.load(f.read_bytes()) is not None  # the second read comes from the entry
    again = read_toml(f)
    assert _same(first, again) and again is not first
    assert again["count"] == 3 and isinstance(again["ratio"], float)
    assert math.copysign(1, again["tiny"]) == -1 and again["big"] == math.inf


def test_the_entry_is_what_a_read_returns_and_an_edit_is_a_new_entry(cache, tmp_path):
    f = tmp_path / "x.toml"
    f.write_text('name = "X"\n')
    read_toml(f)
    (entry,) = _entries(cache)
    entry.write_text('{"name": "from the cache"}')
    assert read_toml(f) == {"name": "from the cache"}  # the cache is read, not the file
    f.write_text('name = "Y"\n')  # an edited file: its own entry, never the old one
    assert read_toml(f) == {"name": "Y"} and len(_entries(cache)) == 2


@pytest.mark.parametrize("bad", ["[1, 2]", "{not json", ""])
def test_an_entry_that_is_not_a_table_counts_as_none(cache, tmp_path, bad):
    f = tmp_path / "x.toml"
    f.write_text('name = "X"\n')
    read_toml(f)
    (entry,) = _entries(cache)
    entry.write_text(bad)
    assert read_toml(f) == {"name": "X"}


def test_nothing_is_read_from_or_written_to_a_cache_others_may_write(cache, tmp_path):
    f = tmp_path / "x.toml"
    f.write_text('name = "X"\n')
    read_toml(f)
    (entry,) = _entries(cache)
    entry.write_text('{"name": "planted"}')
    os.chmod(entry, 0o666)  # an entry others may write is not read
    assert read_toml(f) == {"name": "X"}
    os.chmod(entry, 0o600)
    os.chmod(cache, 0o777)  # nor is a directory others may write used at all
    tomlcache._checked.clear()
    g = tmp_path / "y.toml"
    g.write_text('name = "Y"\n')
    assert read_toml(f) == {"name": "X"} and read_toml(g) == {"name": "Y"}
    assert len(_entries(cache)) == 1


def test_a_document_json_cannot_hold_is_parsed_every_time(cache, tmp_path):
    f = tmp_path / "x.toml"
    f.write_text("when = 1979-05-27\n")
    assert read_toml(f) == {"when": datetime.date(1979, 5, 27)}
    assert _entries(cache) == []


def test_errors_name_the_file_as_before(cache, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(DataFileError, match="malformed TOML"):
        read_toml(bad)
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b'name = "\xe9"\n')
    with pytest.raises(DataFileError, match="is not UTF-8 text"):
        read_toml(latin)
    with pytest.raises(DataFileError, match="file not found"):
        read_toml(tmp_path / "none.toml")
    assert _entries(cache) == []


def test_the_cache_keeps_the_entries_written_last(cache, tmp_path, monkeypatch):
    monkeypatch.setattr(tomlcache, "MAX_ENTRIES", 3)
    for i in range(5):
        f = tmp_path / f"f{i}.toml"
        f.write_text(f"i = {i}\n")
        read_toml(f)
        entry = tomlcache.directory() / f"{tomlcache.entry_key(f.read_bytes())}.json"
        os.utime(entry, (1e9 + i, 1e9 + i))  # distinct times, in write order
    kept = {e.read_text() for e in _entries(cache)}
    assert kept == {'{"i":2}', '{"i":3}', '{"i":4}'}


def test_a_failing_write_only_costs_the_parse_and_leaves_no_temporary(cache, tmp_path, monkeypatch):
    import errno

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(tomlcache.os, "replace", full)
    f = tmp_path / "x.toml"
    f.write_text('name = "X"\n')
    assert read_toml(f) == {"name": "X"}
    assert list((cache / tomlcache.SUBDIR).iterdir()) == []


def test_the_caches_digest_is_hashlibs_sha256():
    import hashlib

    from fivelink.digest import sha256

    for data in (b"", b"abc", bytes(range(256)) * 100):
        assert sha256(data).hexdigest() == hashlib.sha256(data).hexdigest()
    h = sha256()
    h.update(b"ab")
    h.update(b"c")
    assert h.hexdigest() == hashlib.sha256(b"abc").hexdigest()
