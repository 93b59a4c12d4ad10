"""The ``plastr`` command line (the stable interface): :func:`main` assembles one
module per command (:data:`.command_line.COMMANDS`)."""

from __future__ import annotations

from .command_line import COMMANDS, main

__all__ = ["main", "COMMANDS"]
