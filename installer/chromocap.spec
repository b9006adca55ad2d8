# PyInstaller spec for Chromocap: one folder with the `chromocap` executable.
#   pyinstaller installer/chromocap.spec --noconfirm
# (installer/build.sh does this and smoke-tests the result.)
import os

root = os.path.abspath(os.path.join(SPECPATH, ".."))  # noqa: F821 (SPECPATH is PyInstaller's)

# Qt pieces the application never loads: it draws with QtWidgets and OpenGL on
# X11 (or offscreen), speaks no network, reads no SVG, and ships in English.
UNUSED_QT_MODULES = [
    "PySide6.QtNetwork", "PySide6.QtSvg", "PySide6.QtSvgWidgets", "PySide6.QtTest", "PySide6.QtQml",
    "PySide6.QtQuick", "PySide6.QtPrintSupport", "PySide6.QtSql", "PySide6.QtXml", "PySide6.QtConcurrent",
]
UNUSED_QT_FILES = (
    "translations", "plugins/wayland", "plugins/egldeviceintegrations", "plugins/tls",
    "plugins/networkinformation", "plugins/generic", "plugins/imageformats", "plugins/platforminputcontexts",
    "plugins/iconengines", "libQt6WaylandClient", "libQt6WaylandEgl", "libQt6EglFS", "libQt6Network",
    "libQt6Svg", "libQt6Test", "libQt6Qml", "libQt6Quick",
)


def wanted(entry) -> bool:
    target = entry[0].replace(os.sep, "/")
    return not ("PySide6/Qt/" in target and any(part in target for part in UNUSED_QT_FILES))


analysis = Analysis(  # noqa: F821
    [os.path.join(root, "installer", "entry.py")],
    pathex=[os.path.join(root, "app")],
    # The bundled data, where chromocap.paths looks for it in a frozen build.
    datas=[(os.path.join(root, "resources", "motions"), "chromocap_resources/motions")],
    hiddenimports=["pyqtgraph.opengl", "OpenGL.platform.egl", "OpenGL.platform.glx"],
    excludes=["tkinter", "matplotlib", "IPython", "pytest", "PyInstaller", *UNUSED_QT_MODULES],
)
analysis.binaries = [b for b in analysis.binaries if wanted(b)]
analysis.datas = [d for d in analysis.datas if wanted(d)]
pyz = PYZ(analysis.pure)  # noqa: F821
exe = EXE(  # noqa: F821
    pyz, analysis.scripts, [], exclude_binaries=True, name="chromocap", console=True,
)
COLLECT(exe, analysis.binaries, analysis.datas, name="chromocap")  # noqa: F821
