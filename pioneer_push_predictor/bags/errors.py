"""Errors of the bag core."""


class BagError(Exception):
    """A bag cannot be written or read: it exists, is damaged, or holds an unknown type.

    The message is one readable line meant for the user; the original exception, if
    any, is chained as ``__cause__``.
    """
