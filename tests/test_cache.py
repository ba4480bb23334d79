"""`ahcgen cache list | clear | prune` and the size limit (ahcgen/cache.py): what is listed,
what goes first (least recently used), what is never touched."""
from __future__ import annotations

import json
import os

import pytest

from helpers import run_cli

from ahcgen import cache

LIB = "ab" * 32  # a library entry's folder name: 64 hex digits
SIM = "0123456789abcdef-0123456789ab"  # a simulate entry's: <16 hex>-<12 hex>


def _entry(root, name, size, used):
    d = root / name
    d.mkdir(parents=True)
    (d / "blob").write_bytes(b"x" * size)
    os.utime(d, (used, used))
    return d


@pytest.fixture
def root(tmp_path, monkeypatch):
    monkeypatch.setenv("AHCGEN_CACHE", str(tmp_path))
    monkeypatch.delenv("AHCGEN_CACHE_LIMIT", raising=False)
    return tmp_path


def test_entries_are_listed_by_kind_least_recent_first_and_nothing_else(root):
    _entry(root, LIB, 1000, 2_000_000)
    _entry(root, SIM, 3000, 1_000_000)
    (root / "notes").mkdir()  # not a cache entry's name: never listed, never removed
    (root / ("cd" * 31)).mkdir()  # 62 hex digits: not one either
    got = cache.entries()
    assert [(e.kind, e.path.name, e.size) for e in got] == [("simulate", SIM, 3000), ("library", LIB, 1000)]
    assert cache.clear() and cache.entries() == []
    assert (root / "notes").is_dir() and (root / ("cd" * 31)).is_dir()


def test_prune_removes_the_least_recently_used_until_it_fits(root):
    old = _entry(root, "1" * 64, 400, 1_000_000)
    mid = _entry(root, "2" * 64, 400, 2_000_000)
    new = _entry(root, "3" * 64, 400, 3_000_000)
    cache.touch(old)  # used now: the most recent
    gone = cache.prune(900)
    assert [e.path for e in gone] == [mid]
    assert old.is_dir() and new.is_dir() and not mid.exists()
    assert cache.prune(0) == []  # 0: no limit
    assert [e.path for e in cache.prune(100, keep=old)] == [new] and old.is_dir()


@pytest.mark.parametrize("text, expected", [("", cache.DEFAULT_LIMIT), ("0", 0), ("1500", 1500),
                                            ("2K", 2048), ("500M", 500 << 20), ("1.5G", 3 << 29), ("2GB", 2 << 30)])
def test_limit_parses_sizes(monkeypatch, text, expected):
    monkeypatch.setenv("AHCGEN_CACHE_LIMIT", text)
    assert cache.limit() == expected


def test_cli_lists_prunes_and_clears(root):
    _entry(root, LIB, 5000, 1_000_000)
    _entry(root, SIM, 7000, 2_000_000)
    r = run_cli("cache", "list", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["total_bytes"] == 12000 and doc["limit_bytes"] == cache.DEFAULT_LIMIT
    assert [e["kind"] for e in doc["entries"]] == ["library", "simulate"]
    r = run_cli("cache", "list")
    assert r.returncode == 0 and str(root) in r.stdout and "2 entries" in r.stdout, r.stdout
    r = run_cli("cache", "prune", env={"AHCGEN_CACHE_LIMIT": "8000"})
    assert r.returncode == 0 and "removed 1 entries" in r.stdout, r.stdout + r.stderr
    assert not (root / LIB).exists() and (root / SIM).is_dir()
    r = run_cli("cache", "clear")
    assert r.returncode == 0 and "removed 1 entries" in r.stdout and not (root / SIM).exists()


def test_a_bad_limit_is_one_line_exit_2(root):
    r = run_cli("cache", "prune", env={"AHCGEN_CACHE_LIMIT": "lots"}, in_process=False)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ahcgen: error: environment: AHCGEN_CACHE_LIMIT: "), lines
