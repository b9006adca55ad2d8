"""`chromocap sync`: offsets of independently started recordings, from the footage."""

from __future__ import annotations

import re
import tomllib

import numpy as np
import pytest

from chromocap.cli import main
from chromocap.session.demo import DemoSpec, write_demo_session


@pytest.fixture(scope="module")
def far_apart(tmp_path_factory):
    """A demo whose recordings started up to two seconds apart, with the offsets forgotten."""
    folder = tmp_path_factory.mktemp("sync") / "session"
    write_demo_session(folder, DemoSpec(frames=100, offsets=(0, 61, -47), seed=21))
    text = (folder / "session.toml").read_text()
    (folder / "session.toml").write_text(re.sub(r"offset = -?\d+", "offset = 0", text))
    return folder


def test_sync_finds_the_offsets(far_apart, tmp_path, capsys, report):
    import shutil

    copy = tmp_path / "s"
    shutil.copytree(far_apart, copy)
    code = main(["sync", str(copy)])
    out, err = capsys.readouterr()
    assert code == 0, err
    saved = tomllib.loads((copy / "session.toml").read_text())
    assert [c["offset"] for c in saved["cameras"]] == [0, 61, -47]
    assert (copy / "session.toml.bak").exists()
    assert out.count("confidence") == 2 and "(low)" not in out
    report(out.strip())


def test_an_unsure_answer_changes_nothing_unless_forced(far_apart, tmp_path, capsys):
    import shutil

    from chromocap.core.camera import ring_layout
    from chromocap.session.calibration import save_calibration

    copy = tmp_path / "s"
    shutil.copytree(far_apart, copy)
    save_calibration(copy / "calibration.toml",  # another rig: no offset makes the views agree
                     ring_layout(560.0, height_mm=2200.0, aim_height_mm=500.0, first_angle_deg=50.0,
                                 distortion=np.array([-0.12, 0.02, 0.001, -0.001, 0.0])))
    before = (copy / "session.toml").read_text()
    code = main(["sync", str(copy)])
    out, err = capsys.readouterr()
    assert code == 1 and "(low)" in out and "warning: sync: not sure of" in err
    assert (copy / "session.toml").read_text() == before
    assert main(["sync", str(copy), "--force"]) == 0
    capsys.readouterr()
    assert (copy / "session.toml.bak").read_text() == before
