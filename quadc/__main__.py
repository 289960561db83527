"""``python -m quadc``: the command line, as the ``quadc`` script."""

from quadc.cli import main

if __name__ == "__main__":
    main(prog_name="quadc")
