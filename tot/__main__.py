"""``python -m tot``: the same as the ``tot`` command."""
import sys

from .cli import main

sys.exit(main())
