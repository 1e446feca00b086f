"""Write one attribute value on the edit target without disturbing any other time:
:func:`set_value`.

usd-core resolves an attribute layer by layer, strongest first, and the first layer
with an opinion answers for *every* time: its time samples if it has any, else its
default.  So on a layer above the one holding an attribute's samples (an overlay, or
a root layer over a sublayer or reference that defines the prim):

* one time sample written there hides every sample of the weaker layers (every
  other frame takes the new value);
* a default value written there hides them too (while in the layer that holds the
  samples, a default stays hidden by them).

And on any layer, a static attribute (default only) given its first sample takes
that sample's value at every time.  :func:`set_value` writes so that none of these
happen: every time it is not asked to change evaluates as before.  Every writer of
transforms (:func:`usd_xform.edits.author_local`, mirror, ``check --fix``) goes
through it.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from pxr import Usd

__all__ = ["set_value", "times_array"]


def times_array(times: Iterable[float]) -> np.ndarray:
    """``times`` (any iterable of numbers) as a float64 array, shape (T,)."""
    return np.asarray(times if isinstance(times, (np.ndarray, list, tuple)) else list(times), dtype=np.float64)


def _time_code(time: float | None) -> Usd.TimeCode:
    return Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)


def _edit_layer_samples(attr: Usd.Attribute) -> int:
    """Number of time samples the edit target's layer holds for ``attr``."""
    target = attr.GetStage().GetEditTarget()
    layer = target.GetLayer()
    path = target.MapToSpecPath(attr.GetPath())
    return layer.GetNumTimeSamplesForPath(path)


def set_value(attr: Usd.Attribute, value, time: float | None = None, times: Iterable[float] = (),
              fallback=None) -> None:
    """Set ``attr`` to ``value`` at ``time`` on the stage's edit target, keeping the
    composed value at every other time.

    Parameters
    ----------
    attr : Usd.Attribute
        On a stage whose edit target receives the edit.
    value :
        A value of the attribute's type (Gf / Vt / Python).
    time : float, optional
        Time code of the sample to write; None writes the default value.
    times : iterable of float
        The other times the caller will write in this batch (and any time whose
        current value must survive those writes).  Before the first sample of a
        batch, each of them that the attribute has no sample at is keyed with the
        value it evaluates to now, so that no written sample stands in for it and
        later writes at neighbouring times do not change it by interpolation.
    fallback : optional
        The value the attribute evaluates to when it has none (e.g. an xformOp's
        identity), keyed at ``times`` for an attribute without a value.

    Notes
    -----
    When the edit layer holds no samples for the attribute but the composed attribute
    has some (from weaker layers), they are first copied into the edit layer (values
    read before anything is written), so the edit layer's track is complete: a sample
    written there, or a default (which samples still hide), changes only what was
    asked.  Evaluation is unchanged wherever nothing was asked; extra samples hold
    the value the attribute had there (for a linear, held or slerped track, adding a
    sample at the value it evaluates to leaves its evaluation everywhere unchanged).
    """
    composed = attr.GetTimeSamples()
    pin = bool(composed) and not _edit_layer_samples(attr)
    pinned = [(t, attr.Get(Usd.TimeCode(t))) for t in composed] if pin else []
    keys = []
    times = times_array(times)
    if time is not None and len(times):
        missing = np.setdiff1d(times, np.asarray(composed, dtype=np.float64))
        for t in missing[missing != time].tolist():
            current = attr.Get(Usd.TimeCode(t))
            current = fallback if current is None else current
            if current is not None:
                keys.append((t, current))
    for t, current in pinned + keys:
        attr.Set(current, Usd.TimeCode(t))
    attr.Set(value, _time_code(time))
