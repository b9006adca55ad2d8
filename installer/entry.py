"""Entry point of the frozen build."""

import multiprocessing

from chromocap.cli import run

if __name__ == "__main__":
    multiprocessing.freeze_support()  # worker processes of a frozen build start through here
    run()
