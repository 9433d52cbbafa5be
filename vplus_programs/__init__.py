"""The controller-side V+ programs of the skill (data files, see README.md)."""

from __future__ import annotations

from importlib import resources


def program_text(name: str = "dlo_skill.v2") -> str:
    """The text of one of the packaged .v2 files."""
    return resources.files(__name__).joinpath(name).read_text(encoding="ascii")
