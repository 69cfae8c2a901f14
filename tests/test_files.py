import os
import stat

import pytest

from shapegrasp._files import atomic_path


@pytest.fixture
def umask():
    """Set the process umask for one test, then restore it."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda mask: os.umask(mask)
    os.umask(old)


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_output_files_respect_the_umask(tmp_path, umask, mask, mode):
    umask(mask)
    out = tmp_path / "result.json"
    with atomic_path(out) as tmp:
        tmp.write_text("{}")
    assert out.read_text() == "{}"
    assert stat.S_IMODE(out.stat().st_mode) == mode


def test_replaces_whole_or_leaves_nothing(tmp_path):
    out = tmp_path / "fig.png"
    out.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(out) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash while writing")
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]
    with atomic_path(out) as tmp:
        assert tmp.parent == out.parent and tmp.suffix == ".png"
        tmp.write_text("new")
    assert out.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]


def test_relative_path_in_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with atomic_path("plain.csv") as tmp:
        tmp.write_text("a,b\n")
    assert (tmp_path / "plain.csv").read_text() == "a,b\n"
