"""Mutations of the shipped cell and task files, and how one mutated file is loaded: shared
by the fuzz test (`test_loaders_fuzz.py`, hypothesis drawing the generator's seed) and the
campaign (`benchmarks/fuzz.py`)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from robline.cell.loader import load_cell_file
from robline.cell.paths import ALLOW_ENV
from robline.errors import RoblineError
from robline.sim.truth import file_config
from robline.task import parse_task_text

ROOT = Path(__file__).resolve().parents[2]
#: the shipped files mutated (relative to the repository)
FILES = [
    "cells/scara_assembly.yaml",
    "cells/ur5_assembly.yaml",
    "cells/panda_assembly.yaml",
    "tasks/assembly.yaml",
    "tasks/ur5_assembly.yaml",
    "tasks/panda_assembly.yaml",
]
#: every line of a refusal: `file:line:col: message`
LOCATED = re.compile(r"^[^\n]+:\d+:\d+: \S")
#: values a user (or an attacker) might write
TOKENS = [
    "-8",
    "-0.025",
    "0",
    "1e400",
    "-1e999",
    ".nan",
    ".inf",
    "-.inf",
    "9" * 400,
    "9" * 5000,
    "!!float abc",
    "!!int 1.5",
    "!!timestamp abc",
    "!!binary abc%",
    "!!python/object/apply:os.system [ls]",
    "2002-12-14",
    "yes",
    "off",
    "017",
    "1:30",
    "0x1f",
    "~",
    "null",
    "''",
    '"\\x01"',
    "[",
    "{",
    "]",
    "}",
    "'",
    '"',
    "&a x",
    "*a",
    "*nowhere",
    "[1, 2, 3]",
    "{a: 1}",
    "'12 deg'",
    "'3 m'",
    "'5 furlong'",
    "x" * 3000,
    "/etc/passwd",
    "../../../etc/passwd",
    "true",
    "-",
    "? a",
    "%YAML 1.1",
    "\t1",
]
JUNK = [
    "\x00",
    "\x01",
    "\x1b",
    "\ufeff",
    "\t",
    ":",
    "- ",
    "#",
    "&",
    "*",
    "!",
    "|",
    ">",
    "\\",
    "\u2028",
    "\u2029",
    "\x85",
    "\x7f",
]


def _bomb(depth: int) -> str:
    lines = ["bomb0: &b0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"bomb{i}: &b{i} [" + ", ".join([f"*b{i - 1}"] * 9) + "]" for i in range(1, depth)]
    return "\n".join(lines)


def mutate(text: str, rng: np.random.Generator) -> tuple[str, list[str]]:
    """`text` with one to three mutations drawn by `rng`, and their kinds."""
    lines = text.splitlines()
    kinds = []
    for _ in range(int(rng.integers(1, 4))):
        k = int(rng.integers(len(lines)))
        line = lines[k]
        kind = str(
            rng.choice(["value", "value", "value", "delete", "double", "indent", "junk", "bomb"])
        )
        if kind == "value" and ":" in line:
            key = line.split(":", 1)[0]
            lines[k] = f"{key}: {TOKENS[int(rng.integers(len(TOKENS)))]}"
        elif kind == "value":
            kind = "junk"
        if kind == "delete":
            del lines[k]
        elif kind == "double":
            lines.insert(k, line)
        elif kind == "indent":
            lines[k] = " " * int(rng.integers(1, 5)) + line
        elif kind == "junk":
            at = int(rng.integers(len(line) + 1))
            lines[k] = line[:at] + JUNK[int(rng.integers(len(JUNK)))] + line[at:]
        elif kind == "bomb":
            indent = re.match(r"\s*", line).group(0) if line.strip() else ""
            bomb = "\n".join(indent + b for b in _bomb(int(rng.integers(4, 10))).splitlines())
            lines.insert(k, bomb)
        kinds.append(kind)
        if not lines:
            lines = ["x: 1"]
    return "\n".join(lines) + "\n", kinds


def load_one(name: str, text: str, folder: Path) -> tuple[str, str]:
    """Load a mutated copy of the shipped file `name` written in `folder` (beside copies of
    what it refers to): ("accepted" | "refused" | "traceback", the message)."""
    path = folder / Path(name).name
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    if not (folder / "scara").exists():  # the SCARA's URDF and meshes, beside the cell
        (folder / "scara").symlink_to(ROOT / "cells" / "scara")
    os.environ[ALLOW_ENV] = str(ROOT / "cells")  # the link resolves there
    try:
        if name.startswith("cells/"):
            file_config(load_cell_file(path))
        else:
            parse_task_text(text, str(path), ROOT / "tasks")
    except RoblineError as exc:
        return "refused", str(exc)
    except Exception as exc:  # what the campaign counts
        return "traceback", f"{type(exc).__name__}: {exc}"
    return "accepted", ""


__all__ = ["FILES", "LOCATED", "TOKENS", "load_one", "mutate"]
