"""The per-user cache of answers (gaitopt.base.user_cache): an answer comes back bit
for bit, only for its own inputs and code, and a cache that cannot be used only costs
the time of computing the answer."""

import math
import os

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gaitopt.base.user_cache import PACKAGE, JsonCache, cache_root, fingerprint


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("GAITOPT_TEST_SWITCH", raising=False)
    return JsonCache("answers", "GAITOPT_TEST_SWITCH")


def test_an_answer_comes_back_under_its_inputs_only(cache, tmp_path):
    assert cache.get("a") is None
    cache.put("a", {"state": [0.1, -0.2], "walked": True})
    assert cache.get("a") == {"state": [0.1, -0.2], "walked": True}
    assert cache.get("b") is None
    assert cache_root() == tmp_path
    assert cache.path("a").parent == tmp_path / "answers"


@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), max_size=8))
def test_floats_come_back_bit_for_bit(values):
    with pytest.MonkeyPatch.context() as mp:
        import tempfile
        folder = tempfile.mkdtemp()
        mp.setenv("GAITOPT_CACHE_DIR", folder)
        cache = JsonCache("floats", "GAITOPT_TEST_SWITCH")
        cache.put("x", values)
        back = cache.get("x")
    assert [math.copysign(1, v) for v in back] == [math.copysign(1, v) for v in values]   # -0.0 too
    assert back == values


def test_a_file_cut_short_edited_or_of_other_inputs_is_no_answer(cache):
    cache.put("a", [1.0])
    path = cache.path("a")
    path.write_text(path.read_text()[:-3])
    assert cache.get("a") is None
    path.write_text('{"inputs": "b", "answer": [2.0]}')   # another key's file under this name
    assert cache.get("a") is None
    path.write_text("[1.0]")
    assert cache.get("a") is None


def test_nan_is_not_kept(cache):
    cache.put("a", [float("nan")])
    assert not cache.path("a").exists()


def test_switched_off_it_neither_reads_nor_writes(cache, monkeypatch):
    cache.put("a", [1.0])
    for value in ("0", "false", "OFF", " no "):
        monkeypatch.setenv("GAITOPT_TEST_SWITCH", value)
        assert cache.get("a") is None
        cache.put("b", [2.0])
    monkeypatch.setenv("GAITOPT_TEST_SWITCH", "1")
    assert cache.get("a") == [1.0] and cache.get("b") is None


def test_a_folder_that_cannot_be_written_only_costs_time(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(blocked))
    cache = JsonCache("answers", "GAITOPT_TEST_SWITCH")
    cache.put("a", [1.0])   # no error
    assert cache.get("a") is None
    assert blocked.read_text() == "not a folder"
    assert not [name for name in os.listdir(tmp_path) if name != "file"]


def test_the_fingerprint_changes_with_any_module(tmp_path):
    import shutil
    copy = tmp_path / "gaitopt"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert fingerprint(copy) == fingerprint(PACKAGE)
    deep = sorted(copy.rglob("*.py"))[-1]
    deep.write_text(deep.read_text() + "\n# an edit\n")
    assert fingerprint(copy) != fingerprint(PACKAGE)


def test_a_full_cache_keeps_its_most_recently_used_half(cache, monkeypatch):
    import gaitopt.base.user_cache as user_cache

    monkeypatch.setattr(user_cache, "MAX_ENTRIES", 6)
    for i in range(6):
        JsonCache("answers", "GAITOPT_TEST_SWITCH").put(str(i), [float(i)])   # a process each
        os.utime(cache.path(str(i)), (1000.0 + i, 1000.0 + i))
    assert len(list(cache.path("0").parent.iterdir())) == 6   # not past MAX_ENTRIES: all kept
    assert cache.get("0") == [0.0]   # read: now the most recently used
    JsonCache("answers", "GAITOPT_TEST_SWITCH").put("6", [6.0])   # 7 files > 6: down to 3
    kept = [key for key in map(str, range(7)) if cache.get(key) is not None]
    assert kept == ["0", "5", "6"]


def test_a_folder_past_its_limit_keeps_its_most_recently_used_files_with_their_companions(tmp_path):
    """The compiled libraries' cache (base.native) is pruned like the answers: the least
    recently used half goes, each library with its checksum; other files stay."""
    import os

    from gaitopt.base.user_cache import prune_folder

    for i in range(6):
        (tmp_path / f"lib{i}.so").write_text("x")
        (tmp_path / f"lib{i}.so.sha256").write_text("y")
        os.utime(tmp_path / f"lib{i}.so", (1000 + i, 1000 + i))
    (tmp_path / "notes.txt").write_text("z")
    prune_folder(tmp_path, ".so", 6, companion=".sha256")
    assert len(list(tmp_path.iterdir())) == 13   # not past the limit: all kept
    (tmp_path / "lib6.so").write_text("x")
    prune_folder(tmp_path, ".so", 6, companion=".sha256")
    # 7 past 6: the newest 3 (half the limit) stay.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lib4.so", "lib4.so.sha256", "lib5.so", "lib5.so.sha256",
                                                          "lib6.so", "notes.txt"]
