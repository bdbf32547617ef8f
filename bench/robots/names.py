"""The character set of robot names.

Robot names (a robot file's or a scenario's ``[robot] name``, the name the CASPR importer
derives from a model's file names) become folder and file names, MJCF attributes, XML
comments and TOML strings: :func:`name_problem` holds them to :data:`NAME_RULE`, when a
scenario or robot file is loaded and again before the MJCF generator writes a name.
"""

from __future__ import annotations

import re

#: Longest robot name [characters].
NAME_MAX = 64
#: The character set of robot names, as messages state it.
NAME_RULE = (
    f"a robot name is 1 to {NAME_MAX} ASCII letters, digits, '_', '.' and single '-', "
    "starting with a letter, a digit or '_' and ending with a letter, a digit or '_'"
)
_NAME = re.compile(r"[A-Za-z0-9_](?:[A-Za-z0-9_.]|-(?!-))*")
_NAME_END = re.compile(r"[A-Za-z0-9_]")


def name_problem(name: str) -> str | None:
    """Why ``name`` is not a robot name (see :data:`NAME_RULE`), or None when it is one.

    The rule keeps a name inside its folder (no ``/``, no leading ``.``), out of the way of
    XML comments (no ``--``, no trailing ``-``) and on one line (no control character), and
    needs no escaping in XML, TOML, HTML or a shell.
    """
    if not name:
        return f"empty; {NAME_RULE}"
    if len(name) > NAME_MAX:
        return f"{len(name)} characters; {NAME_RULE}"
    if _NAME.fullmatch(name) is None or _NAME_END.fullmatch(name[-1]) is None:
        return f"{name!r} is not a robot name; {NAME_RULE}"
    return None
