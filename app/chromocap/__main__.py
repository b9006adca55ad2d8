from chromocap.cli import main

# Guarded: worker processes started by "spawn" import this module again.
if __name__ == "__main__":
    raise SystemExit(main())
