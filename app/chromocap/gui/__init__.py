"""The review application: PySide6 widgets and pyqtgraph views, nothing else."""
