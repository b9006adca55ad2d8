"""The review application, driven as an operator would, offscreen: keys, clicks and typing."""

from __future__ import annotations

import time
import tomllib

import numpy as np
from PySide6.QtCore import QPoint, QPointF, Qt, QTimer

from chromocap.gui.colours import SEGMENTATION_LUT
from chromocap.gui.video_pane import place_labels

CTRL = Qt.KeyboardModifier.ControlModifier
LEFT_BUTTON = Qt.MouseButton.LeftButton


def wait_for_frame(qtbot, window, frame, timeout=10000):
    """Wait until the window shows session frame `frame`; returns that preview."""
    shown = []

    def check(preview):
        if preview.frame == frame:
            shown.append(preview)

    window.frame_shown.connect(check)
    try:
        qtbot.waitUntil(lambda: bool(shown), timeout=timeout)
    finally:
        window.frame_shown.disconnect(check)
    return shown[-1]


def current_preview(qtbot, window, timeout=10000):
    """The preview of what the window shows now (its frame and offsets), once it is drawn: the answer to
    the latest request (an earlier one for the same frame may lack a take loaded since)."""
    def current():
        p = window._preview
        model = window.model
        return p is not None and p.request_id == window._request_id and p.frame == model.frame and \
            [v.video_frame for v in p.cameras] == [model.frame + o for o in model.offsets]

    qtbot.waitUntil(current, timeout=timeout)
    return window._preview


def type_into(qtbot, spin, text):
    """Select a spin box's text and type `text` and Enter, as a person does."""
    spin.setFocus()
    qtbot.keyClick(spin, Qt.Key.Key_A, CTRL)
    qtbot.keyClicks(spin, text)
    qtbot.keyClick(spin, Qt.Key.Key_Return)


