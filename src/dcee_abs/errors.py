"""The one exception type for bad input from a user."""


class InputError(ValueError):
    """A user-supplied value is malformed or makes no physical sense.

    The message is one line and names the bad value; the command line prints it
    and exits with status 2.
    """
