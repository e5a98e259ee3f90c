"""``python -m vecu.tools.cli``: the ``vecu`` command."""

import sys

from vecu.tools.cli.entry import main

if __name__ == "__main__":
    sys.exit(main())
