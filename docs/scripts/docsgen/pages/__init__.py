"""One module per page of docs/; importing this package registers every recipe."""

from . import accuracy, adaptive, blowup, cell, continuation, notes, phases, readme, threed, twod  # noqa: F401
