"""The project's root exception type."""


class CdrpmError(ValueError):
    """Bad input to the reference model or the bench.

    Subclasses ``ValueError`` so that callers that catch the standard type still work. The
    message names the offending field (and file, where there is one).
    """
