"""The only bridge between Qt and the core: work run off the GUI thread."""
