"""Pure numpy/OpenCV core: no Qt, no files beyond the formats module."""
