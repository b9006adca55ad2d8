"""Session folder, calibration and video I/O, and headless processing."""
