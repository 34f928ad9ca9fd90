"""Typed errors of the GCS and its command line."""


class UsageError(Exception):
    """A bad argument or input file: the CLI prints the message on one line and exits 2."""
