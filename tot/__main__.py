"""``python -m tot``: the same as the ``tot`` command."""
from .cli import process

process()
