"""Data shipped with Chromocap (installed as the `chromocap.resources` package)."""
