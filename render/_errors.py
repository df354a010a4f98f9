"""The one exception type for bad input, so CLIs can report it in one line."""


class ShapemapError(ValueError):
    """Raised for input a user can fix: a bad file, value or combination.

    CLIs turn it (and ``OSError``) into one line on stderr and exit status 2;
    anything else is a bug and keeps its traceback.
    """
