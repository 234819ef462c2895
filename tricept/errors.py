"""The error every bad input raises: the command line prints it as one line, exit status 2."""


class InputError(ValueError):
    """A bad file or argument; the message names the file, the row or key, and the problem."""
