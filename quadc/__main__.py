"""``python -m quadc``: the command line, as the ``quadc`` script."""

from quadc.cli import run

if __name__ == "__main__":
    run()
