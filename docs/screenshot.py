"""Take the README's screenshots of the real window (run under Xvfb, see docs/README.md).

    xvfb-run -s "-screen 0 1600x1000x24" python docs/screenshot.py SESSION docs/screenshot.png
    xvfb-run -s "-screen 0 1600x1000x24" python docs/screenshot.py SESSION docs/trajectory.png trajectory
    xvfb-run -s "-screen 0 1600x1000x24" python docs/screenshot.py SESSION docs/calibrate.png calibrate
    xvfb-run -s "-screen 0 1600x1000x24" python docs/screenshot.py NEW-FOLDER docs/capture.png capture
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from PySide6.QtCore import QSettings, Qt, QTimer
from PySide6.QtWidgets import QApplication

from chromocap.gui.main_window import MainWindow


def main() -> None:
    session, output = Path(sys.argv[1]), Path(sys.argv[2])
    app = QApplication(sys.argv[:1])
    settings = QSettings(str(output.with_suffix(".ini")), QSettings.Format.IniFormat)
    window = MainWindow(settings)
    window.setGeometry(0, 0, 1600, 1000)
    window.show()
    if sys.argv[3:] == ["capture"]:  # capture mode recording the simulated rig, one camera dying
        window.capture_action.trigger()
        dialog = window.capture_dialog
        dialog.folder.setText(str(session))
        dialog.sources.setPlainText("sim:1\nsim:2?drop=0.05\nsim:3?die=3")
        dialog.record.click()

        def shoot_when_recording() -> None:
            if dialog.record.text() != "Stop":
                QTimer.singleShot(500, shoot_when_recording)
                return
            QTimer.singleShot(4500, lambda: (subprocess.run(["import", "-window", "root", str(output)], check=True),
                                             dialog.record.click(), QTimer.singleShot(2000, app.quit)))

        shoot_when_recording()
        app.exec()
        window.shutdown()
        return
    window.open_session(session)

    def shoot() -> None:
        subprocess.run(["import", "-window", "root", str(output)], check=True)
        output.with_suffix(".ini").unlink(missing_ok=True)
        app.quit()

    def processed(result) -> None:
        window.model.set_frame(47)
        if sys.argv[3:] == ["trajectory"]:
            window.lower_tabs.setCurrentWidget(window.trajectory)
            window.splitter.setSizes([450, 480])
            window.trajectory.joint.setCurrentText("LWRI")
        if sys.argv[3:] == ["calibrate"]:  # a session with calibration footage (demo --calibration-footage)
            panel = window.calibrate_panel
            window.calibrate_panel.parentWidget().raise_()
            window.resizeDocks([window.detection_dock], [430], Qt.Orientation.Horizontal)
            panel.show_lines((window.model.folder / "calibration" / "report.txt").read_text().splitlines()[1:])
            panel.footage.kind.setCurrentText("wand")
            panel.footage.frame.setValue(60)
        QTimer.singleShot(2500, shoot)

    window.processing_done.connect(processed)
    QTimer.singleShot(1500, window.start_processing)
    app.exec()
    window.shutdown()


if __name__ == "__main__":
    main()
