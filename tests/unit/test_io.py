import os
import stat

import pytest

from hmadem.io import atomic_dir, atomic_file, write_json


def test_atomic_dir_success_and_usual_permissions(tmp_path):
    target = tmp_path / "out"
    with atomic_dir(target) as tmp:
        (tmp / "a.txt").write_text("x")
        assert not target.exists()
    assert (target / "a.txt").read_text() == "x"
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o777 & ~mask
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_atomic_dir_failure_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError):
        with atomic_dir(tmp_path / "out") as tmp:
            (tmp / "half.txt").write_text("x")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_atomic_dir_refuses_existing_unless_overwrite(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "old").write_text("1")
    with pytest.raises(ValueError, match="exists"):
        with atomic_dir(tmp_path / "out"):
            pass
    with pytest.raises(ValueError, match="old, which this command does not write"):
        with atomic_dir(tmp_path / "out", overwrite=True) as tmp:
            (tmp / "new").write_text("2")  # "old" is not this output's
    with atomic_dir(tmp_path / "out", overwrite=True, owned=("old",)) as tmp:
        (tmp / "new").write_text("2")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["new"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_atomic_file_and_json(tmp_path):
    import numpy as np

    write_json(tmp_path / "r.json", {"a": np.float64(1.5), "n": np.int64(3)})
    assert (tmp_path / "r.json").read_text().strip().startswith("{")
    with pytest.raises(KeyError):
        with atomic_file(tmp_path / "f.txt") as fh:
            fh.write("partial")
            raise KeyError("x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE((tmp_path / "r.json").stat().st_mode) == 0o666 & ~mask


def test_atomic_output_takes_the_umask_without_setting_it(tmp_path, monkeypatch):
    """The usual modes come from the kernel applying the umask at creation: hmadem
    never calls os.umask, which would race with threads creating files meanwhile."""
    calls = []
    real = os.umask
    old = real(0o027)
    try:
        monkeypatch.setattr(os, "umask", lambda m: calls.append(m) or real(m))
        with atomic_dir(tmp_path / "d") as tmp:
            (tmp / "x").write_text("1")
        write_json(tmp_path / "d" / "r.json", {"a": 1})
        with atomic_dir(tmp_path / "d", overwrite=True, owned=("x", "r.json")):
            pass
    finally:
        real(old)
    assert calls == []
    assert stat.S_IMODE((tmp_path / "d").stat().st_mode) == 0o750
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


def test_plain_makes_json_values_and_finite_or_none_drops_nan(tmp_path):
    import json
    import math
    from pathlib import Path
    from types import MappingProxyType

    import numpy as np

    from hmadem.io import file_sha256, finite_or_none, plain

    got = plain(MappingProxyType({1: (np.float32(0.5), np.int64(2)), "p": Path("/a/b"),
                                  "z": -0.0, "arr": np.arange(3), "b": np.bool_(True)}))
    assert got == {"1": [0.5, 2], "p": "/a/b", "z": 0.0, "arr": [0, 1, 2], "b": True}
    assert math.copysign(1.0, got["z"]) == 1.0
    assert type(got["1"][1]) is int and type(got["b"]) is bool
    assert finite_or_none({"a": [np.nan, 1.0], "b": np.array([np.inf])}) == {"a": [None, 1.0],
                                                                            "b": [None]}
    f = tmp_path / "f.bin"
    f.write_bytes(b"abc")
    assert file_sha256(f) == ("ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad")
    with pytest.raises(ValueError, match="not a file"):
        file_sha256(tmp_path)
    with pytest.raises(TypeError):
        write_json(tmp_path / "bad.json", {"x": object()})
    assert not (tmp_path / "bad.json").exists()
    assert json.loads(json.dumps(got)) == got
