"""One module per page of docs/; importing this package registers every recipe."""

from . import accuracy, adaptive, blowup, cell, continuation, notes, performance, phases, readme, reliability, threed, twod  # noqa: F401
