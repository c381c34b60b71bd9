"""The one exception type the library raises for bad input.

Every message names the offending path or value and what is wrong with it, so
that the workflow and the command line can print it as a single line.
"""


class InputError(ValueError):
    """Bad input: a missing or unreadable file, a wrong value, an unknown name."""
