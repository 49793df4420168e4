"""Task scripts (YAML; mm, deg, s) to a checked `TaskScript` in SI.

    task: NAME                       # required
    description: TEXT
    cell: PATH | db: PATH            # exactly one, relative to this file's folder
    tool: TOOL                       # the default tool (required)
    speed: 50% | {joint: 50%, line: 50 mm/s}        # defaults 50%, 50 mm/s
    home: {JOINT: value, ...}        # deg (revolute) / mm (prismatic)
    steps:                           # a list; each step is one keyword
      - movej: TARGET | {to: TARGET, offset: [x, y, z], tool_offset: [x, y, z], tool: TOOL,
                         speed: 30%, configuration: "elbow=up,wrist=noflip"}
      - movel: TARGET | {... the same, speed: 20 mm/s}
      - home | {home: {speed: 30%}}
      - joints: {JOINT: value, ..., speed: 30%}       # joints not named keep their values
      - pick: PART | {part, grip: TARGET, tool, approach: mm, retract: mm, speed: mm/s, dwell: s}
      - place: {part, at: TARGET, tool, approach, retract, speed, dwell}
      - wait: SECONDS | "500 ms"
      - speed: 30% | "20 mm/s" | {joint: 30%, line: 20 mm/s}
      - tool: TOOL
      - vacuum_on | {vacuum_on: TOOL}; vacuum_off likewise
      - calibrate: STAGE | {stage: STAGE, ...options of the stage, plain data kept verbatim}

`movej` is RAPID MoveJ / KRL PTP / URScript movej; `movel` is MoveL / LIN /
movel. A move puts the tool's TCF on the target with its Z along the target's
-Z (the tool comes from above). The two offsets (see `robline.task.steps` for
the picture): `offset` is in the TARGET's axes, applied to the target (RAPID
`Offs`, URScript `pose_trans(target, p)`): `offset: [0, 0, 10]` is 10 mm above
a target whose Z is up; `tool_offset` is in the TOOL's axes at the target
(RAPID `RelTool`): tool Z points into the work, so `tool_offset: [0, 0, -10]`
is also 10 mm above. An offset is `[x, y, z]` (mm) or `{xyz: [..], rpy: [..]}`
(deg); one number is an error, and so is an offset of bare numbers all below
0.5 (probably metres: write "10 mm" or [0, 0, 10]).

Names (targets, tools, parts, stages) are not resolved here: the planner does
that against the live database and uses each step's `marks` to point at the
name. Every problem of the file is reported at once in one `TaskFileError`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from robline.cell.fields import plain, plain_problems, suggest, type_name
from robline.cell.paths import confined, is_file
from robline.cell.yamlio import MarkedList, MarkedMap, load_marked, read_text
from robline.errors import CellFileError, SourceMark, TaskFileError, excerpt, path_excerpt
from robline.task import values as v
from robline.task.steps import (
    Calibrate,
    JointMove,
    Move,
    Offset,
    Pick,
    Place,
    SetSpeed,
    SetTool,
    Step,
    TaskScript,
    Vacuum,
    Wait,
)

DEFAULT_JOINT_SCALE = 0.5  #: joint moves at 50% of the joint limits unless told
DEFAULT_LINE_SPEED = 0.05  #: straight lines at 50 mm/s unless told [m/s]
HEADER_REQUIRED = ("task", "tool", "steps")
HEADER_OPTIONAL = ("description", "cell", "db", "speed", "home", "uncorrected")
MOVE_KEYS = ("to", "offset", "tool_offset", "tool", "speed", "configuration")
PICK_KEYS = ("part", "grip", "tool", "approach", "retract", "speed", "dwell")
PLACE_KEYS = ("part", "at", "tool", "approach", "retract", "speed", "dwell")
#: step keyword -> (the key its short form `keyword: VALUE` sets, or None; the keys it takes)
STEPS: dict[str, tuple[str | None, tuple[str, ...]]] = {
    "movej": ("to", MOVE_KEYS),
    "movel": ("to", MOVE_KEYS),
    "home": (None, ("speed",)),
    "joints": (None, ()),
    "pick": ("part", PICK_KEYS),
    "place": (None, PLACE_KEYS),
    "wait": ("seconds", ()),
    "speed": (None, ("joint", "line")),
    "tool": ("tool", ()),
    "vacuum_on": ("tool", ("tool",)),
    "vacuum_off": ("tool", ("tool",)),
    "calibrate": ("stage", ()),
}
BARE_STEPS = ("home", "vacuum_on", "vacuum_off")  #: steps that may stand alone: `- home`
#: other robot languages' words -> ours
STEP_HINTS = {
    "ptp": "movej",
    "lin": "movel",
    "movep": "movel",
    "moveabsj": "joints",
    "move": "movej",
    "waittime": "wait",
    "sleep": "wait",
    "delay": "wait",
    "set_tcp": "tool",
    "tcp": "tool",
    "settool": "tool",
    "velset": "speed",
    "set_speed": "speed",
    "grip": "pick",
    "grasp": "pick",
    "release": "place",
    "drop": "place",
    "calib": "calibrate",
}
KEY_HINTS = {
    "target": "to",
    "goal": "to",
    "offs": "offset",
    "pose_add": "offset",
    "reltool": "tool_offset",
    "pose_trans": "tool_offset",
    "tcp": "tool",
    "v": "speed",
    "vel": "speed",
    "velocity": "speed",
    "conf": "configuration",
    "config": "configuration",
    "cfg": "configuration",
    "hole": "at",
    "target_part": "part",
}


def parse_task(path: str | Path) -> TaskScript:
    """Read and check a task file; raises `TaskFileError` listing every problem."""
    path = Path(path)
    try:
        text = read_text(path, "task file")
    except CellFileError as exc:
        raise TaskFileError([(SourceMark(str(path), 1, 1), exc.message)]) from exc
    return parse_task_text(text, str(path), path.resolve().parent)


def parse_task_text(
    text: str, filename: str = "<string>", base_dir: str | Path = "."
) -> TaskScript:
    """Check task YAML given as text; `base_dir` resolves the cell / db path."""
    problems = v.Problems()
    try:
        doc = load_marked(text, filename, problems.errors)
    except CellFileError as exc:  # a syntax error: nothing after it can be read
        where = exc.mark or SourceMark(filename, 1, 1)
        raise TaskFileError([*problems.errors, (where, exc.message)]) from exc
    script = _TaskParser(filename, Path(base_dir).resolve(), problems).parse(doc)
    if problems or script is None:
        raise TaskFileError(problems.errors)
    return script


class _TaskParser:
    """One pass over a task document, recording every problem in `problems`."""

    def __init__(self, filename: str, base_dir: Path, problems: v.Problems) -> None:
        self.filename, self.base_dir, self.p = filename, base_dir, problems
        self.readers: dict[str, Callable[[Any, SourceMark, SourceMark], Step | None]] = {
            "movej": self.move,
            "movel": self.move,
            "home": self.home,
            "joints": self.joints,
            "pick": self.pick,
            "place": self.place,
            "wait": self.wait,
            "speed": self.speed,
            "tool": self.tool,
            "vacuum_on": self.vacuum,
            "vacuum_off": self.vacuum,
            "calibrate": self.calibrate,
        }
        self.keyword = ""

    # -- the header ---------------------------------------------------------------------------
    def parse(self, doc: Any) -> TaskScript | None:
        top_mark = getattr(doc, "mark", SourceMark(self.filename, 1, 1))
        if not isinstance(doc, MarkedMap):
            self.p.add(  # its content not quoted: it may be any file
                top_mark,
                "this is not a task file: a task file is a mapping with task, cell (or db), "
                f"tool and steps; this one holds {_kind(doc)}",
            )
            return None
        for key in doc:
            if key in STEPS and key not in HEADER_REQUIRED + HEADER_OPTIONAL:  # a step out of place
                self.p.add(
                    doc.key_marks[key],
                    f"{key!r} is a step: put it in the steps list (  - {key}: ...)",
                )
        header = HEADER_REQUIRED + HEADER_OPTIONAL
        self.p.keys(
            _without(doc, set(STEPS) - set(header)), "the task header", header, HEADER_REQUIRED
        )
        marks = dict(doc.value_marks)
        name = self.value(doc, "task", v.text, "task")
        description = self.value(doc, "description", v.text, "description") or ""
        paths = {key: self.path(doc, key) for key in ("cell", "db") if key in doc}
        if len(paths) != 1:
            self.p.add(
                doc.key_marks["db"] if len(paths) == 2 else doc.mark,
                "name exactly one of `cell: FILE.yaml` (a cell file) and `db: FILE.db` "
                "(an existing database)" + (", not both" if paths else ""),
            )
        tool = self.value(doc, "tool", v.name, "tool")
        joint, line = DEFAULT_JOINT_SCALE, DEFAULT_LINE_SPEED
        if "speed" in doc:
            j, ln, _ = v.speeds(doc["speed"], marks["speed"], "speed", self.p)
            joint, line = j or joint, ln or line
        home = v.joint_values(doc["home"], marks["home"], "home", self.p) if "home" in doc else {}
        accept = False
        if "uncorrected" in doc:
            word = self.value(doc, "uncorrected", v.text, "uncorrected")
            if word not in (None, "accept", "refuse"):
                self.p.add(
                    marks["uncorrected"],
                    f"uncorrected must be accept or refuse, found {excerpt(word)}",
                )
            accept = word == "accept"
        steps = self.steps(doc["steps"], marks["steps"]) if "steps" in doc else []
        if self.p or name is None or tool is None or len(paths) != 1:
            return None
        return TaskScript(
            name=name,
            source=self.filename,
            cell=paths.get("cell"),
            db=paths.get("db"),
            tool=tool,
            joint_scale=joint,
            line_speed=line,
            home=home,
            steps=tuple(steps),
            mark=doc.mark,
            marks=marks,
            description=description,
            accept_uncorrected=accept,
        )

    def value(self, m: MarkedMap, key: str, read: Callable[..., Any], what: str, *args: Any) -> Any:
        """`read(m[key], its mark, what, *args)` with errors recorded; None if absent or bad."""
        if key not in m:
            return None
        return self.p.attempt(read, m[key], m.value_marks[key], what, *args)

    def path(self, doc: MarkedMap, key: str) -> str | None:
        text = self.value(doc, key, v.file_path, key)
        if text is None:
            return None
        what = "cell file" if key == "cell" else "database"
        path, refused = confined(text, self.base_dir, f"the {what} {excerpt(text)}")
        if path is None:
            self.p.add(doc.value_marks[key], str(refused))
            return None
        if not is_file(path):
            self.p.add(
                doc.value_marks[key],
                f"{what} not found: {excerpt(text)} (looked for {path_excerpt(path)}; "
                "a relative path is taken from the task file's folder)",
            )
            return None
        return str(path)

    # -- steps --------------------------------------------------------------------------------
    def steps(self, value: Any, mark: SourceMark) -> list[Step]:
        if not isinstance(value, MarkedList):
            self.p.add(
                mark,
                f"steps must be a list of steps (lines starting with '- '), found "
                f"{type_name(value)}",
            )
            return []
        if not value:
            self.p.add(mark, "steps is empty: a task needs at least one step")
        out = []
        for item, item_mark in zip(value, value.item_marks):
            step = self.step(item, item_mark)
            if step is not None:
                out.append(step)
        return out

    def step(self, item: Any, mark: SourceMark) -> Step | None:
        if isinstance(item, str):
            key, args, key_mark, args_mark = item, None, mark, mark
        elif isinstance(item, MarkedMap) and len(item) == 1:
            key = next(iter(item))
            args, key_mark, args_mark = item[key], item.key_marks[key], item.value_marks[key]
        elif isinstance(item, MarkedMap) and item:
            known = [k for k in item if k in STEPS]
            others = [k for k in item if k not in known]
            hint = (
                f"; indent {', '.join(map(str, others))} under {known[0]}"
                if len(known) == 1 and all(k in STEPS[known[0]][1] for k in others)
                else ""
            )
            self.p.add(
                mark, f"a step has exactly one keyword, found {', '.join(map(str, item))}{hint}"
            )
            return None
        else:
            self.p.add(
                mark,
                f"a step is a keyword ({', '.join(STEPS)}) with its arguments, found "
                f"{type_name(item)}",
            )
            return None
        if key not in STEPS:
            meant = STEP_HINTS.get(str(key).lower())
            near = f" (did you mean {meant!r}?)" if meant else suggest(key, STEPS)
            self.p.add(key_mark, f"unknown step {key!r}{near}; steps: {', '.join(STEPS)}")
            return None
        if args is None and key not in BARE_STEPS:
            short = STEPS[key][0]
            form = f"`- {key}: {'TARGET' if short == 'to' else short.upper()}` or " if short else ""
            self.p.add(key_mark, f"{key} needs arguments: write {form}`- {key}: {{...}}`")
            return None
        self.keyword = key
        return self.readers[key](args, args_mark, key_mark)

    def options(
        self,
        args: Any,
        mark: SourceMark,
        short: str | None,
        allowed: tuple[str, ...],
        required: tuple[str, ...] = (),
    ) -> MarkedMap | None:
        """The step's arguments as a mapping (a short form becomes {short: VALUE}), keys checked."""
        if args is None:
            args = _marked({}, mark)
        if not isinstance(args, MarkedMap):
            if short is None or isinstance(args, MarkedList):
                self.p.add(
                    mark,
                    f"{self.keyword} takes a mapping {{{', '.join(allowed)}}}, found "
                    f"{type_name(args)}",
                )
                return None
            args = _marked({short: args}, mark)
        amap: MarkedMap = args
        self.p.keys(amap, self.keyword, allowed, required, KEY_HINTS)
        return amap

    def common(self, a: MarkedMap) -> dict[str, Any]:
        """The marks and the `tool` option shared by most steps."""
        return {
            "marks": dict(a.value_marks),
            "tool": self.value(a, "tool", v.name, f"{self.keyword}.tool"),
        }

    def move(self, args: Any, mark: SourceMark, key_mark: SourceMark) -> Step | None:
        a = self.options(args, mark, "to", MOVE_KEYS, ("to",))
        if a is None:
            return None
        kind = "joint" if self.keyword == "movej" else "line"
        what = self.keyword
        target = self.value(a, "to", v.name, f"{what}.to")
        offset = self.value(a, "offset", v.offset, f"{what}.offset")
        tool_offset = self.value(a, "tool_offset", v.offset, f"{what}.tool_offset")
        reader = v.percent if kind == "joint" else v.line_speed
        speed = self.value(a, "speed", reader, f"{what}.speed")
        conf = self.value(a, "configuration", v.configuration, f"{what}.configuration")
        common = self.common(a)
        if target is None:
            return None
        return Move(
            key_mark,
            kind=kind,
            target=target,
            offset=offset or Offset(),
            tool_offset=tool_offset or Offset(),
            speed=speed,
            configuration=conf or {},
            **common,
        )

    def home(self, args: Any, mark: SourceMark, key_mark: SourceMark) -> Step | None:
        a = self.options(args, mark, None, ("speed",))
        if a is None:
            return None
        speed = self.value(a, "speed", v.percent, "home.speed")
        return JointMove(key_mark, home=True, speed=speed, marks=dict(a.value_marks))

    def joints(self, args: Any, mark: SourceMark, key_mark: SourceMark) -> Step | None:
        joints = v.joint_values(args, mark, "joints", self.p, skip=("speed",))
        speed = (
            self.value(args, "speed", v.percent, "joints.speed")
            if isinstance(args, MarkedMap)
            else None
        )
        marks = dict(args.value_marks) if isinstance(args, MarkedMap) else {}
        return JointMove(key_mark, joints=joints, speed=speed, marks=marks)

    def gripping(self, a: MarkedMap) -> dict[str, Any]:
        """approach, retract, speed, dwell of a pick or a place (defaults from the dataclass)."""
        out: dict[str, Any] = {}
        for key in ("approach", "retract"):
            out[key] = self.value(a, key, v.distance, f"{self.keyword}.{key}")
        out["speed"] = self.value(a, "speed", v.line_speed, f"{self.keyword}.speed")
        out["dwell"] = self.value(
            a, "dwell", v.duration, f"{self.keyword}.dwell", None, v.MAX_DWELL
        )
        return {k: x for k, x in out.items() if x is not None or k == "speed"}

    def pick(self, args: Any, mark: SourceMark, key_mark: SourceMark) -> Step | None:
        a = self.options(args, mark, "part", PICK_KEYS, ("part",))
        if a is None:
            return None
        part = self.value(a, "part", v.name, "pick.part")
        grip = self.value(a, "grip", v.name, "pick.grip")
        extra, common = self.gripping(a), self.common(a)
        return None if part is None else Pick(key_mark, part=part, grip=grip, **extra, **common)

    def place(self, args: Any, mark: SourceMark, key_mark: SourceMark) -> Step | None:
        if not isinstance(args, MarkedMap):
            self.p.add(
                mark, "place needs the part and where it goes: `- place: {part: PART, at: TARGET}`"
            )
            return None
        a = self.options(args, mark, None, PLACE_KEYS, ("part", "at"))
        if a is None:
            return None
        part = self.value(a, "part", v.name, "place.part")
        at = self.value(a, "at", v.name, "place.at")
        extra, common = self.gripping(a), self.common(a)
        if part is None or at is None:
            return None
        return Place(key_mark, part=part, at=at, **extra, **common)

    def wait(self, args: Any, mark: SourceMark, key_mark: SourceMark) -> Step | None:
        seconds = self.p.attempt(v.duration, args, mark, "wait", *v.WAIT)
        return None if seconds is None else Wait(key_mark, seconds=seconds, marks={"seconds": mark})

    def speed(self, args: Any, mark: SourceMark, key_mark: SourceMark) -> Step | None:
        joint, line, marks = v.speeds(args, mark, "speed", self.p)
        return SetSpeed(key_mark, joint_scale=joint, line_speed=line, marks=marks)

    def tool(self, args: Any, mark: SourceMark, key_mark: SourceMark) -> Step | None:
        tool = self.p.attempt(v.name, args, mark, "tool")
        return None if tool is None else SetTool(key_mark, tool=tool, marks={"tool": mark})

    def vacuum(self, args: Any, mark: SourceMark, key_mark: SourceMark) -> Step | None:
        a = self.options(args, mark, "tool", ("tool",))
        if a is None:
            return None
        return Vacuum(key_mark, on=self.keyword == "vacuum_on", **self.common(a))

    def calibrate(self, args: Any, mark: SourceMark, key_mark: SourceMark) -> Step | None:
        if isinstance(args, MarkedList) or not isinstance(args, (MarkedMap, str)):
            self.p.add(
                mark,
                "calibrate takes a stage name or {stage: STAGE, ...its options}, "
                f"found {type_name(args)}",
            )
            return None
        a = args if isinstance(args, MarkedMap) else _marked({"stage": args}, mark)
        if "stage" not in a:
            self.p.add(a.mark, "calibrate is missing required key 'stage'")
            return None
        stage = self.value(a, "stage", v.name, "calibrate.stage")
        target = self.value(a, "target_yield", v.target_yield, "calibrate.target_yield")
        if "target_yield" in a and target is None:
            return None
        options = {k: plain(x) for k, x in a.items() if k not in ("stage", "target_yield")}
        if any(not isinstance(k, str) for k in options):
            self.p.add(a.mark, "calibrate: option names must be names")
            return None
        bad = [
            problem
            for k, x in a.items()
            if k != "stage"
            for problem in plain_problems(x, a.value_marks[k], f"calibrate.{k}")
        ]
        for m, message in bad:
            self.p.add(m, message)
        if bad:
            return None
        return (
            None
            if stage is None
            else Calibrate(
                key_mark,
                stage=stage,
                options=options,
                marks=dict(a.value_marks),
                target_yield=target,
            )
        )


def _kind(doc: Any) -> str:
    """What a document that is not a mapping holds, without quoting it."""
    if doc is None:
        return "nothing"
    return "a list" if isinstance(doc, list) else f"a single {type(doc).__name__} value"


def _marked(d: dict[str, Any], mark: SourceMark) -> MarkedMap:
    """A MarkedMap built in code: every key and value at `mark`."""
    out = MarkedMap(d)
    out.mark = mark
    out.key_marks = dict.fromkeys(d, mark)
    out.value_marks = dict.fromkeys(d, mark)
    return out


def _without(m: MarkedMap, keys: set[str]) -> MarkedMap:
    """`m` without `keys` (keeping the marks)."""
    out = MarkedMap({k: x for k, x in m.items() if k not in keys})
    out.mark, out.key_marks, out.value_marks = m.mark, m.key_marks, m.value_marks
    return out
