"""The one exception type that the CLI turns into 'error: ...' and exit status 2."""


class UsageError(Exception):
    """Bad user input (file, argument, config): reported as one line, exit status 2."""
