"""Chromocap: low-cost optical motion capture from three cameras and twelve coloured balls."""

__version__ = "0.1.0"
