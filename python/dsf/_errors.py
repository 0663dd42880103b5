"""dsf's exceptions: one class per kind of failure of the C++ library.

Every error dsf raises carries the message that the command line prints
after ``error:`` for the same mistake (the CLI's exit code 2 for the first
four, 1 for Internal). Each class is also the built-in exception a Python
caller would expect, so ``except ValueError`` catches a bad config value.
"""


class Error(Exception):
    """Base class of every error dsf raises."""


class InvalidArgument(Error, ValueError):
    """Bad input: a config value, a name, a weight vector, an observation."""


class NotFound(Error, FileNotFoundError):
    """A missing file or run directory, or an unknown name."""


class FailedPrecondition(Error, RuntimeError):
    """The request cannot be served now, e.g. a step after the episode ended."""


class IoError(Error, OSError):
    """A read or write failed."""


class Internal(Error, RuntimeError):
    """A solver or library failed unexpectedly (a bug: please report it)."""
