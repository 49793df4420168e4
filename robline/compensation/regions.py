"""Pre-correcting goals with the regions' local error maps, as planned at one revision.

A target lies in a region when its frame's origin is inside the region's footprint (its
`size` [x, y] from the region frame's origin, `robline.geometry.footprint.in_footprint`). If that
region has a local error model in the snapshot (late binding: the model of the revision the
step is planned at), every goal of the target (approach, contact, retract) is commanded
where the model says the TRUE tool lands on the goal (`map_use.compensate_q`: the map
is evaluated at the command, on the arm branch it was made in, and its tilt term at the
height of the point that must land: the TCF, or in a pick or a place the part's origin,
which rests on the board where the map was measured). A target outside every
mapped region, a region without a model, a goal on another arm branch than the map's, or
a model this robline cannot read, is planned uncorrected with a note saying which. A map
older than the last change of its region's boards (a reference, feature or fixture under
the region moved at a later revision, e.g. by `rigid_body`) is still used, with a warning
in the note: it relates the robot to the features where they were, which is right when
the board was relocated through this map (it holds the board as it lay; the relocation
adds how it moved since: docs/calibration.md, Boards placed by hand) and wrong when the
board was moved by hand and not measured.
Straight lines join pre-corrected ends: the map is smooth over a few mm, so the line
between the commands is straight in the command space and within micrometres of straight
in the true one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robline.cell.snapshot import Snapshot
from robline.cell.spec import BASE
from robline.compensation.correct import compensate_q
from robline.compensation.model import LocalMap
from robline.errors import LocalMapError
from robline.geometry import inv
from robline.geometry.footprint import in_footprint
from robline.robot.error_jacobian import ErrorJacobian
from robline.robot.ik import Configuration


@dataclass(frozen=True)
class Compensation:
    """How a target's goals were pre-corrected: `region` the mapped region whose local
    error model was used (None: planned uncorrected, `note` says why), the model's
    revision, and delta = (dx, dy, dtheta) [m, m, rad] of the map at the goal (the
    command is the goal moved back by it, `robline.compensation.model`)."""

    target: str
    region: str | None
    revision: int | None = None
    delta: tuple[float, float, float] = (0.0, 0.0, 0.0)
    note: str = ""
    #: the target lies in a mapped region whose map cannot be used for it (another arm
    #: branch, a map of another robot): planned uncorrected, which a task must accept
    unusable: bool = False

    @property
    def corrected(self) -> bool:
        return self.region is not None


@dataclass(frozen=True)
class Region:
    """A region of the snapshot: T_region_m, its footprint [m], its map (None: unmapped)."""

    name: str
    T_region_m: np.ndarray
    size: tuple[float, float]
    map: LocalMap | None
    revision: int | None
    configuration: Configuration | None
    error: str = ""  # why a stored model cannot be used
    stale: str = ""  # a warning: the region's boards changed after the model


class Compensator:
    """The regions and maps of one snapshot (parsed once per model revision)."""

    def __init__(self, jacobian: ErrorJacobian | None = None) -> None:
        #: the robot's error Jacobian (None: kinematic maps cannot be used)
        self.jacobian = jacobian
        self._cache: dict[tuple[str, int], tuple[LocalMap | None, Configuration | None, str]] = {}
        self.regions: list[Region] = []
        self.revision: int | None = None

    def update(self, snap: Snapshot) -> None:
        """Read the regions (and parse new models) of `snap`."""
        if self.revision == snap.revision:
            return
        regions = []
        for name, rec in snap.frames.items():
            size = rec.attrs.get("size")
            if rec.kind != "region" or size is None or len(size) < 2:
                continue
            rev = snap.model_revision(name)
            lm, conf, err = None, None, ""
            if rev is not None:
                key = (name, rev)
                if key not in self._cache:
                    self._cache[key] = _parse(name, snap.region_model(name) or {}, self.jacobian)
                lm, conf, err = self._cache[key]
            regions.append(
                Region(
                    name,
                    inv(snap.resolve(BASE, name)),
                    (float(size[0]), float(size[1])),
                    lm,
                    rev,
                    conf,
                    err,
                    _stale(snap, name, rev),
                )
            )
        self.regions = regions
        self.revision = snap.revision

    def region_at(self, T_m_target: np.ndarray) -> Region | None:
        """The first region (frame order) whose footprint holds the target's origin."""
        for r in self.regions:
            if in_footprint(r.T_region_m @ T_m_target, r.size):
                return r
        return None

    def goal(
        self,
        target: str,
        T_m_target: np.ndarray | None,
        T_m_tcf: np.ndarray,
        T_e_tcf: np.ndarray,
        tool: str,
        q_goal: np.ndarray,
        configuration: Configuration,
        solve: Callable[[np.ndarray, Configuration], np.ndarray],
        height: float | None = None,
        lever: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray, Compensation]:
        """(command T_m_tcf [m], its joints, the record) of a goal of `target` (at
        `T_m_target`; None: not a target, never corrected). `q_goal`, `configuration`:
        the uncorrected IK; `solve(T, configuration)` the IK near it; `height` [m] of the
        point that must land (None: the TCF goal's; the map's tilt term depends on it) and
        `lever` [m] its depth below the flange (None: on the TCF's axis at `height`; the
        lean term depends on it)."""
        if T_m_target is None:
            return T_m_tcf, q_goal, Compensation(target, None, note="not a target")
        r = self.region_at(T_m_target)
        if r is None:
            return T_m_tcf, q_goal, Compensation(target, None, note="outside every region")
        if r.map is None:
            why = r.error or f"in {r.name} (not mapped)"
            unusable = bool(r.error)  # a model there that cannot be used
            return (
                T_m_tcf,
                q_goal,
                Compensation(target, None, r.revision, note=why, unusable=unusable),
            )
        if r.configuration is not None and not r.configuration.matches(configuration):
            return (
                T_m_tcf,
                q_goal,
                Compensation(
                    target,
                    None,
                    r.revision,
                    note=f"in {r.name} on arm branch {configuration}, mapped on {r.configuration}",
                    unusable=True,
                ),
            )
        T_cmd, q, delta = compensate_q(
            r.map,
            T_m_tcf,
            T_e_tcf,
            lambda T: solve(T, configuration),
            tool,
            q_goal=q_goal,
            height=height,
            lever=lever,
            jacobian=self.jacobian,
        )
        assert q is not None
        note = f"in {r.name}: {r.map.model} map of revision {r.revision}"
        return (
            T_cmd,
            q,
            Compensation(
                target,
                r.name,
                r.revision,
                (float(delta[0]), float(delta[1]), float(delta[2])),
                f"{note}; warning: {r.stale}" if r.stale else note,
            ),
        )


