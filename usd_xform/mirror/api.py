"""Mirror left/right joints of a file: options, report, and the two entry points.

:func:`measure_stage` pairs the rigs of a stage, finds the plane and measures every
convention without writing anything (what ``--mode auto`` and the
``asymmetric-pair`` check read); :func:`mirror_file` does that and writes the
mirrored rigs through an :class:`usd_xform.edits.EditSession`.

A *rig* is a UsdSkel skeleton (mirrored in skeleton space) or an Xform hierarchy
(every Xformable below ``root``, mirrored in the root's space; world space without
a root).  Without ``skeleton`` or ``root``, every skeleton of the stage that has
left/right pairs is mirrored, or the stage's Xform hierarchy when it has no
skeleton.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, TypeAdapter

from usd_xform.conventions import MirrorMode, Plane
from usd_xform.errors import TargetError, UsageError
from usd_xform.mirror.convention import (
    ANGLE_TOLERANCE_DEG,
    MIN_FIT_FRACTION,
    ModeFit,
    choose_mode,
    fit_modes,
    frame_angles,
)
from usd_xform.mirror.naming import patterns_for
from usd_xform.mirror.pairing import POSITION_TOLERANCE, Pairing, find_pairs
from usd_xform.mirror.shapes import Symmetries, rig_symmetries
from usd_xform.mirror.skel import mirror_skeleton, skel_space_reference, write_skeleton
from usd_xform.mirror.xform import RowPaths, XformRig, measured_spaces, mirror_xforms, xform_rig


class MirrorOptions(BaseModel):
    """How to mirror (the ``usd-xform mirror`` flags, the service's request)."""

    plane: Literal["yz", "xz", "xy", "auto"] = Field(
        default="auto", description="mirror plane (yz: normal X), or auto: fitted to the pairs"
    )
    offset: float | None = Field(
        default=None, description="plane position along its normal; default 0, or fitted with plane auto"
    )
    mode: Literal["behavior", "orientation", "symmetric", "reflection", "auto"] = Field(
        default="auto", description="mirror convention, or auto: the one the rig's pairs follow"
    )
    source: Literal["left", "right"] = Field(default="left", description="the side copied to the other (--from)")
    swap: bool = Field(default=False, description="exchange both sides (flip a pose) instead of copying one")
    skeleton: str | None = Field(default=None, description="mirror only this UsdSkel Skeleton prim")
    root: str | None = Field(default=None, description="mirror the Xform hierarchy below this prim, in its space")
    pair_patterns: list[str] = Field(
        default_factory=list, description="extra LEFT=RIGHT tokens or built-in pattern names, tried first"
    )
    builtin_patterns: bool = Field(default=True, description="also use the built-in naming conventions")
    geometric: bool = Field(default=True, description="pair what names leave out by mirrored position")
    position_tolerance: float = Field(
        default=POSITION_TOLERANCE, gt=0, description="geometric pairing tolerance, fraction of the rig size"
    )
    angle_tolerance: float = Field(
        default=ANGLE_TOLERANCE_DEG, gt=0, description="degrees within which a pair follows a mode"
    )
    min_fit_fraction: float = Field(
        default=MIN_FIT_FRACTION, gt=0, le=1, description="fraction of pairs a mode must fit for auto"
    )
    ops: Literal["preserve", "common", "matrix"] = Field(
        default="preserve", description="how Xform prims' op stacks are authored"
    )
    time: float | None = Field(default=None, description="time at which Xform rigs are measured (default value)")


class PairReport(BaseModel):
    """One pair: who, how it was found, how far from a mirror image, what changed.

    ``position_error`` and ``angle_error`` are measured before mirroring
    (``|reflect(left) - right|`` and degrees between the mirrored left frame and the
    right frame under the chosen mode); ``moved`` and ``rotated`` are the change made
    to the target joint (to both with ``swap``), in the rig's space.
    ``left_position`` / ``right_position`` are the two positions (row 3 of their
    matrices) in the rig's space, before mirroring.
    """

    left: str
    right: str
    method: str
    position_error: float
    angle_error: float | None = None
    moved: float | None = None
    rotated: float | None = None
    left_position: list[float] | None = None
    right_position: list[float] | None = None


#: Validates a rig's pair reports in one call (a skeleton may have thousands).
_PAIR_REPORTS = TypeAdapter(list[PairReport])


class UnpairedReport(BaseModel):
    path: str
    reason: str


class PlaneReport(BaseModel):
    plane: str
    offset: float
    fitted: bool
    residual: float = Field(description="largest |reflect(left) - right| over the pairs")
    rms: float
    rig_size: float


class ModeFitReport(BaseModel):
    mode: str
    within: int = Field(description="pairs that follow the mode (their shape's symmetries allowed for)")
    pairs: int = Field(description="pairs that vote: all but the inherited ones")
    max_angle: float | None
    median_angle: float | None
    other_handedness: int
    inherited: int = Field(default=0, description="pairs off only as their parent pair is (their locals mirror): "
                                                  "counted with that pair, not again")


class ModeReport(BaseModel):
    mode: str | None
    auto: bool
    tolerance: float
    fits: list[ModeFitReport]


class AnimationReport(BaseModel):
    path: str
    samples: int = Field(description="time samples written")
    joints: int = Field(description="animated target joints rewritten")
    not_animated: list[str] = Field(default_factory=list, description="targets the animation does not drive")
    residual: float = Field(description="largest part of the mirrored pose UsdSkel's TRS cannot hold (shear)")


class RigReport(BaseModel):
    """One mirrored (or measured) rig."""

    kind: Literal["skeleton", "xform"]
    path: str
    space: str
    plane: PlaneReport
    mode: ModeReport
    direction: str
    pairs: list[PairReport]
    center: list[str]
    unpaired: list[UnpairedReport]
    animation: AnimationReport | None = None
    written: list[str] = Field(default_factory=list, description="attributes or prims authored")
    residual: float | None = Field(
        default=None, description="Xforms: largest difference between usd-core's evaluation of an authored stack and its target"
    )
    notes: list[str] = Field(default_factory=list, description="op stacks that changed shape, and why; other remarks")


class SkippedRig(BaseModel):
    path: str
    reason: str


class MirrorReport(BaseModel):
    """The result of :func:`mirror_file` (or :func:`measure_file` with ``output`` None)."""

    file: str
    output: str | None = None
    edit_mode: str | None = None
    rigs: list[RigReport] = Field(default_factory=list)
    skipped: list[SkippedRig] = Field(default_factory=list)


@dataclass
class Rig:
    """One rig to mirror, with its matrices in its mirroring space."""

    kind: str
    path: str
    names: list  # what pairing reads (joint paths / prim paths below the root; a RowPaths for Xforms)
    labels: list  # what reports show (joint paths / absolute prim paths; a RowPaths for Xforms)
    parent_index: np.ndarray
    matrices: np.ndarray  # (N, 4, 4) skeleton space / root space
    skel: object = None  # usd_xform.read.SkeletonData for a skeleton
    xrig: XformRig | None = None  # for an Xform hierarchy
    xforms: object = None  # the usd_xform.read.StageXforms that ``xrig`` indexes


@dataclass
class RigMeasure:
    """A rig's pairs, plane and per-mode fits (no edits)."""

    rig: Rig
    pairing: Pairing
    fits: list  # list of ModeFit, best first
    symmetries: Symmetries | None = None  # per pair, its gprims' shape symmetry (Xform rigs)

    @property
    def lefts(self) -> np.ndarray:
        return self.pairing.pairs.left.copy()

    @property
    def rights(self) -> np.ndarray:
        return self.pairing.pairs.right.copy()

    def fit_of(self, mode: MirrorMode) -> ModeFit:
        return next(f for f in self.fits if f.mode is MirrorMode(mode))

    def chosen(self, options: MirrorOptions) -> MirrorMode:
        """The mode to use: the given one, or ``auto``'s pick (raises UsageError)."""
        if options.mode != "auto":
            return MirrorMode(options.mode)
        return choose_mode(self.fits, options.min_fit_fraction, where=self.rig.path)


def find_rigs(stage, options: MirrorOptions, xforms=None, skeletons=None) -> list[Rig]:
    """The rigs ``options`` select on ``stage``.

    ``xforms`` / ``skeletons`` are what :func:`usd_xform.read.read_stage` and
    :func:`usd_xform.read.read_skeletons` return for the stage (read here if not given).

    Raises
    ------
    UsageError
        Both ``skeleton`` and ``root`` given.
    TargetError
        ``skeleton`` is not a Skeleton of the stage; ``root`` has no Xformables.
    """
    from usd_xform.read import read_skeletons, read_stage

    if options.skeleton and options.root:
        raise UsageError("give --skeleton or --root, not both")
    if skeletons is None and not options.root:
        skeletons = read_skeletons(stage)
    if options.skeleton:
        chosen = [s for s in skeletons if s.path == options.skeleton.rstrip("/")]
        if not chosen:
            known = ", ".join(s.path for s in skeletons) or "none"
            raise TargetError(f"--skeleton {options.skeleton}: not a Skeleton of the stage (skeletons: {known})")
        skeletons = chosen
    if skeletons and not options.root:
        return [
            Rig("skeleton", s.path, list(s.joints), list(s.joints), np.asarray(s.parent_index), skel_space_reference(s), skel=s)
            for s in skeletons
        ]
    xforms = xforms if xforms is not None else read_stage(stage)
    xrig = xform_rig(xforms, options.root)
    spaces = measured_spaces(xforms, xrig, options.time)
    labels = RowPaths(xforms.paths, xrig.rows)
    return [Rig("xform", xrig.root, xrig.names, labels, xrig.parent_index, spaces, xrig=xrig, xforms=xforms)]


def _validate(rig: Rig) -> None:
    """Refuse rigs the math cannot work on: a parent listed after its child (an invalid
    UsdSkel topology) or non-finite matrices."""
    parents = np.asarray(rig.parent_index)
    bad = np.flatnonzero(parents >= np.arange(len(parents)))
    if len(bad):
        raise UsageError(f"{rig.path}: invalid joint order: {rig.labels[bad[0]]} is listed before its parent")
    chunks = range(0, len(rig.matrices), _FINITE_CHUNK)  # bounded temporaries on a million-prim rig
    broken = np.flatnonzero(np.concatenate([np.zeros(0, dtype=bool), *(
        ~np.isfinite(rig.matrices[k:k + _FINITE_CHUNK]).all(axis=(1, 2)) for k in chunks)]))
    if len(broken):
        raise UsageError(f"{rig.path}: non-finite transform on {rig.labels[broken[0]]} ({len(broken)} joints)")


#: Matrices per finiteness test in :func:`_validate`.
_FINITE_CHUNK = 1 << 16


def measure_rig(rig: Rig, options: MirrorOptions) -> RigMeasure:
    """Pair ``rig``, find its plane, measure every mode (allowing for the pairs' shape
    symmetries and inherited offsets, :mod:`usd_xform.mirror.convention`).

    Raises
    ------
    UsageError
        Nothing pairs, the joint order is invalid, or a transform is not finite.
    """
    _validate(rig)
    patterns = patterns_for(options.pair_patterns, options.builtin_patterns)
    pairing = find_pairs(
        rig.names,
        rig.parent_index,
        rig.matrices,
        patterns,
        plane=options.plane,
        offset=options.offset,
        position_tolerance=options.position_tolerance,
        geometric=options.geometric,
        where=rig.path,
    )
    pairs = pairing.pairs
    symmetries = None
    if rig.kind == "xform":
        rows = rig.xrig.rows
        symmetries = rig_symmetries(rig.xforms.prims, rig.xforms.shape_rows, rows[pairs.left], rows[pairs.right])
    fits = fit_modes(rig.matrices, rig.matrices, pairing.plane.plane, pairing.plane.offset, options.angle_tolerance,
                     rows=(pairs.left, pairs.right), symmetries=symmetries, parent_index=rig.parent_index)
    return RigMeasure(rig, pairing, fits, symmetries)


def measure_stage(stage, options: MirrorOptions | None = None, xforms=None, skeletons=None):
    """Measure every selected rig of ``stage`` without editing it.

    Returns
    -------
    measures : list of RigMeasure
    skipped : list of SkippedRig
        Rigs where nothing paired (with the reason).
    """
    options = options or MirrorOptions()
    measures, skipped = [], []
    for rig in find_rigs(stage, options, xforms, skeletons):
        try:
            measures.append(measure_rig(rig, options))
        except UsageError as exc:
            skipped.append(SkippedRig(path=rig.path, reason=str(exc)))
    return measures, skipped


def _direction(measure: RigMeasure, options: MirrorOptions) -> tuple[np.ndarray, np.ndarray, str]:
    lefts, rights = measure.lefts, measure.rights
    if options.swap:
        return np.concatenate([lefts, rights]), np.concatenate([rights, lefts]), "swap"
    if options.source == "right":
        return rights, lefts, "right -> left"
    return lefts, rights, "left -> right"


def _mode_report(measure: RigMeasure, mode: MirrorMode | None, options: MirrorOptions) -> ModeReport:
    def value(x: float) -> float | None:
        return None if x is None or not np.isfinite(x) else float(x)

    return ModeReport(
        mode=mode.value if mode is not None else None,
        auto=options.mode == "auto",
        tolerance=options.angle_tolerance,
        fits=[
            ModeFitReport(
                mode=f.mode.value,
                within=f.count,
                pairs=f.voters,
                max_angle=value(f.max) if f.voters else None,
                median_angle=value(f.median) if f.voters else None,
                other_handedness=int(f.mismatch.sum()),
                inherited=len(f.angles) - f.voters,
            )
            for f in measure.fits
        ],
    )


def _pair_reports(measure: RigMeasure, mode: MirrorMode | None, changes: tuple[list, list] | None = None) -> list:
    """The rig's :class:`PairReport` list (validated in one call); ``changes`` are the
    pairs' ``moved`` and ``rotated`` (None where not filled in)."""
    rig, pairing = measure.rig, measure.pairing
    fit = measure.fit_of(mode) if mode is not None else None
    lefts, rights = measure.lefts, measure.rights
    angles = [None] * len(lefts) if fit is None else _finite_or_none(np.asarray(fit.angles, dtype=np.float64))
    left_positions, right_positions = rig.matrices[lefts, 3, :3].tolist(), rig.matrices[rights, 3, :3].tolist()
    moved, rotated = changes or ([None] * len(lefts), [None] * len(lefts))
    labels = rig.labels
    return _PAIR_REPORTS.validate_python([
        {"left": labels[p.left], "right": labels[p.right], "method": p.method, "position_error": p.position_error,
         "angle_error": angle, "moved": m, "rotated": r, "left_position": left, "right_position": right}
        for p, angle, m, r, left, right in zip(pairing.pairs, angles, moved, rotated, left_positions, right_positions)
    ])


def rig_report(measure: RigMeasure, mode: MirrorMode | None, options: MirrorOptions, direction: str = "") -> RigReport:
    """The report of a measured rig (no changes filled in)."""
    return _rig_report(measure, mode, options, direction, _pair_reports(measure, mode))


def _rig_report(measure: RigMeasure, mode: MirrorMode | None, options: MirrorOptions, direction: str,
                pairs: list) -> RigReport:
    rig, pairing = measure.rig, measure.pairing
    plane = pairing.plane
    return RigReport(
        kind=rig.kind,
        path=rig.path,
        space="skeleton" if rig.kind == "skeleton" else ("world" if rig.path == "/" else rig.path),
        plane=PlaneReport(
            plane=plane.plane.value,
            offset=plane.offset,
            fitted=pairing.fitted,
            residual=plane.residual,
            rms=plane.rms,
            rig_size=pairing.size,
        ),
        mode=_mode_report(measure, mode, options),
        direction=direction,
        pairs=pairs,
        center=[rig.labels[i] for i in pairing.center],
        unpaired=[
            UnpairedReport(path=rig.labels[i], reason="no partner by name or mirrored position")
            for i in pairing.unpaired
        ],
    )


def _finite_or_none(values: np.ndarray) -> list:
    """``values`` (K,) as a list of floats, None where not finite."""
    return [v if finite else None for v, finite in zip(values.tolist(), np.isfinite(values).tolist())]


def _changes(before: np.ndarray, after: np.ndarray, targets: np.ndarray, measure: RigMeasure,
             pair_angles: np.ndarray | None = None) -> tuple[list, list]:
    """``moved`` / ``rotated`` per pair (None where no joint of the pair is a target)
    from the targets' space matrices: the largest change of its joints that are
    targets (rotated: of the finite angles, None if none is).

    ``pair_angles`` (P,), when given, are the pairs' rotations already measured: where
    every target's ``before`` is its row of the rig's matrices and its ``after`` their
    mirror image, the angle of each target of a pair is the fit's angle of the pair
    (mirroring is its own inverse and keeps angles), so ``before`` and ``after`` are
    not orthonormalised again."""
    moved = np.linalg.norm(after[:, 3, :3] - before[:, 3, :3], axis=-1)
    slot = np.full(len(measure.rig.labels), -1, dtype=np.int64)  # joint -> its row of the targets
    slot[np.asarray(targets, dtype=np.int64)] = np.arange(len(targets))
    rows = np.stack([slot[measure.rights], slot[measure.lefts]])  # (2, P)
    hit = rows >= 0
    pair_moved = np.where(hit, moved[np.maximum(rows, 0)], -np.inf).max(axis=0)
    if pair_angles is None:
        rotated, _ = frame_angles(before, after)
        angles = np.where(hit, rotated[np.maximum(rows, 0)], np.nan)
    else:
        angles = np.where(hit, np.asarray(pair_angles, dtype=np.float64), np.nan)
    finite = np.isfinite(angles)
    pair_rotated = np.where(finite, angles, -np.inf).max(axis=0)
    pair_rotated[~finite.any(axis=0)] = np.nan
    any_hit = hit.any(axis=0)
    moved_list = [m if h else None for m, h in zip(pair_moved.tolist(), any_hit.tolist())]
    rotated_list = [r if h else None for r, h in zip(_finite_or_none(pair_rotated), any_hit.tolist())]
    return moved_list, rotated_list


def _apply_skeleton(stage, measure: RigMeasure, mode: MirrorMode, sources, targets,
                    report: RigReport) -> tuple[list, list]:
    """Mirror and write a skeleton, fill ``report`` in but its pairs; returns the pairs'
    changes (:func:`_changes`)."""
    skel = measure.rig.skel
    plane = measure.pairing.plane
    result = mirror_skeleton(skel, sources, targets, plane.plane, mode, plane.offset)
    samples = write_skeleton(stage, skel, result)
    if result.bind is not None:
        report.written.append(f"{skel.path}.bindTransforms")
        before, after = np.asarray(skel.bind)[targets], result.bind[targets]
    else:
        before, after = result.rest_space_before[targets], result.rest_space_after[targets]
    if result.rest is not None:
        report.written.append(f"{skel.path}.restTransforms")
    # the targets' before are their rows of the rig's matrices (skel_space_reference), their after the mirror of
    # their sources' rows: the chosen mode's fit measured those angles
    changes = _changes(before, after, targets, measure, measure.fit_of(mode).angles)
    if result.animation is not None:
        anim = result.animation
        if anim.residual > 1e-9:
            report.notes.append(
                f"{skel.animation.path}: the mirrored pose has shear that translations/rotations/scales "
                f"cannot hold (largest matrix difference {anim.residual:.3g})"
            )
        report.animation = AnimationReport(
            path=skel.animation.path,
            samples=samples,
            joints=len(anim.written),
            not_animated=[skel.joints[j] for j in anim.not_animated],
            residual=anim.residual,
        )
        if anim.written:
            report.written.append(f"{skel.animation.path}.translations/rotations/scales")
    return changes


def _apply_xform(stage, measure: RigMeasure, mode: MirrorMode, sources, targets, report, options) -> tuple[list, list]:
    """Mirror and write an Xform rig, fill ``report`` in but its pairs; returns the
    pairs' changes (:func:`_changes`)."""
    plane = measure.pairing.plane
    rig = measure.rig
    result = mirror_xforms(stage, rig.xforms, rig.xrig, sources, targets, plane.plane, mode, plane.offset, options.ops, options.time)
    changes = _changes(result.before, result.after, targets, measure)
    report.written.extend(measure.rig.labels[t] for t in targets)
    report.residual = max((r.residual for per_target in result.results for r in per_target), default=0.0)
    for target, per_target in zip(targets, result.results):
        label = measure.rig.labels[target]
        fallbacks: dict[str, set] = {}
        for r in per_target:
            if r.fallback:
                kept = len([op for op in r.ops if op != "!resetXformStack!"]) > 1
                how = f"{r.ops[-1]} added after its ops" if kept else "written as one xformOp:transform"
                fallbacks.setdefault(how, set()).add(r.fallback)
        for how, reasons in sorted(fallbacks.items()):
            report.notes.append(f"{label}: {how} ({'; '.join(sorted(reasons))})")
        report.notes.extend(sorted({f"{label}: {note}" for r in per_target for note in r.notes}))
    return changes


def measure_file(input_path, options: MirrorOptions | None = None) -> MirrorReport:
    """What :func:`mirror_file` would find and do, without writing: pairs, plane,
    every mode's fit (``mode`` is auto's pick, or None when nothing fits)."""
    from usd_xform.read import open_stage

    options = options or MirrorOptions()
    stage = open_stage(str(input_path))
    measures, skipped = measure_stage(stage, options)
    report = MirrorReport(file=str(input_path), skipped=skipped)
    for measure in measures:
        try:
            mode = measure.chosen(options)
        except UsageError:
            mode = None
        report.rigs.append(rig_report(measure, mode, options, _direction(measure, options)[2]))
    return report


def mirror_file(input_path, options: MirrorOptions | None = None, output=None, mode: str = "output") -> MirrorReport:
    """Mirror the rigs of ``input_path`` and write the result.

    Parameters
    ----------
    input_path : path-like
    options : MirrorOptions
    output : path-like or None
        Destination for ``output`` and ``overlay`` modes.
    mode : {"output", "overlay", "in_place"}
        See :class:`usd_xform.edits.EditSession`.

    Returns
    -------
    MirrorReport

    Raises
    ------
    UsageError
        ``mode auto`` with no fitting convention (the message lists each mode's fit),
        nothing paired, or contradictory options.
    TargetError, InputError, OutputError
        Bad ``skeleton``/``root``, unreadable input, unwritable output.  Nothing is
        written in any of these cases.
    """
    from usd_xform.edits import EditSession

    options = options or MirrorOptions()
    session = EditSession.open(input_path, mode, output)
    stage = session.stage
    measures, skipped = measure_stage(stage, options)
    if not measures:
        why = "; ".join(s.reason for s in skipped) or "no rig found"
        raise UsageError(f"{input_path}: nothing to mirror ({why})")
    plans = [(m, m.chosen(options)) for m in measures]  # every refusal before any edit
    report = MirrorReport(file=str(input_path), edit_mode=session.mode.value, skipped=skipped)
    for measure, chosen in plans:
        sources, targets, direction = _direction(measure, options)
        rig_rep = _rig_report(measure, chosen, options, direction, pairs=[])
        if measure.rig.kind == "skeleton":
            changes = _apply_skeleton(stage, measure, chosen, sources, targets, rig_rep)
        else:
            changes = _apply_xform(stage, measure, chosen, sources, targets, rig_rep, options)
        rig_rep.pairs = _pair_reports(measure, chosen, changes)  # once, with the changes
        report.rigs.append(rig_rep)
    report.output = str(session.save())
    return report
