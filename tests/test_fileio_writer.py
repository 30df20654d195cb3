"""The one writer (ncgrasp.models.fileio, docs/reliability.md): every output file is a regular
file written atomically, and a device, a symbolic link or a directory at the destination is
refused by every writing function, the destination untouched and no temporary file left."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from bad_input_cases import device, snapshot
from ncgrasp.models import fileio


def _writers(tmp: Path):
    fig = None

    def savefig(path):
        nonlocal fig
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig = plt.figure()
        try:
            fileio.savefig_atomic(fig, path, format="png")
        finally:
            plt.close(fig)

    def moved(path):
        src = tmp / "finished.bin"
        src.write_bytes(b"x")
        fileio.move_into_place(src, path)

    def appended(path):
        with fileio.open_append(path) as f:
            f.write(b"row\n")

    return {"write_atomic": lambda p: fileio.write_atomic(p, "x"), "write_json": lambda p: fileio.write_json(p, {}),
            "replace_atomic": lambda p: fileio.replace_atomic(p, lambda tmp_path: Path(tmp_path).write_text("x")),
            "savefig_atomic": savefig, "move_into_place": moved, "open_append": appended}


@pytest.mark.parametrize("target", ["device", "symlink", "directory"])
@pytest.mark.parametrize("writer", ["write_atomic", "write_json", "replace_atomic", "savefig_atomic",
                                    "move_into_place", "open_append"])
def test_the_writer_refuses_to_replace_a_non_regular_file(writer, target, tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    if target == "device":
        path = Path(device(d))
    elif target == "symlink":
        (d / "kept.txt").write_text("kept\n")
        path = d / "link.txt"
        os.symlink(d / "kept.txt", path)
    else:
        path = d / "adir"
        path.mkdir()
    before = snapshot(d)
    with pytest.raises(fileio.NotRegularFileError, match="not a regular file"):
        _writers(tmp_path)[writer](path)
    assert snapshot(d) == before  # the target untouched, no temporary file left
    if target == "symlink":
        assert (d / "kept.txt").read_text() == "kept\n"


def test_the_writer_replaces_a_regular_file_atomically(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old\n")
    inode = path.stat().st_ino
    fileio.write_atomic(path, "new\n")
    assert path.read_text() == "new\n" and path.stat().st_ino != inode  # renamed over, never rewritten
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