def click_box(qtbot, box):
    """Click a check box on its indicator, where a person clicks (a wide box ignores clicks off its label)."""
    qtbot.mouseClick(box, LEFT_BUTTON, pos=QPoint(8, box.height() // 2))


def process(qtbot, window, timeout=120000):
    """Press Ctrl+P and wait until processing is done; returns the result (None if it failed)."""
    with qtbot.waitSignal(window.processing_done, timeout=timeout) as blocker:
        qtbot.keyClick(window, Qt.Key.Key_P, CTRL)
    return blocker.args[0]


def test_opens_where_every_camera_has_an_image(opened, qtbot):
    window = opened
    assert len(window.panes) == 3
    # Offsets 0, 7, -3: the third camera's video starts at session frame 3.
    assert window.model.frame == 3
    preview = current_preview(qtbot, window)
    assert all(view.image is not None for view in preview.cameras)
    for pane, view in zip(window.panes, preview.cameras, strict=True):
        x, _ = pane.blobs.points()
        assert len(x) == len(view.blobs) > 0
        assert len(pane.labels.texts()) == int((view.labels >= 0).sum()) > 0
        assert pane.image.rgb().shape == (480, 640, 3)
        assert not pane.no_image.isVisible()
    assert np.isfinite(preview.joints).all(axis=1).sum() >= 8
    front = window.skeleton.projections[0]
    assert len(front.bones.points()[0]) > 0
    qtbot.keyClick(window, Qt.Key.Key_Home)
    preview = wait_for_frame(qtbot, window, 0)
    assert preview.cameras[2].image is None and window.panes[2].no_image.isVisible()


def test_panes_draw_the_frame_in_its_own_colours(opened, qtbot):
    """On screen, each labelled ball's centre shows the colour of the video there (not, say, red and blue
    exchanged), at the place the view maps that pixel to; the overlays, which cover the centres, turned off."""
    window = opened
    preview = current_preview(qtbot, window)
    for box in (window.detection_panel.show_blobs, window.detection_panel.skeleton):
        click_box(qtbot, box)
        assert not box.isChecked()
    for pane, view in zip(window.panes, preview.cameras, strict=True):
        picture = pane.graphics.grab().toImage()
        named = view.labels[view.labels >= 0]
        assert len(named) >= 6
        for x, y in np.round(view.blobs.centres[named]).astype(int):
            at = pane.graphics.mapFromScene(pane.view.mapViewToScene(QPointF(x, y)))
            shown = picture.pixelColor(at)
            # The pane is smaller than the video: the pixel shown is one of those around the centre.
            around = view.image[y - 2:y + 3, x - 2:x + 3, ::-1].reshape(-1, 3).astype(int)
            misses = np.abs(around - [shown.red(), shown.green(), shown.blue()]).max(axis=1)
            assert misses.min() <= 12


def test_joint_labels_do_not_cover_each_other(opened, qtbot):
    window = opened
    current_preview(qtbot, window)
    for pane in window.panes:
        boxes = pane.labels.screen_boxes(pane.labels.deviceTransform(pane.graphics.viewportTransform()))
        assert len(boxes) >= 6
        overlaps = [(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1:] if a.intersects(b)]
        assert not overlaps


def test_label_placement_tries_each_side_of_the_ball():
    centres = np.array([[100.0, 100.0], [102.0, 103.0], [104.0, 101.0], [101.0, 102.0], [103.0, 100.5],
                        [300.0, 100.0]])
    placed = place_labels(centres, np.full(6, 5.0), 38, 13)
    assert placed[0].tolist() == [107, 95] and placed[5].tolist() == [307, 95]  # right and above: the usual place
    sides = {(bool(p[0] > c[0]), bool(p[1] > c[1])) for p, c in zip(placed[:5], centres[:5], strict=True)}
    assert len(sides) == 4  # the crowd's labels went right, left, above and below
    boxes = [(x, y - 13, x + 38, y) for x, y in placed]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]


def test_scrub_with_slider_keys_and_buttons(opened, qtbot):
    window = opened
    timeline = window.timeline
    window.timeline.slider.setFocus()
    qtbot.keyClick(timeline.slider, Qt.Key.Key_PageUp)  # a slider's own page step
    target = timeline.slider.value()
    assert window.model.frame == target
    qtbot.mouseClick(timeline.first, LEFT_BUTTON)
    assert window.model.frame == 0
    qtbot.mouseClick(timeline.forward, LEFT_BUTTON)
    qtbot.mouseClick(timeline.forward, LEFT_BUTTON)
    assert window.model.frame == 2
    qtbot.mouseClick(timeline.back, LEFT_BUTTON)
    assert window.model.frame == 1
    qtbot.mouseClick(timeline.last, LEFT_BUTTON)
    assert window.model.frame == window.model.frame_count - 1
    type_into(qtbot, timeline.spin, "30")
    preview = wait_for_frame(qtbot, window, 30)
    assert [v.video_frame for v in preview.cameras] == [30, 37, 27]
    assert "video frame 37" in window.panes[1].header.text()
    window.setFocus()
    qtbot.keyClick(window, Qt.Key.Key_Right)
    assert window.model.frame == 31
    qtbot.keyClick(window, Qt.Key.Key_Left)
    assert window.model.frame == 30
    qtbot.keyClick(window, Qt.Key.Key_End)
    assert window.model.frame == window.model.frame_count - 1
    qtbot.keyClick(window, Qt.Key.Key_Home)
    assert window.model.frame == 0


def test_left_and_right_step_the_pane_slider_that_has_the_focus(opened, qtbot):
    window = opened
    scrub = window.panes[1].scrub
    scrub.setFocus()
    qtbot.keyClick(scrub, Qt.Key.Key_Right)
    qtbot.keyClick(scrub, Qt.Key.Key_Right)
    assert window.model.offsets == (0, 9, -3) and window.model.frame == 3
    qtbot.keyClick(scrub, Qt.Key.Key_Left)
    assert window.model.offsets == (0, 8, -3)


def test_play_and_pause_by_key_and_button(opened, qtbot):
    window = opened
    start = window.model.frame
    qtbot.keyClick(window, Qt.Key.Key_Space)
    assert window.timeline.playing and window.timeline.play.text() == "Pause"
    qtbot.waitUntil(lambda: window.model.frame >= start + 3, timeout=5000)
    qtbot.keyClick(window, Qt.Key.Key_Space)
    assert not window.timeline.playing
    qtbot.mouseClick(window.timeline.play, LEFT_BUTTON)
    assert window.timeline.playing
    window.timeline.speed.setCurrentIndex(window.timeline.speed.findData(4.0))
    assert window.timeline.timer.interval() == round(1000 / 120)
    qtbot.mouseClick(window.timeline.play, LEFT_BUTTON)
    assert not window.timeline.playing and window.timeline.play.text() == "Play"


def test_playback_keeps_to_the_wall_clock(opened, qtbot, monkeypatch):
    """A tick that comes late (a busy machine) shows the frame that is due, not the next one."""
    import chromocap.gui.timeline as timeline_module

    window = opened
    now = [1000.0]
    monkeypatch.setattr(timeline_module.time, "monotonic", lambda: now[0])
    window.model.set_frame(10)
    qtbot.keyClick(window, Qt.Key.Key_Space)
    window.timeline.timer.stop()  # the test drives the ticks
    now[0] += 1.0  # a second later, at 30 fps and 1x
    window.timeline.timer.timeout.emit()
    assert window.model.frame == 40
    now[0] += 0.001  # an early tick still moves on by one
    window.timeline.timer.timeout.emit()
    assert window.model.frame == 41
    window.model.set_frame(5)  # dragged back by hand while playing: play on from there
    now[0] += 0.5
    window.timeline.timer.timeout.emit()
    assert window.model.frame == 6
    now[0] += 0.5
    window.timeline.timer.timeout.emit()
    assert window.model.frame == 5 + 15


def test_typing_an_offset_updates_the_pane_at_once(opened, qtbot):
    window = opened
    type_into(qtbot, window.panes[2].offset, "5")
    preview = current_preview(qtbot, window)
    assert window.model.offsets == (0, 7, 5)
    assert preview.cameras[2].video_frame == 8
    assert "video frame 8" in window.panes[2].header.text()
    assert window.windowTitle().endswith("*")


def test_sync_here_saves_the_offsets_with_a_backup(opened, qtbot, session_copy):
    window = opened
    type_into(qtbot, window.timeline.spin, "10")
    window.panes[1].scrub.setValue(20)  # dragged to where this camera shows the clap
    assert window.model.offsets[1] == 10
    qtbot.mouseClick(window.sync_button, LEFT_BUTTON)
    saved = tomllib.loads((session_copy / "session.toml").read_text())
    assert [c["offset"] for c in saved["cameras"]] == [0, 10, -3]
    backup = tomllib.loads((session_copy / "session.toml.bak").read_text())
    assert [c["offset"] for c in backup["cameras"]] == [0, 7, -3]
    assert "synced" in window.status_label.text()
    assert not window.model.dirty


def test_detection_settings_preview_live_and_are_saved_with_ctrl_s(opened, qtbot, session_copy):
    window = opened
    with qtbot.waitSignal(window.frame_shown, timeout=10000,
                          check_params_cb=lambda p: all(len(v.blobs) == 0 for v in p.cameras)):
        type_into(qtbot, window.detection_panel.min_value, "255")
    assert window.model.dirty
    qtbot.keyClick(window, Qt.Key.Key_S, CTRL)
    saved = tomllib.loads((session_copy / "session.toml").read_text())
    assert saved["detection"]["min_value"] == 255
    assert not window.model.dirty


def test_segmentation_view_and_overlay_toggles(opened, qtbot):
    window = opened
    panel = window.detection_panel
    with qtbot.waitSignal(window.frame_shown, timeout=10000):
        click_box(qtbot, panel.segmentation)
    assert panel.segmentation.isChecked()
    shown = window.panes[0].image.rgb().reshape(-1, 3)
    colours = {tuple(c) for c in np.unique(shown, axis=0)}
    assert colours <= {tuple(c) for c in SEGMENTATION_LUT}
    assert len(colours) >= 4
    click_box(qtbot, panel.show_blobs)
    assert not window.panes[0].labels.texts()
    assert len(window.panes[0].blobs.points()[0]) == 0
    click_box(qtbot, panel.skeleton)
    bones_x, _ = window.panes[0].bones.points()
    assert bones_x is None or len(bones_x) == 0


def test_process_with_progress_keeps_the_gui_responsive(opened, qtbot, session_copy, capsys):
    from chromocap.cli import main

    window = opened
    gaps = []
    last = [time.perf_counter()]

    def beat():
        now = time.perf_counter()
        gaps.append(now - last[0])
        last[0] = now

    timer = QTimer()
    timer.timeout.connect(beat)
    timer.start(10)
    progress_seen = []
    window.process_worker.progressed.connect(lambda d, t: progress_seen.append((d, t)))
    with qtbot.waitSignal(window.processing_done, timeout=120000) as blocker:
        qtbot.keyClick(window, Qt.Key.Key_P, CTRL)
        assert window.progress.isVisible() and not window.process_action.isEnabled()
    timer.stop()
    result = blocker.args[0]
    assert result is not None
    assert progress_seen and progress_seen[-1][0] == progress_seen[-1][1]
    # The figure (tens of ms) is measured by bench/bench_scrub.py; here, a bound a loaded
    # two-core machine keeps: the window never freezes for seconds.
    assert max(gaps[1:]) <= 0.75, f"event loop stalled for {max(gaps) * 1000:.0f} ms"
    assert (session_copy / "out" / "capture.csm").exists()
    assert not window.progress.isVisible()
    # The window and the command line report the same counts.
    assert main(["process", str(session_copy), "--out", str(session_copy / "cli-out")]) == 0
    printed = capsys.readouterr().out
    assert result.summary() in window.status_label.text() and result.summary() in printed


def test_processing_saves_edits_first_and_keeps_a_backup(opened, qtbot, session_copy):
    window = opened
    type_into(qtbot, window.panes[1].offset, "8")
    process(qtbot, window)
    assert [c["offset"] for c in tomllib.loads((session_copy / "session.toml").read_text())["cameras"]] == [0, 8, -3]
    backup = tomllib.loads((session_copy / "session.toml.bak").read_text())
    assert [c["offset"] for c in backup["cameras"]] == [0, 7, -3]


def test_cancel_processing_from_the_toolbar(opened, qtbot, session_copy):
    window = opened
    cancel = window.toolbar.widgetForAction(window.cancel_action)
    with qtbot.waitSignal(window.processing_done, timeout=60000) as blocker:
        qtbot.mouseClick(window.toolbar.widgetForAction(window.process_action), LEFT_BUTTON)
        assert cancel.isEnabled()
        qtbot.mouseClick(cancel, LEFT_BUTTON)
    assert blocker.args[0] is None
    assert "cancelled" in window.status_label.text()
    assert not (session_copy / "out").exists()
    assert window.process_action.isEnabled()


def test_reopening_a_processed_session_shows_its_take(window, session_copy, qtbot):
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        assert window.open_session(session_copy)
    result = process(qtbot, window)
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        assert window.open_session(session_copy)
    loaded = window.model.result
    assert loaded is not None and loaded is not result
    assert "processed earlier" in window.status_label.text()
    assert np.allclose(loaded.track.joints, result.track.joints, atol=1e-3, equal_nan=True)
    x, y = window.trajectory.curves[0].getData()
    assert len(x) == window.model.frame_count and np.isfinite(y).sum() > 0.9 * len(y)
    preview = current_preview(qtbot, window)
    # The preview's labels are the processed ones: blob at the point processing named.
    shown = processed = 0
    for c, view in enumerate(preview.cameras):
        named = view.labels >= 0
        points = loaded.cameras[c].points[preview.frame]
        assert np.isfinite(points[named, 0]).all()
        assert np.allclose(view.blobs.centres[view.labels[named]], points[named], atol=1e-2)
        shown, processed = shown + named.sum(), processed + np.isfinite(points[:, 0]).sum()
    assert shown >= 0.9 * processed >= 18


def click_plot(qtbot, panel, plot, frame):
    """Click the trajectory plot at session frame `frame` (middle height)."""
    box = plot.getViewBox()
    (_, (low, high)) = box.viewRange()
    scene = box.mapViewToScene(QPointF(frame, (low + high) / 2))
    at = panel.graphics.mapFromScene(scene)
    qtbot.mouseClick(panel.graphics.viewport(), LEFT_BUTTON, pos=QPoint(at.x(), at.y()))


def test_trajectory_view_seeks_on_click_and_a_correction_is_honoured(opened, qtbot, session_copy):
    window = opened
    panel = window.trajectory
    process(qtbot, window)
    window.lower_tabs.setCurrentWidget(panel)
    panel.joint.setCurrentText("LELB")
    x, y = panel.curves[2].getData()
    assert len(x) == window.model.frame_count and np.isfinite(y).sum() > 0.9 * len(y)
    assert panel.plots[0].getViewBox().height() >= 80
    qtbot.waitUntil(lambda: panel.plots[0].getViewBox().width() > 50)
    panel.plots[0].setXRange(0, 89, padding=0)
    click_plot(qtbot, panel, panel.plots[0], 40)
    assert abs(window.model.frame - 40) <= 1
    # The operator swaps LELB and LKNE in cam1 for frames 5-9 ...
    panel.camera.setCurrentText("cam1")
    panel.action.setCurrentIndex(panel.action.findData("swap"))
    panel.other.setCurrentText("LKNE")
    type_into(qtbot, panel.first, "5")
    type_into(qtbot, panel.last, "9")
    qtbot.mouseClick(panel.apply, LEFT_BUTTON)
    assert [c.describe() for c in window.model.corrections] == ["cam1, frames 5-9: swap LELB and LKNE"]
    assert window.model.dirty
    # ... and processing again honours it (and saves it with the session).
    result = process(qtbot, window)
    saved = tomllib.loads((session_copy / "session.toml").read_text())
    assert saved["corrections"][0]["joint"] == "LELB" and saved["corrections"][0]["with"] == "LKNE"
    cam1 = result.cameras[0]
    assert np.nanmean(cam1.points[5:10, 1, 1]) > np.nanmean(cam1.points[5:10, 7, 1])  # "elbow" now below "knee"
    panel.listing.setCurrentRow(0)
    qtbot.mouseClick(panel.remove, LEFT_BUTTON)
    assert window.model.corrections == ()


def test_demo_rendered_in_the_background_opens_on_the_gui_thread(window, qtbot, tmp_path):
    folder = tmp_path / "demo"
    with qtbot.waitSignal(window.frame_shown, timeout=120000):
        thread = window.start_demo(folder, 6)
        assert window.progress.isVisible()
    assert window.model.session is not None and window.model.folder == folder
    assert not window.progress.isVisible()
    assert not (tmp_path / "demo.partial").exists()
    thread.stop()


def test_the_skeleton_views_show_the_rig(opened):
    window = opened
    top = window.skeleton.projections[2]
    x, y = top.cameras.points()
    assert len(x) == 3 * 16
    spoke_starts = [16 * c + k for c in range(3) for k in (0, 2, 4, 6)]  # each frustum starts with 4 spokes
    centres = {(round(float(x[i])), round(float(y[i]))) for i in spoke_starts}
    expected = {(round(float(c.position[0])), round(float(c.position[1]))) for c in window.model.cameras}
    assert centres == expected
    (left, right), _ = top.plot.viewRange()
    assert right > max(abs(c.position[0]) for c in window.model.cameras)
