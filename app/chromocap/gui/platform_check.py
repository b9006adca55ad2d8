"""Before Qt opens a window: is there a display, and are the libraries Qt's xcb plugin needs installed?

Without them Qt aborts with a cryptic plugin message; this check names the
Debian packages to install instead. It imports no Qt.
"""

from __future__ import annotations

import ctypes.util
import os
import sys

# Library (as ctypes.util.find_library names it) -> Debian package.
XCB_LIBRARIES: dict[str, str] = {
    "xcb-cursor": "libxcb-cursor0",
    "xcb-icccm": "libxcb-icccm4",
    "xcb-keysyms": "libxcb-keysyms1",
    "xcb-image": "libxcb-image0",
    "xcb-render-util": "libxcb-render-util0",
    "xcb-shape": "libxcb-shape0",
    "xcb-randr": "libxcb-randr0",
    "xcb-xkb": "libxcb-xkb1",
    "xkbcommon-x11": "libxkbcommon-x11-0",
    "xkbcommon": "libxkbcommon0",
    "EGL": "libegl1",
    "GL": "libgl1",
    "fontconfig": "libfontconfig1",
    "dbus-1": "libdbus-1-3",
}

INSTALL_HINT = "sudo apt-get install " + " ".join(XCB_LIBRARIES.values())


def missing_libraries() -> list[str]:
    """Debian packages of the libraries Qt's xcb platform needs that cannot be found."""
    return [package for lib, package in XCB_LIBRARIES.items() if ctypes.util.find_library(lib) is None]


def display_problem(environ: dict[str, str] | None = None) -> str | None:
    """One line saying why a window cannot open here, or None when it can."""
    env = os.environ if environ is None else environ
    platform = env.get("QT_QPA_PLATFORM", "")
    if platform.startswith(("offscreen", "minimal", "vnc", "wayland", "eglfs")) or not sys.platform.startswith("linux"):
        return None
    if not env.get("DISPLAY") and not env.get("WAYLAND_DISPLAY"):
        return ("no display to open the window on (DISPLAY is not set); "
                "use `chromocap process SESSION` to work without one")
    if env.get("WAYLAND_DISPLAY") and not env.get("DISPLAY"):
        return None
    missing = missing_libraries()
    if missing:
        return (f"Qt needs system libraries that are missing ({', '.join(missing)}); "
                f"install them with: sudo apt-get install {' '.join(missing)}")
    return None
