"""The one user-facing error type. The CLI prints it as one red line and exits with 2."""


class BrachiaError(Exception):
    """A problem the user can fix: bad input file, unknown name, missing device...

    The message must name the thing that is wrong (file, bar, field, plugin) and why.
    """
