"""URDF text that works from any directory: the copy of a robot a result directory keeps.

A URDF names its meshes relative to its own file, by ``package://`` names or by
absolute paths.  :func:`portable_urdf` rewrites every ``<mesh filename>`` so the
text can be stored anywhere (a result directory) and still find its meshes:
``package://example-robot-data/...`` for a mesh of example-robot-data (resolved
wherever that package is installed), an absolute path for any other mesh
(:func:`~maxload.model.arm_source.portable_mesh_name`).  Nothing else in the text
changes; the dynamics never depend on meshes.
"""

from __future__ import annotations

import html
import logging
import re
from pathlib import Path
from xml.sax.saxutils import quoteattr

from maxload.model.arm_source import portable_mesh_name

log = logging.getLogger(__name__)

#: A ``<mesh ... filename="...">`` attribute: (head, quote, name).
_MESH_FILENAME = re.compile(r"(<mesh\b[^>]*?\bfilename\s*=\s*)([\"'])(.*?)\2", re.DOTALL)


def portable_urdf(xml: str, directory: str | Path | None) -> str:
    """``xml`` with every mesh file name rewritten to work from any directory.

    Parameters
    ----------
    xml
        URDF text.
    directory
        The directory of the URDF file the text came from (relative mesh names
        are taken from it); None when the text has no file.

    Returns
    -------
    str
        The same text with each ``<mesh filename>`` a ``package://`` name of
        example-robot-data or an absolute path; a name whose file cannot be
        found is kept as it was (and logged).
    """
    here = None if directory is None else Path(directory)
    cache: dict[str, str | None] = {}
    missing: set[str] = set()

    def rewrite(match: re.Match[str]) -> str:
        name = html.unescape(match.group(3))
        if name not in cache:
            cache[name] = portable_mesh_name(name, here)
        new = cache[name]
        if new is None:
            missing.add(name)
            new = name
        return match.group(1) + quoteattr(new)

    out = _MESH_FILENAME.sub(rewrite, xml)
    if missing:
        log.warning(
            "%d mesh file(s) not found, kept as written: %s",
            len(missing),
            ", ".join(sorted(missing)[:5]) + (" ..." if len(missing) > 5 else ""),
        )
    return out


__all__ = ["portable_urdf"]