#: frames under a region whose change makes its map stale
BOARD_KINDS = ("reference", "feature", "fixture")


def _stale(snap: Snapshot, region: str, rev: int | None) -> str:
    """A warning if a board frame under `region` changed after its model (revision `rev`)."""
    if rev is None:
        return ""
    newer = []
    for name, rec in snap.frames.items():
        if rec.kind not in BOARD_KINDS or rec.revision <= rev:
            continue
        up = rec.parent
        while up is not None and up != region:
            up = snap.frames[up].parent
        if up == region:
            newer.append((rec.revision, name))
    if not newer:
        return ""
    last, name = max(newer)
    return (
        f"the model (revision {rev}) is older than the change of {name!r} at revision "
        f"{last}: it holds if the board was relocated through it (rigid_body), else remap "
        f"{region}"
    )


def _parse(
    region: str, model: dict, jacobian: ErrorJacobian | None
) -> tuple[LocalMap | None, Configuration | None, str]:
    """The map of a stored model and its arm branch, or why it cannot be used (a kinematic
    map needs the error Jacobian of the robot it was fitted for)."""
    try:
        lm = LocalMap.from_json(model, f"the model of region {region!r}")
    except LocalMapError as exc:
        return None, None, f"in {region}: {exc}"
    if lm.kinematic and (
        jacobian is None or lm.robot != jacobian.robot_name or len(lm.kinematic) != jacobian.n
    ):
        have = "no robot" if jacobian is None else f"robot {jacobian.robot_name!r}"
        why = (
            f"in {region}: a kinematic map of robot {lm.robot!r} "
            f"({len(lm.kinematic)} parameters), planned with {have}: remap the region"
        )
        return None, None, why
    conf = model.get("configuration")
    try:
        c = Configuration(**conf) if isinstance(conf, dict) else None
    except TypeError:
        return None, None, f"in {region}: the model's arm branch {conf!r} is not one"
    return lm, c, ""


def summary(targets: list[Compensation]) -> str:
    """'3 targets in mapped regions, 2 uncorrected (in a_region (not mapped): hole1, hole2)'."""
    seen: dict[str, Compensation] = {}
    for c in targets:
        seen.setdefault(c.target, c)
    done = [c for c in seen.values() if c.corrected]
    stale = sorted({c.note.split("warning: ", 1)[1] for c in done if "warning: " in c.note})
    why: dict[str, list[str]] = {}
    for c in seen.values():
        if not c.corrected:
            why.setdefault(c.note, []).append(c.target)
    left = sum(len(v) for v in why.values())
    out = f"{len(done)} targets in mapped regions, {left} uncorrected"
    if why:
        out += (
            " ("
            + "; ".join(
                f"{note}: {', '.join(names[:6])}" + (" ..." if len(names) > 6 else "")
                for note, names in why.items()
            )
            + ")"
        )
    return out + "".join(f"; warning: {w}" for w in stale)


__all__ = ["Compensator", "Region", "summary"]
