"""Atomic output: files written whole or not at all (quadc.io.files)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from quadc.exceptions import InputError, OutputExistsError
from quadc.io.background import Encoding
from quadc.io.files import Staging, fill


def test_staged_files_appear_only_when_committed(tmp_path):
    targets = [tmp_path / "out" / "deep" / "a.csv", tmp_path / "out" / "deep" / "a.mcap"]
    with Staging(targets) as staging:
        # Made beforehand, empty, beside their targets; filled by other processes.
        assert set(staging.temporary) == set(targets)
        for target, tmp in staging.temporary.items():
            assert tmp.parent == target.parent and tmp.name.startswith(".")
            assert tmp.stat().st_size == 0
        jobs = {t.name: (lambda t=t: fill(staging.temporary[t], t.name.encode())) for t in targets}
        assert Encoding(jobs).result() == {"a.csv": 5, "a.mcap": 6}
        assert not any(t.exists() for t in targets)
        staging.commit()
    assert [t.read_bytes() for t in targets] == [b"a.csv", b"a.mcap"]
    assert sorted(p.name for p in targets[0].parent.iterdir()) == ["a.csv", "a.mcap"]
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(targets[0].stat().st_mode) == 0o666 & ~umask  # as open() makes it


def test_leaving_without_commit_removes_the_staged_files_and_the_folders_made(tmp_path):
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "other.txt").write_text("mine")
    targets = [tmp_path / "new" / "sub" / "a.csv", kept / "a.mcap"]
    with pytest.raises(RuntimeError, match="check failed"), Staging(targets) as staging:
        for tmp in staging.temporary.values():
            fill(tmp, b"half")
        raise RuntimeError("check failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept"]  # new/sub is gone
    assert [p.name for p in kept.iterdir()] == ["other.txt"]


def test_a_target_that_exists_is_refused_before_and_at_commit(tmp_path):
    target = tmp_path / "a.csv"
    target.write_text("keep me")
    with pytest.raises(OutputExistsError), Staging([target]):
        pass
    assert [p.name for p in tmp_path.iterdir()] == ["a.csv"]
    target.unlink()
    with pytest.raises(OutputExistsError), Staging([target]) as staging:
        fill(staging.temporary[target], b"new")
        target.write_text("came meanwhile")
        staging.commit()
    assert target.read_text() == "came meanwhile"
    assert [p.name for p in tmp_path.iterdir()] == ["a.csv"]
    with Staging([target], overwrite=True) as staging:
        fill(staging.temporary[target], b"new")
        staging.commit()
    assert target.read_bytes() == b"new"


def test_a_folder_that_cannot_be_made_is_named(tmp_path):
    (tmp_path / "file").write_text("in the way")
    with pytest.raises(InputError, match=r"cannot write in .*file: Not a directory"):
        Staging([tmp_path / "file" / "a.csv"]).__enter__()
    with pytest.raises(InputError, match=r"cannot make folder .*file/sub: Not a directory"):
        Staging([tmp_path / "file" / "sub" / "a.csv"]).__enter__()
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


def test_a_folder_made_meanwhile_by_another_process_is_used_and_left(tmp_path, monkeypatch):
    """Two compiles into folders of one new parent: the parent, missing when one looked, was
    made by the other before its own mkdir. It was refused ("File exists")."""
    parent = tmp_path / "runs"
    real_mkdir = Path.mkdir

    def raced(self, *args, **kwargs):
        if self == parent:
            real_mkdir(self)  # the other process wins
        return real_mkdir(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", raced)
    target = parent / "one" / "a.csv"
    with Staging([target]) as staging:
        fill(staging.temporary[target], b"x")
    assert not target.exists()  # not committed: what it made is removed, the parent stays
    assert [p.name for p in tmp_path.iterdir()] == ["runs"]
    assert list(parent.iterdir()) == []
    with Staging([target]) as staging:
        fill(staging.temporary[target], b"x")
        staging.commit()
    assert target.read_bytes() == b"x"
