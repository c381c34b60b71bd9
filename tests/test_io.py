"""All-or-nothing file writing (talkinghead.io)."""

import os
import stat

import numpy as np
import pytest

from talkinghead.errors import InputError
from talkinghead.io import atomic_output, check_writable, write_npz, write_text_atomic


def test_two_writers_of_one_path_never_share_a_temporary_file(tmp_path):
    target = tmp_path / "out.csv"
    with atomic_output(target) as a, atomic_output(target) as b:
        assert a != b and a.parent == b.parent == tmp_path and a.suffix == ".csv"
        a.write_text("first\n")
        b.write_text("second\n")
    assert target.read_text() in ("first\n", "second\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]
    assert stat.S_IMODE(target.stat().st_mode) & 0o044  # readable by others, as a normal file


@pytest.mark.parametrize("error", [KeyboardInterrupt, SystemExit, ValueError])
def test_failure_leaves_nothing_not_even_new_folders(tmp_path, error):
    (tmp_path / "keep.txt").write_text("old")
    with pytest.raises(error), atomic_output(tmp_path / "new" / "deep" / "x.npz") as tmp:
        tmp.write_bytes(b"half")
        raise error()
    with pytest.raises(error), atomic_output(tmp_path / "keep.txt") as tmp:
        tmp.write_text("new")
        raise error()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]
    assert (tmp_path / "keep.txt").read_text() == "old"


def test_check_writable_names_the_problem(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="file is a file, not a folder"):
        check_writable(tmp_path / "file" / "sub" / "out.mp4", "video")
    with pytest.raises(InputError, match="is a folder"):
        check_writable(tmp_path, "video")
    with pytest.raises(InputError, match="cannot write in /proc"):
        check_writable("/proc/no/such/out.mp4")
    check_writable(tmp_path / "a" / "b" / "ok.mp4")
    assert sorted(os.listdir(tmp_path)) == ["file"]  # the check made nothing


def test_npz_is_data_only_and_the_same_bytes_on_a_rerun(tmp_path):
    write_npz(tmp_path / "a.npz", {"x": np.arange(3), "s": np.array("text")})
    first = (tmp_path / "a.npz").read_bytes()
    write_npz(tmp_path / "a.npz", {"x": np.arange(3), "s": np.array("text")})
    assert (tmp_path / "a.npz").read_bytes() == first
    with np.load(tmp_path / "a.npz", allow_pickle=False) as data:
        assert data["x"].tolist() == [0, 1, 2] and str(data["s"]) == "text"
    with pytest.raises(ValueError):
        write_npz(tmp_path / "b.npz", {"o": np.array([object()], dtype=object)})
    assert not (tmp_path / "b.npz").exists()
    write_text_atomic(tmp_path / "t.txt", "hello")
    assert (tmp_path / "t.txt").read_text() == "hello"


def test_plain_value_makes_numpy_and_records_plain():
    import numpy as np

    from talkinghead.io import plain_value

    class Stats:
        def to_dict(self):
            return {"mean": np.arange(2.0)}

    got = plain_value({1: (np.float32(0.5), np.int64(3)), "s": Stats(), "n": None})
    assert got == {"1": [0.5, 3], "s": {"mean": [0.0, 1.0]}, "n": None}
    assert type(got["1"][0]) is float and type(got["1"][1]) is int
    with pytest.raises(InputError, match="meta value .* is not storable"):
        plain_value({"f": open}, "meta value")


def test_replace_folder_is_all_or_nothing(tmp_path):
    from talkinghead.io import replace_folder

    target = tmp_path / "marks"
    replace_folder(target, lambda d: (d / "a.pts").write_text("1"))
    assert sorted(p.name for p in target.iterdir()) == ["a.pts"]

    def failing(d):
        (d / "b.pts").write_text("2")
        raise RuntimeError("half way")

    with pytest.raises(RuntimeError):
        replace_folder(target, failing)
    assert sorted(p.name for p in target.iterdir()) == ["a.pts"]  # the old folder stays
    replace_folder(target, lambda d: (d / "c.pts").write_text("3"))
    assert sorted(p.name for p in target.iterdir()) == ["c.pts"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["marks"]  # nothing left beside it


def _killed_mid_write(target, folder: bool = False) -> None:
    """A process killed by SIGKILL while writing ``target`` (cannot clean up after itself)."""
    import subprocess
    import sys

    kill = "os.kill(os.getpid(), signal.SIGKILL)"
    body = (
        f"replace_folder(t, lambda tmp: {kill})"
        if folder
        else f"with atomic_output(t) as tmp:\n tmp.write_bytes(b'x' * 1000)\n {kill}"
    )
    imports = "import os, signal\nfrom talkinghead.io import atomic_output, replace_folder"
    code = f"{imports}\nt = {str(target)!r}\n{body}\n"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True)
    assert done.returncode == -9, done.stderr


def test_temporaries_of_killed_writes_are_removed_at_the_next_write(tmp_path):
    from talkinghead.io import _owner_tag, remove_stale_temporaries, replace_folder

    out = tmp_path / "codes.npz"
    _killed_mid_write(out)
    _killed_mid_write(tmp_path / "bundle", folder=True)
    left = sorted(p.name for p in tmp_path.iterdir())
    assert len(left) == 2 and all(name.startswith(".") for name in left), left
    # a live writer's temporary (this process) and another host's are not touched
    live = tmp_path / f".codes.npz.{_owner_tag()}.abcd1234.tmp.npz"
    other = tmp_path / ".codes.npz.otherhost-1.abcd1234.tmp.npz"
    live.write_bytes(b"")
    other.write_bytes(b"")
    with atomic_output(out) as tmp:
        tmp.write_bytes(b"done")
    replace_folder(tmp_path / "bundle", lambda tmp: (tmp / "f").write_text("x"))
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["bundle", "codes.npz", live.name, other.name]
    )
    assert remove_stale_temporaries(out) == []
