#!/usr/bin/env bash
# Build the frozen Chromocap (dist/chromocap/) with PyInstaller and smoke-test it:
# the executable processes a small demo session headless, then opens the
# application offscreen and quits by itself; both must exit 0. Prints the size.
# Needs chromocap installed with PyInstaller: pip install ".[test]" (or ".[bundle]").
set -euo pipefail
cd "$(dirname "$0")/.."
if ! python -c "import PyInstaller" 2>/dev/null; then
    echo "PyInstaller is missing: pip install '.[bundle]'" >&2
    exit 2
fi
python -m PyInstaller installer/chromocap.spec --noconfirm --distpath dist --workpath build/pyinstaller
exe=dist/chromocap/chromocap
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
# The smoke test must not touch the user's own settings, recent files or data.
export HOME="$scratch/home" XDG_CONFIG_HOME="$scratch/config" XDG_DATA_HOME="$scratch/data" XDG_CACHE_HOME="$scratch/cache"
mkdir -p "$HOME"
"$exe" demo "$scratch/demo" --frames 20
"$exe" process "$scratch/demo"
QT_QPA_PLATFORM=offscreen CHROMOCAP_AUTOQUIT_MS=3000 "$exe" gui "$scratch/demo"
echo "frozen build OK: $exe ($(du -sm dist/chromocap | cut -f1) MB)"
