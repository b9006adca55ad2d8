"""Label corrections: saved with the session and honoured whenever it is processed."""

from __future__ import annotations

import csv
import shutil
from dataclasses import replace

import numpy as np
import pytest

from chromocap.cli import main
from chromocap.core.corrections import CORRECTED, LabelCorrection, apply_corrections
from chromocap.core.skeleton import JOINT_INDEX
from chromocap.errors import SessionError
from chromocap.session.session import load_session


def test_actions_on_assignments():
    assignment = np.tile(np.arange(12), (10, 2, 1))
    flags = np.zeros_like(assignment, np.uint8)
    fixes = [
        LabelCorrection("b", 2, 4, "LELB", "swap", "LKNE"),
        LabelCorrection("b", 6, 6, "LWRI", "reassign", "LANK"),
        LabelCorrection("a", 0, 99, "RSHO", "clear"),
        LabelCorrection("missing-camera", 0, 9, "RSHO", "clear"),
    ]
    apply_corrections(assignment, flags, fixes, ["a", "b"])
    e, k = JOINT_INDEX["LELB"], JOINT_INDEX["LKNE"]
    assert assignment[2:5, 1, e].tolist() == [k] * 3 and assignment[2:5, 1, k].tolist() == [e] * 3
    assert assignment[1, 1, e] == e and assignment[5, 1, e] == e
    w, a = JOINT_INDEX["LWRI"], JOINT_INDEX["LANK"]
    assert assignment[6, 1, w] == -1 and assignment[6, 1, a] == w
    assert (assignment[:, 0, JOINT_INDEX["RSHO"]] == -1).all() and (assignment[:, 1, JOINT_INDEX["RSHO"]] >= 0).all()
    assert flags[3, 1, e] & CORRECTED and not flags[1, 1, e]


def test_bad_corrections_are_refused():
    with pytest.raises(ValueError):
        LabelCorrection("a", 3, 2, "LELB", "clear")
    with pytest.raises(ValueError):
        LabelCorrection("a", 0, 2, "LELB", "swap", "LELB")
    with pytest.raises(ValueError):
        LabelCorrection("a", 0, 2, "LELB", "rename", "LKNE")


def test_corrections_round_trip_and_are_honoured_by_the_cli(demo_session, tmp_path, capsys):
    folder = tmp_path / "s"
    shutil.copytree(demo_session.folder, folder)
    session = load_session(folder)
    fix = LabelCorrection("cam1", 10, 19, "LELB", "swap", "LKNE")
    replace(session, corrections=(fix,)).save()
    assert load_session(folder).corrections == (fix,)
    assert main(["process", str(folder)]) == 0
    capsys.readouterr()
    with open(folder / "out" / "detections.csv") as handle:
        rows = [r for r in csv.DictReader(handle) if r["camera"] == "cam1" and r["joint"] in ("LELB", "LKNE")]
    elbow = {int(r["frame"]): float(r["y"]) for r in rows if r["joint"] == "LELB"}
    knee = {int(r["frame"]): float(r["y"]) for r in rows if r["joint"] == "LKNE"}
    # Swapped: in frames 10-19 "LELB" sits low (where the knee is), elsewhere high.
    assert all(elbow[f] > knee[f] for f in range(10, 20) if f in elbow and f in knee)
    assert all(elbow[f] < knee[f] for f in range(0, 10) if f in elbow and f in knee)
    with open(folder / "out" / "quality.csv") as handle:
        notes = [r["notes"] for r in csv.DictReader(handle) if r["frame"] == "12" and r["joint"] == "LELB"]
    assert "corrected in cam1" in notes[0]


def test_malformed_correction_names_the_file(demo_session, tmp_path):
    folder = tmp_path / "s"
    shutil.copytree(demo_session.folder, folder)
    path = folder / "session.toml"
    extra = '\n[[corrections]]\ncamera = "cam1"\nfirst = 5\nlast = 2\njoint = "LELB"\naction = "clear"\n'
    path.write_text(path.read_text() + extra)
    with pytest.raises(SessionError, match="last frame comes before"):
        load_session(folder)
