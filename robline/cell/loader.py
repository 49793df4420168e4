"""Cell files (YAML, millimetres and degrees) to a checked `CellSpec` in SI.

The format, section by section, is docs/cells.md (every unknown key is an error, every
problem one line `file:line:col: message`). Poses are given in the parent frame,
`T_parent_frame`; a value may carry its unit as a string ("1 in", "0.5 rad").

The virtual cell (`robline.sim`) is a cell file and a seed: its error model, the
`simulation:` section, is a set of deviations from THAT file's own nominal values. The
section is not part of the `CellSpec` (the database never holds it): `load_cell_file`
hands it out apart, in a `CellFile`. A file exported from a database (`robline db
export`) holds the database's values, not a virtual cell: instead of a section it names,
with `virtual_cell:` (a path relative to its own folder), the cell file whose virtual cell
the database runs on. That file must exist; if it names another in turn the chain is
followed, and a chain that comes back to a file already in it is an error. A file with
neither key runs on its own virtual cell, with the default error model when it has no
section. A file may not have both.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robline.cell.fields import Fields, plain, quantity, read_pose, suggest, type_name
from robline.cell.paths import confined, is_file
from robline.cell.spec import (
    BASE,
    FLANGE,
    ROOTS,
    WORLD,
    CellSpec,
    FrameSpec,
    JointSpec,
    RobotSpec,
    ToolSpec,
)
from robline.cell.urdf import find_urdf, read_urdf_names
from robline.cell.yamlio import MarkedMap, load_marked, load_marked_file
from robline.errors import CellFileError, RobotModelError, SourceMark, excerpt, path_excerpt
from robline.geometry import DEG

POSE_KEYS = ("xyz", "rpy", "rotation")
FRAME_KIND_KEYS = {
    "region": ("size",),
    "reference": ("device",),
    "feature": (),
    "frame": (),
    "target": ("tolerance", "part"),
    "fixture": ("shape",),
}
ALL_FRAME_KEYS = (
    "kind",
    "parent",
    *POSE_KEYS,
    *tuple(k for v in FRAME_KIND_KEYS.values() for k in v),
)
TOOL_KIND_KEYS = {
    "camera": ("image", "pixel_size"),
    "vacuum": ("cup_diameter", "output"),
    "probe": ("mounted_on",),
    "gripper": (),
}
#: the controller languages a cell's robot may name (`robline export --format`)
CONTROLLERS = ("urscript", "rapid", "krl")
#: a vacuum tool's digital output: a number, or a signal's name (RAPID)
SIGNAL_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")
#: what a reference frame's `device` may name: the device whose readings are in that frame
DEVICES = ("tablet",)
#: plausible ranges [SI] of fields whose magnitude betrays a wrong unit
RANGES = {
    "repeatability": (1e-7, 5e-3),
    "pose_accuracy": (1e-6, 0.05),
    "pixel_size": (1e-7, 1e-3),
    "cup_diameter": (1e-4, 0.3),
    "size": (1e-3, 20.0),
    "shape": (1e-5, 20.0),
    "tol_position": (1e-7, 0.1),
    "tol_orientation": (1e-7, 90 * DEG),
}
JOINT_RATES = {  # (dimension, lo, hi) of velocity, acceleration, jerk by joint kind
    "revolute": (
        ("angular_velocity", 1e-3, 100.0),
        ("angular_acceleration", 1e-3, 1e4),
        ("angular_jerk", 1e-3, 1e7),
    ),
    "prismatic": (("velocity", 1e-5, 20.0), ("acceleration", 1e-5, 1e3), ("jerk", 1e-5, 1e6)),
}


@dataclass(frozen=True)
class CellFile:
    """A cell file as read: the cell the program knows, and what only the virtual cell uses.

    `spec` is the cell (SI), what a database is built from; `simulation` the file's
    `simulation:` section verbatim (file units: mm, deg; `{}` if it has none), checked by
    `robline.sim`; `path` the file itself and `virtual_cell` the cell file whose virtual cell
    this cell runs on, both absolute: `path` itself, or the file its `virtual_cell:` key
    names (followed to the end of a chain; see the module docstring).
    """

    spec: CellSpec
    simulation: dict[str, Any]
    path: Path
    virtual_cell: Path

    @property
    def names_virtual_cell(self) -> bool:
        """True for a file whose `virtual_cell:` names another file (an export)."""
        return self.virtual_cell != self.path


def load_cell_file(path: str | os.PathLike[str]) -> CellFile:
    """Read and check a cell file, its simulation section apart; `CellFileError` with
    file:line:col."""
    path = Path(path)
    full = path.resolve()
    return _CellParser(str(path), full.parent, full).parse(load_marked_file(path))


def load_cell(path: str | os.PathLike[str]) -> CellSpec:
    """Read and check a cell file (`load_cell_file`): the cell, without its simulation
    section."""
    return load_cell_file(path).spec


def parse_cell_text(text: str, filename: str = "<string>", base_dir: str | Path = ".") -> CellSpec:
    """Check cell YAML given as text."""
    return parse_cell(load_marked(text, filename), filename, Path(base_dir).resolve())


def parse_cell(doc: Any, filename: str, base_dir: Path) -> CellSpec:
    """Check a parsed (marked) cell document: the cell, without its simulation section."""
    return _CellParser(filename, base_dir, base_dir / Path(filename).name).parse(doc).spec


def _text(f: Fields, key: str, default: str | None = None) -> str:
    """`f.string(key, default)` of a key that is required or has a default: a string."""
    v = f.string(key, default)
    if v is None:
        raise CellFileError(f"{f.what} is missing required key {key!r}", f.mark(key))
    return v


def _one_of(f: Fields, key: str, options: Iterable[str], default: str | None = None) -> str:
    """`f.choice(key, options, default)` of a key that is required or has a default."""
    v = f.choice(key, options, default)
    if v is None:
        raise CellFileError(f"{f.what} is missing required key {key!r}", f.mark(key))
    return v


class _CellParser:
    """One pass over a cell document, collecting frames and claiming unique names."""

    def __init__(self, filename: str, base_dir: Path, path: Path) -> None:
        self.filename, self.base_dir = filename, base_dir
        self.path = path  # the file, absolute (where `virtual_cell:` chains start)
        self.names: dict[str, SourceMark] = {}
        self.frames: dict[str, FrameSpec] = {}
        self.parent_marks: dict[str, SourceMark] = {}
        self.part_refs: list[tuple[str, SourceMark]] = []
        self.devices: dict[str, str] = {}  # device -> the frame that carries it

    def claim(self, name: Any, mark: SourceMark) -> str:
        if not isinstance(name, str) or not name or "/" in name or name.strip() != name:
            raise CellFileError(
                f"a name must be a non-empty string without '/', found {name!r}", mark
            )
        if name in ROOTS or name == BASE:
            raise CellFileError(f"{name!r} is a reserved frame name", mark)
        if name in self.names:
            first = self.names[name]
            raise CellFileError(
                f"duplicate name {name!r} (first used at line {first.line}, column {first.col})",
                mark,
            )
        self.names[name] = mark
        return name

    def add(self, frame: FrameSpec, parent_mark: SourceMark) -> None:
        self.frames[frame.name] = frame
        self.parent_marks[frame.name] = parent_mark

    def entries(
        self, value: Any, mark: SourceMark, what: str
    ) -> Iterator[tuple[str, Any, SourceMark]]:
        """(name, Fields-less value, value mark) of each entry of a mapping of names."""
        if not isinstance(value, MarkedMap):
            raise CellFileError(
                f"{what} must be a mapping of names, found {type_name(value)}", mark
            )
        for key in value:
            yield self.claim(key, value.key_marks[key]), value[key], value.value_marks[key]

    def parse(self, doc: Any) -> CellFile:
        if not isinstance(doc, MarkedMap):  # its content not quoted: it may be any file
            kind = "nothing" if doc is None else "a list" if isinstance(doc, list) else "text"
            raise CellFileError(
                "this is not a cell file: a cell file is a mapping with cell, robot, tools, "
                f"frames and parts; this one holds {kind}",
                SourceMark(self.filename, 1, 1),
            )
        top = Fields(
            doc,
            SourceMark(self.filename, 1, 1),
            "the cell file",
            required=("cell", "robot"),
            optional=("description", "tools", "frames", "parts", "simulation", "virtual_cell"),
        )
        robot = self.robot(top.raw("robot"), top.mark("robot"))
        tools = self.tools(top.raw("tools", MarkedMap()), top.mark("tools"))
        for name, value, mark in self.entries(
            top.raw("frames", MarkedMap()), top.mark("frames"), "frames"
        ):
            kind = _one_of(
                Fields(value, mark, f"frame {name!r}", optional=ALL_FRAME_KEYS),
                "kind",
                FRAME_KIND_KEYS,
                "frame",
            )
            f = Fields(
                value,
                mark,
                f"frame {name!r} (kind {kind})",
                optional=("kind", "parent") + POSE_KEYS + FRAME_KIND_KEYS[kind],
            )
            attrs = self.attrs(f)
            if "device" in attrs:
                self.claim_device(attrs["device"], name, f.mark("device"))
            self.add(
                FrameSpec(name, _text(f, "parent", WORLD), kind, read_pose(f), attrs),
                f.mark("parent"),
            )
        for name, value, mark in self.entries(
            top.raw("parts", MarkedMap()), top.mark("parts"), "parts"
        ):
            f = Fields(
                value,
                mark,
                f"part {name!r}",
                required=("shape",),
                optional=("parent", "targets", *POSE_KEYS),
            )
            self.add(
                FrameSpec(name, _text(f, "parent", WORLD), "part", read_pose(f), self.attrs(f)),
                f.mark("parent"),
            )
            if "targets" in f:
                for tname, tval, tmark in self.entries(
                    f.raw("targets"), f.mark("targets"), f"targets of part {name!r}"
                ):
                    t = Fields(
                        tval,
                        tmark,
                        f"target {tname!r} of part {name!r}",
                        optional=(*POSE_KEYS, "tolerance"),
                    )
                    self.add(FrameSpec(tname, name, "target", read_pose(t), self.attrs(t)), tmark)
        self.check_parts()
        simulation = top.raw("simulation", {})
        if not isinstance(simulation, dict):
            raise CellFileError("simulation must be a mapping", top.mark("simulation"))
        virtual_cell = self.path
        if "virtual_cell" in top:
            if "simulation" in top:
                raise CellFileError(
                    "a cell file has either its own simulation section or `virtual_cell:` "
                    "(the cell file whose virtual cell it runs on), not both",
                    top.mark("virtual_cell"),
                )
            virtual_cell = self.virtual_cell(top.raw("virtual_cell"), top.mark("virtual_cell"))
        spec = CellSpec(
            name=_text(top, "cell"),
            robot=robot,
            tools=tools,
            frames=self.parent_first(),
            description=top.string("description", "") or "",
            source=self.filename,
            base_dir=str(self.base_dir),
        )
        return CellFile(spec, plain(simulation), self.path, virtual_cell)

    # -- the virtual cell ---------------------------------------------------------------------
    def virtual_cell(self, value: Any, mark: SourceMark) -> Path:
        """The file `virtual_cell:` names (absolute), followed to the end of a chain: it must
        exist, and the chain must not come back to a file already in it."""
        chain = [self.path]
        at = mark
        while True:
            if not isinstance(value, str) or not value.strip():
                raise CellFileError(
                    "virtual_cell must be the path of a cell file (relative to the folder "
                    f"of the file that names it), found {type_name(value)}",
                    at,
                )
            resolved, refused = confined(value, chain[-1].parent, f"virtual_cell {excerpt(value)}")
            if resolved is None:
                raise CellFileError(str(refused), at)
            target = resolved
            if target in chain:
                loop = " -> ".join(str(p) for p in [*chain[chain.index(target) :], target])
                raise CellFileError(f"virtual_cell: the files name each other: {loop}", mark)
            if not is_file(target):
                raise CellFileError(f"virtual_cell: no cell file {path_excerpt(target)}", at)
            chain.append(target)
            doc = load_marked_file(target)  # CellFileError at that file if unreadable
            if not isinstance(doc, MarkedMap) or "virtual_cell" not in doc:
                return target
            value, at = doc["virtual_cell"], doc.value_marks["virtual_cell"]

    # -- robot --------------------------------------------------------------------------------
    def robot(self, value: Any, mark: SourceMark) -> RobotSpec:
        f = Fields(
            value,
            mark,
            "robot",
            required=("flange", "joints", "repeatability"),
            optional=(
                "name",
                "model",
                "urdf",
                "base",
                "locked",
                "controller",
                "home",
                "pose_accuracy",
            ),
        )
        model, urdf = f.string("model"), f.string("urdf")
        if (model is None) == (urdf is None):
            raise CellFileError(
                "robot needs exactly one of `model` (an example-robot-data name) "
                "and `urdf` (a file beside the cell)",
                mark,
            )
        if urdf is not None:
            _, refused = confined(urdf, self.base_dir, f"the URDF {excerpt(urdf)}")
            if refused:
                raise CellFileError(refused, f.mark("urdf"))
        try:
            names = read_urdf_names(find_urdf(model, urdf, self.base_dir))
        except RobotModelError as exc:
            raise CellFileError(str(exc), f.mark("model" if model else "urdf")) from None
        flange = _text(f, "flange")
        if flange not in names.frames:
            raise CellFileError(
                f"flange {flange!r} is not a frame of the robot model"
                f"{suggest(flange, names.frames)}",
                f.mark("flange"),
            )
        joints = []
        jmap = f.raw("joints")
        if not isinstance(jmap, MarkedMap) or not jmap:
            raise CellFileError(
                "robot.joints must map each actuated joint to its limits", f.mark("joints")
            )
        movable = {
            n: t for n, t in names.joints.items() if t in ("revolute", "continuous", "prismatic")
        }
        for jname in jmap:
            jmark = jmap.key_marks[jname]
            if jname not in movable:
                raise CellFileError(
                    f"{jname!r} is not a movable joint of the robot model"
                    f"{suggest(jname, movable)}; its joints: {', '.join(movable)}",
                    jmark,
                )
            joints.append(self.joint(jname, movable[jname], jmap[jname], jmap.value_marks[jname]))
        locked = {}
        if "locked" in f:
            for jname, v, m in self._plain_entries(
                f.raw("locked"), f.mark("locked"), "robot.locked"
            ):
                if jname not in movable or jname in jmap:
                    raise CellFileError(
                        f"robot.locked: {jname!r} is not a joint that is not actuated"
                        f"{suggest(jname, set(movable) - set(jmap))}",
                        m,
                    )
                dim = "length" if movable[jname] == "prismatic" else "angle"
                locked[jname] = quantity(v, m, dim, f"robot.locked.{jname}")
        home = self._home(f, joints, movable) if "home" in f else {}
        base = Fields(
            f.raw("base", MarkedMap()),
            f.mark("base"),
            "robot.base",
            optional=("parent", *POSE_KEYS),
        )
        self.names[BASE] = f.mark("base")
        self.add(
            FrameSpec(BASE, _text(base, "parent", WORLD), "base", read_pose(base), {}),
            base.mark("parent"),
        )
        return RobotSpec(
            name=_text(f, "name", "robot"),
            flange=flange,
            joints=tuple(joints),
            repeatability=f.quantity("repeatability", "length", *RANGES["repeatability"]),
            model=model,
            urdf=urdf,
            locked=locked,
            controller=f.choice("controller", CONTROLLERS),
            home=home,
            pose_accuracy=(
                f.quantity("pose_accuracy", "length", *RANGES["pose_accuracy"])
                if "pose_accuracy" in f
                else None
            ),
        )

    def _home(
        self, f: Fields, joints: list[JointSpec], movable: dict[str, str]
    ) -> dict[str, float]:
        """`robot.home`: a value for every actuated joint (deg | mm), within its limits."""
        entries = self._plain_entries(f.raw("home"), f.mark("home"), "robot.home")
        by_name = {j.name: j for j in joints}
        home: dict[str, float] = {}
        for jname, v, m in entries:
            at = f.raw("home").value_marks[jname]  # where the value stands
            if jname not in by_name:
                raise CellFileError(
                    f"robot.home: {jname!r} is not an actuated joint"
                    f"{suggest(jname, by_name)}; joints: {', '.join(by_name)}",
                    m,
                )
            j = by_name[jname]
            dim = "length" if movable[jname] == "prismatic" else "angle"
            value = quantity(v, at, dim, f"robot.home.{jname}")
            if j.lower is not None and j.upper is not None and not j.lower <= value <= j.upper:
                unit, k = ("mm", 1e3) if dim == "length" else ("deg", 1 / DEG)
                raise CellFileError(
                    f"robot.home.{jname}: {value * k:g} {unit} is outside the joint's limits "
                    f"[{j.lower * k:g}, {j.upper * k:g}] {unit}",
                    at,
                )
            home[jname] = value
        missing = [n for n in by_name if n not in home]
        if missing:
            raise CellFileError(
                f"robot.home must give every actuated joint; missing: {', '.join(missing)}",
                f.mark("home"),
            )
        return home

    def _plain_entries(
        self, value: Any, mark: SourceMark, what: str
    ) -> list[tuple[Any, Any, SourceMark]]:
        if not isinstance(value, MarkedMap):
            raise CellFileError(f"{what} must be a mapping, found {type_name(value)}", mark)
        return [(k, value[k], value.key_marks[k]) for k in value]

    def joint(self, name: str, urdf_type: str, value: Any, mark: SourceMark) -> JointSpec:
        f = Fields(
            value,
            mark,
            f"joint {name!r}",
            required=("velocity", "acceleration", "jerk"),
            optional=("position",),
        )
        kind = "prismatic" if urdf_type == "prismatic" else "revolute"
        lower = upper = None
        if "position" in f:
            lower, upper = f.vector("position", 2, "length" if kind == "prismatic" else "angle")
            if not lower < upper:
                raise CellFileError(
                    f"joint {name!r}: position limits must be [lower, upper] with lower < upper",
                    f.mark("position"),
                )
        rates = [
            f.quantity(key, dim, lo, hi)
            for key, (dim, lo, hi) in zip(("velocity", "acceleration", "jerk"), JOINT_RATES[kind])
        ]
        for key, r in zip(("velocity", "acceleration", "jerk"), rates):
            if r <= 0:
                raise CellFileError(f"joint {name!r}: {key} must be positive", f.mark(key))
        return JointSpec(name, lower, upper, rates[0], rates[1], rates[2], kind=kind)

    # -- tools --------------------------------------------------------------------------------
    def tools(self, value: Any, mark: SourceMark) -> dict[str, ToolSpec]:
        tools: dict[str, ToolSpec] = {}
        for name, tval, tmark in self.entries(value, mark, "tools"):
            kind = _one_of(
                Fields(
                    tval,
                    tmark,
                    f"tool {name!r}",
                    required=("kind",),
                    optional=("tcf", "shape", *(k for v in TOOL_KIND_KEYS.values() for k in v)),
                ),
                "kind",
                TOOL_KIND_KEYS,
            )
            f = Fields(
                tval,
                tmark,
                f"tool {name!r} (kind {kind})",
                required=("kind", "tcf"),
                optional=("shape",) + TOOL_KIND_KEYS[kind],
            )
            tcf = Fields(f.raw("tcf"), f.mark("tcf"), f"tool {name!r} tcf", optional=POSE_KEYS)
            params: dict[str, Any] = {}
            parent = FLANGE
            if kind == "camera":
                img = Fields(
                    f.raw("image"),
                    f.mark("image"),
                    f"camera {name!r} image",
                    required=("width", "height"),
                )
                params["image_size"] = [
                    img.integer("width", 8, 100000),
                    img.integer("height", 8, 100000),
                ]
                params["pixel_size"] = f.vector("pixel_size", 2, "length", *RANGES["pixel_size"])
            elif kind == "vacuum":
                params["cup_diameter"] = f.quantity(
                    "cup_diameter", "length", *RANGES["cup_diameter"]
                )
                if "output" in f:
                    params["output"] = _output(f)
            elif kind == "probe":
                parent = _text(f, "mounted_on")
                if parent not in tools:
                    raise CellFileError(
                        f"probe {name!r} is mounted on {parent!r}, which is not a tool "
                        f"listed before it{suggest(parent, tools)}",
                        f.mark("mounted_on"),
                    )
                params["mounted_on"] = parent
            if "shape" in f:
                params["shape"] = self.shape(f)
            tools[name] = ToolSpec(name, kind, params)
            self.add(FrameSpec(name, parent, "tcf", read_pose(tcf), {}), f.mark("tcf"))
        return tools

    # -- attributes ---------------------------------------------------------------------------
    def claim_device(self, device: str, frame: str, mark: SourceMark) -> None:
        if device in self.devices:
            raise CellFileError(
                f"frame {self.devices[device]!r} is already the {device} frame "
                f"(device: {device}); a cell has one",
                mark,
            )
        self.devices[device] = frame

    def attrs(self, f: Fields) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if "device" in f:
            out["device"] = _one_of(f, "device", DEVICES)
        if "size" in f:
            out["size"] = f.vector("size", 2, "length", *RANGES["size"])
        if "shape" in f:
            out["shape"] = self.shape(f)
        if "tolerance" in f:
            t = Fields(
                f.raw("tolerance"),
                f.mark("tolerance"),
                "tolerance",
                optional=("position", "orientation"),
            )
            tol: dict[str, float] = {}
            if "position" in t:
                tol["position"] = t.quantity("position", "length", *RANGES["tol_position"])
            if "orientation" in t:
                tol["orientation"] = t.quantity("orientation", "angle", *RANGES["tol_orientation"])
            out["tolerance"] = tol
        if "part" in f:
            out["part"] = _text(f, "part")
            self.part_refs.append((out["part"], f.mark("part")))
        return out

    def shape(self, f: Fields) -> dict[str, Any]:
        mark = f.mark("shape")
        s = Fields(f.raw("shape"), mark, "shape", optional=("box", "cylinder", "sphere", "mesh"))
        if len(s.map) != 1:
            raise CellFileError("shape must have exactly one of box, cylinder, sphere, mesh", mark)
        lo, hi = RANGES["shape"]
        if "box" in s:
            return {"box": s.vector("box", 3, "length", lo, hi)}
        if "mesh" in s:
            # A triangle mesh any format trimesh reads, path relative to the cell file; its
            # vertex coordinates are in mm and in the frame's own coordinates (nothing is
            # re-centred: see robline.robot.shapes). Read here so that a bad file is located.
            text, at = _text(s, "mesh"), s.mark("mesh")
            path = Path(text)
            resolved, refused = confined(text, self.base_dir, f"the mesh {excerpt(text)}")
            if resolved is None:
                raise CellFileError(str(refused), at)
            full = resolved
            if not is_file(full):
                raise CellFileError(
                    f"mesh file not found: {path_excerpt(path)} (relative to {self.base_dir})",
                    at,
                )
            import trimesh  # noqa: PLC0415 - only cells with meshes pay for the import

            try:
                mesh = trimesh.load(full, force="mesh")
                if not isinstance(mesh, trimesh.Trimesh):
                    raise TypeError(f"read as a {type(mesh).__name__}, not a triangle mesh")
                vertices = np.asarray(mesh.vertices, dtype=np.float64).reshape(-1, 3)
                n_faces = len(np.asarray(mesh.faces).reshape(-1, 3))
            except Exception as exc:
                raise CellFileError(
                    f"cannot read mesh {path}: {type(exc).__name__}: {exc}", at
                ) from None
            if len(vertices) < 4 or n_faces < 1:
                raise CellFileError(
                    f"mesh {path} has {len(vertices)} vertices and {n_faces} "
                    "triangles (empty, or not a triangle mesh trimesh can read): "
                    "expected a solid",
                    at,
                )
            if not np.isfinite(vertices).all():
                raise CellFileError(
                    f"mesh {path} has a vertex coordinate that is not a finite number", at
                )
            extent = float(np.ptp(vertices, axis=0).max()) * 1e-3  # vertices in mm -> [m]
            if not 1e-4 <= extent <= hi:
                raise CellFileError(
                    f"mesh {path} is {extent * 1e3:.6g} mm across: not plausible "
                    "(its vertex coordinates are read in mm; was it exported "
                    "in metres?)"
                    if extent < 1e-4
                    else f"mesh {path} is {extent:.6g} m across: not plausible (its "
                    "vertex coordinates are read in mm)",
                    at,
                )
            return {"mesh": str(path)}
        key = "cylinder" if "cylinder" in s else "sphere"
        dims = Fields(
            s.raw(key),
            s.mark(key),
            key,
            required=("radius", "height") if key == "cylinder" else ("radius",),
        )
        out = {"radius": dims.quantity("radius", "length", lo, hi)}
        if key == "cylinder":
            out["height"] = dims.quantity("height", "length", lo, hi)
        return {key: out}

    # -- the tree -----------------------------------------------------------------------------
    def check_parts(self) -> None:
        for part, mark in self.part_refs:
            frame = self.frames.get(part)
            if frame is None or frame.kind != "part":
                raise CellFileError(
                    f"{part!r} is not a part of this cell"
                    f"{suggest(part, [n for n, fr in self.frames.items() if fr.kind == 'part'])}",
                    mark,
                )

    def parent_first(self) -> dict[str, FrameSpec]:
        """The frames ordered so that every parent comes before its children; checks the tree."""
        for name, frame in self.frames.items():
            if frame.parent not in self.frames and frame.parent not in ROOTS:
                raise CellFileError(
                    f"frame {name!r} has parent {frame.parent!r}, which does not exist"
                    f"{suggest(frame.parent, list(self.frames) + list(ROOTS))}",
                    self.parent_marks[name],
                )
        ordered: dict[str, FrameSpec] = {}
        for name in self.frames:
            chain: list[str] = []
            cur = name
            while cur not in ordered and cur not in ROOTS:
                if cur in chain:
                    loop = [*chain[chain.index(cur) :], cur]
                    raise CellFileError(
                        "the frame tree has a cycle: " + " -> ".join(loop), self.parent_marks[cur]
                    )
                chain.append(cur)
                cur = self.frames[cur].parent
            for n in reversed(chain):
                ordered[n] = self.frames[n]
        for name, frame in ordered.items():
            root = self.root_of(name)
            if (frame.kind == "tcf") != (root == FLANGE):
                what = (
                    "a tool frame must hang under the flange"
                    if frame.kind == "tcf"
                    else "only tool frames can hang under the flange"
                )
                raise CellFileError(f"frame {name!r}: {what}", self.parent_marks[name])
        return ordered

    def root_of(self, name: str) -> str:
        while name not in ROOTS:
            name = self.frames[name].parent
        return name


def _output(f: Fields) -> int | str:
    """A vacuum tool's `output`: a digital output number 0..4095, or a signal's name."""
    v = f.raw("output")
    if isinstance(v, str) and SIGNAL_NAME.match(v):
        return v
    if isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 4095:
        return v
    raise CellFileError(
        f"output must be a digital output number from 0 to 4095 or a signal's name (letters, "
        f"digits, _), found {excerpt(v)}",
        f.mark("output"),
    )
