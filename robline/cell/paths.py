"""Where a file a user wrote may point: references stay inside the project.

A cell names its URDF, meshes and virtual cell; a task names its cell or database. Each
reference resolves relative to the folder of the file that makes it and must lie inside
the **project** of that file: the nearest folder at or above it that holds a `cells/`
folder (the layout of robline's own repository and of a project made like it: `cells/`,
`tasks/`, the databases beside them), else the file's own folder. Symbolic links are
followed before the check, so a link out of the project is refused too. More folders may
be allowed with the environment variable `ROBLINE_ALLOW_PATHS` (folders separated by the
system's path separator, `:` on Linux); a reference elsewhere is refused, naming the
project and the setting, and the file it names is not opened.
"""

from __future__ import annotations

import os
from pathlib import Path

#: the setting that allows more folders (os.pathsep-separated)
ALLOW_ENV = "ROBLINE_ALLOW_PATHS"
#: the folder whose presence marks a project's root
PROJECT_MARKER = "cells"


def project_root(folder: Path) -> Path:
    """The project of a file in `folder` (module docstring), resolved."""
    start = folder.resolve()
    for d in (start, *start.parents):
        if (d / PROJECT_MARKER).is_dir():
            return d
    return start


def allowed_roots(folder: Path) -> list[Path]:
    """The project of a file in `folder` and the folders `ROBLINE_ALLOW_PATHS` adds."""
    extra = [Path(p).resolve() for p in os.environ.get(ALLOW_ENV, "").split(os.pathsep) if p]
    return [project_root(folder), *extra]


def confined(text: str, folder: Path, what: str) -> tuple[Path | None, str | None]:
    """The reference `text` made in a file of `folder`, resolved, or why it is refused:
    (path, None) or (None, the message's text)."""
    try:
        path = Path(text)
        full = (path if path.is_absolute() else folder / path).resolve()
    except (OSError, ValueError) as exc:  # a name too long, a NUL byte
        return None, f"{what} is not a usable path ({type(exc).__name__})"
    roots = allowed_roots(folder)
    if not any(full.is_relative_to(r) for r in roots):
        return None, (
            f"{what} lies outside the project ({roots[0]}): a reference stays inside the folder "
            f"that holds `{PROJECT_MARKER}/` (or the file's own); allow another folder with "
            f"{ALLOW_ENV}=DIR"
        )
    return full, None


def is_file(path: Path) -> bool:
    """`path.is_file()`, False where the system refuses to look (a name too long)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


__all__ = ["ALLOW_ENV", "allowed_roots", "confined", "is_file", "project_root"]
