"""Subcommands of ``pioneer-push``: one module each, with ``add_arguments`` and ``run``."""
