"""UsdGeom.PointInstancer arrays as numpy, one usd-core call per array and time.

An instancer places instance ``i`` with ``scale @ rotate @ translate`` (row vectors):
``scales[i]`` (float3), the quaternion ``orientations[i]`` (quath) or
``orientationsf[i]`` (quatf), ``positions[i]`` (point3f), relative to the instancer's
own world transform; ``protoIndices[i]`` picks the prototype among the targets of the
``prototypes`` relationship.  usd-core does not normalize the quaternions: ``(0, 2,
0, 0)`` evaluates to ``diag(1, -7, -7)``.

Arrays are read at a time with ``np.asarray(attribute.Get(time))``: usd-core hands
the array's memory over without a per-element conversion (for usdc files, the memory
mapped file itself), so a read costs next to nothing until the values are used.
Quaternions come as ``(x, y, z, w)`` per row in that memory, as in ``Vt.QuathArray``.

Which orientation array usd-core uses (measured with usd-core 26.11):
``orientationsf`` when it has an authored value and its value at the earliest time is
not empty, else ``orientations``; at a time where the chosen array has no value the
instances are not rotated.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from pxr import Usd, UsdGeom

from usd_xform.read.opening import captured_diagnostics

__all__ = ["InstancerData", "InstancerSample", "ORIENTATION_PRECISION", "TRANSFORM_ARRAYS", "read_instancers"]

#: The per-instance arrays that place instances, with the column count of each row.
TRANSFORM_ARRAYS = {"positions": 3, "orientations": 4, "orientationsf": 4, "scales": 3}
#: Per-instance arrays whose length must match ``protoIndices`` besides those
#: (usd-core warns and computes no or wrong transforms otherwise).
_OTHER_ARRAYS = ("ids", "velocities", "accelerations", "angularVelocities")
#: Precision of each orientation array's components.
ORIENTATION_PRECISION = {"orientations": "half", "orientationsf": "float"}

_DEFAULT = Usd.TimeCode.Default()


@dataclass
class InstancerSample:
    """An instancer's arrays at one time (time None: the default values).

    Attributes
    ----------
    time : float or None
    arrays : dict of str to ndarray
        The authored, non-empty transform arrays at this time, as usd-core holds them
        (no copy): ``positions`` (K, 3) float32, ``orientations`` (K, 4) float16 or
        ``orientationsf`` (K, 4) float32 (only the one usd-core uses), each row
        ``(x, y, z, w)``, ``scales`` (K, 3) float32, and ``protoIndices`` (K,) int.
    lengths : dict of str to int
        Entries of every per-instance array with a value at this time (those above,
        plus ``ids``, ``velocities``, ``accelerations``, ``angularVelocities``).
    """

    time: float | None
    arrays: dict[str, np.ndarray]
    lengths: dict[str, int]

    @property
    def count(self) -> int:
        """Instances at this time: ``len(protoIndices)`` (usd-core's count)."""
        return self.lengths.get("protoIndices", 0)

    @property
    def orientation_attr(self) -> str | None:
        """``orientations`` or ``orientationsf`` (the one in :attr:`arrays`), or None."""
        return next((name for name in ORIENTATION_PRECISION if name in self.arrays), None)


@dataclass
class InstancerData:
    """One PointInstancer's attributes and where they are authored.

    Attributes
    ----------
    path : str
    prim : Usd.Prim
    prototypes : list of str
        Target paths of ``prototypes``, in order (protoIndices index them).
    missing_prototypes : list of int
        Positions in ``prototypes`` of the targets with no prim on the stage.
    orientation_attr : str
        ``orientationsf`` where usd-core uses it, else ``orientations``.
    array_times : dict of str to ndarray
        Per array name, its authored time samples (sorted float64).
    array_defaults : dict of str to bool
        Per array name, whether it has an authored default value.
    """

    path: str
    prim: Usd.Prim = field(repr=False)
    prototypes: list[str]
    missing_prototypes: list[int]
    orientation_attr: str
    array_times: dict[str, np.ndarray]
    array_defaults: dict[str, bool]

    def times_of(self, names: Iterable[str]) -> list[float | None]:
        """The times to check for arrays ``names``: None (the default value) when one of
        them has an authored default, then the sorted union of their time samples."""
        names = [n for n in names if n in self.array_times]
        default = [None] if any(self.array_defaults[n] for n in names) else []
        samples = np.unique(np.concatenate([np.zeros(0), *(self.array_times[n] for n in names)]))
        return default + samples.tolist()

    @property
    def times(self) -> list[float | None]:
        """Every time any per-instance array is authored (:meth:`times_of` all)."""
        return self.times_of(self.array_times)

    def sample(self, time: float | None) -> InstancerSample:
        """The arrays at ``time`` (None: the default values): see :class:`InstancerSample`."""
        code = _DEFAULT if time is None else Usd.TimeCode(time)
        arrays: dict[str, np.ndarray] = {}
        lengths: dict[str, int] = {}
        with captured_diagnostics():
            for name in self.array_times:
                value = self.prim.GetAttribute(name).Get(code)
                if value is None:
                    continue
                if name in ("orientations", "orientationsf") and name != self.orientation_attr:
                    continue  # usd-core ignores it
                lengths[name] = len(value)
                if not len(value) or (name not in TRANSFORM_ARRAYS and name != "protoIndices"):
                    continue
                array = np.asarray(value)
                width = TRANSFORM_ARRAYS.get(name)
                if (array.shape[1:] == (width,)) if width else array.ndim == 1:
                    arrays[name] = array  # another value type than the schema's: not read by usd-core
        return InstancerSample(time, arrays, lengths)


def read_instancers(stage: Usd.Stage, prims: Iterable[Usd.Prim]) -> list[InstancerData]:
    """The PointInstancers among ``prims`` (``StageXforms.instancer_prims``), in order.

    Only attribute metadata is read here (time samples, which values are authored,
    prototype targets): array values are read per time by :meth:`InstancerData.sample`.
    """
    found = []
    with captured_diagnostics():
        for prim in prims:
            arrays: dict[str, np.ndarray] = {}
            defaults: dict[str, bool] = {}
            for name in (*TRANSFORM_ARRAYS, "protoIndices", *_OTHER_ARRAYS):
                attr = prim.GetAttribute(name)
                if not attr or not attr.HasAuthoredValue():
                    continue
                arrays[name] = np.asarray(attr.GetTimeSamples(), dtype=np.float64)
                # what attr.Get(default) is not None says, without reading the array
                defaults[name] = attr.GetResolveInfo(_DEFAULT).GetSource() == Usd.ResolveInfoSourceDefault
            floats = prim.GetAttribute("orientationsf")
            earliest = floats.Get(Usd.TimeCode.EarliestTime()) if "orientationsf" in arrays else None
            targets = [str(p) for p in UsdGeom.PointInstancer(prim).GetPrototypesRel().GetTargets()]
            found.append(InstancerData(
                path=prim.GetPath().pathString,
                prim=prim,
                prototypes=targets,
                missing_prototypes=[k for k, target in enumerate(targets) if not stage.GetPrimAtPath(target)],
                orientation_attr="orientationsf" if earliest is not None and len(earliest) else "orientations",
                array_times=arrays,
                array_defaults=defaults,
            ))
    return found
