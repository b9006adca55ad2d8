"""Chromocap: low-cost optical motion capture from three cameras and twelve coloured balls."""

import os

__version__ = "0.1.0"

# FFmpeg's own complaints about a damaged file ("overread 8", ...) would bury the
# one clear line Chromocap prints about it; set before OpenCV is first imported.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
# Chromocap's linear algebra is thousands of tiny systems, which BLAS solves on one thread anyway;
# its idle helper threads only spin, costing a core a fifth of a second at every start.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
