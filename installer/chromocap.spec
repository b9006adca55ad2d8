# PyInstaller spec for Chromocap: one folder with the `chromocap` executable.
#   pyinstaller installer/chromocap.spec --noconfirm
# (installer/build.sh does this and smoke-tests the result.)
import os

root = os.path.abspath(os.path.join(SPECPATH, ".."))  # noqa: F821 (SPECPATH is PyInstaller's)

analysis = Analysis(  # noqa: F821
    [os.path.join(root, "installer", "entry.py")],
    pathex=[os.path.join(root, "app")],
    # The bundled data, where chromocap.paths looks for it in a frozen build.
    datas=[(os.path.join(root, "resources", "motions"), "chromocap_resources/motions")],
    hiddenimports=["pyqtgraph.opengl", "OpenGL.platform.egl", "OpenGL.platform.glx"],
    excludes=["tkinter", "matplotlib", "IPython", "pytest"],
)
pyz = PYZ(analysis.pure)  # noqa: F821
exe = EXE(  # noqa: F821
    pyz, analysis.scripts, [], exclude_binaries=True, name="chromocap", console=True,
)
COLLECT(exe, analysis.binaries, analysis.datas, name="chromocap")  # noqa: F821
