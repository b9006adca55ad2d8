#!/usr/bin/env bash
# Build the frozen Chromocap (dist/chromocap/) with PyInstaller and smoke-test it:
# the executable processes a small demo session headless, then opens the
# application offscreen and quits by itself; both must exit 0.
set -euo pipefail
cd "$(dirname "$0")/.."
python -m pip install --quiet pyinstaller  # chromocap itself must be installed already
python -m PyInstaller installer/chromocap.spec --noconfirm --distpath dist --workpath build/pyinstaller
exe=dist/chromocap/chromocap
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
"$exe" demo "$scratch/demo" --frames 20
"$exe" process "$scratch/demo"
QT_QPA_PLATFORM=offscreen CHROMOCAP_AUTOQUIT_MS=3000 "$exe" gui "$scratch/demo"
echo "frozen build OK: $exe"
