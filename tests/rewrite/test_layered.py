"""rewrite_file over layers and time: an overlay keeps every sample it does not rewrite,
a prim written at several times keeps each time's value until written, and the input's
layer (shared with other stages of the process) is never edited, even by a failed run."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Sdf, Usd

from tests.rewrite.scenes import animated_scene, rigid, sheared_scene, world, worlds
from usd_xform.check import CheckOptions, check_file
from usd_xform.errors import TargetError
from usd_xform.rewrite import rewrite_file

TOL = 1e-9


def test_overlay_keeps_the_samples_it_does_not_rewrite(tmp_path):
    stage = animated_scene(tmp_path / "a.usda")
    before = {t: worlds(stage, t) for t in (0.0, 20.0)}
    target = rigid(np.random.default_rng(2))
    spec = {"targets": [{"prim": "/Root/Arm", "world": target.tolist()}], "time": 5}
    rewrite_file(tmp_path / "a.usda", spec, output=tmp_path / "fix.usda", mode="overlay")
    result = Usd.Stage.Open(str(tmp_path / "fix.usda"))
    assert np.max(np.abs(world(result, "/Root/Arm", 5.0) - target)) <= TOL
    for t, old in before.items():  # the arm's own samples
        after = worlds(result, t)
        for path in old:
            np.testing.assert_allclose(after[path], old[path], atol=1e-12, err_msg=f"{path} at {t}")


@pytest.mark.parametrize("mode", ["output", "overlay"])
@pytest.mark.parametrize("keep_children", [False, True])
def test_a_static_prim_targeted_at_several_times(tmp_path, mode, keep_children):
    """Two targets on one static prim: the first asks for its current world at 3 (no
    change), the second for a new world at 1 and 2.  Each time must get its own."""
    stage = animated_scene(tmp_path / "a.usda")
    old = world(stage, "/Other")
    hand = {t: world(stage, "/Root/Arm/Hand", t) for t in (25.0, 28.0, 30.0)}
    new = rigid(np.random.default_rng(7))
    spec = {"targets": [{"prim": "/Other", "world": old.tolist(), "time": 3},
                        {"prim": "/Other", "world": new.tolist(), "time": [1, 2]},
                        {"prim": "/Root/Arm", "world": world(stage, "/Root/Arm", 30).tolist(), "time": 30},
                        {"prim": "/Root/Arm", "world": new.tolist(), "time": [25, 28]}]}
    rewrite_file(tmp_path / "a.usda", spec, output=tmp_path / "o.usda", mode=mode, keep_children=keep_children)
    result = Usd.Stage.Open(str(tmp_path / "o.usda"))
    for t, expected in ((1.0, new), (2.0, new), (3.0, old)):
        np.testing.assert_allclose(world(result, "/Other", t), expected, atol=TOL, err_msg=f"at {t}")
    for t in (25.0, 28.0):
        np.testing.assert_allclose(world(result, "/Root/Arm", t), new, atol=TOL, err_msg=f"at {t}")
    if keep_children:  # the hand (static ops) keeps its world at every written time
        for t, expected in hand.items():
            np.testing.assert_allclose(world(result, "/Root/Arm/Hand", t), expected, atol=TOL, err_msg=f"at {t}")


def test_the_input_layer_shared_with_another_stage_is_untouched(tmp_path):
    src = tmp_path / "a.usda"
    held = animated_scene(src)  # another stage of the process, sharing the input's layer
    layer = Sdf.Layer.Find(str(src))
    text = layer.ExportToString()
    before = worlds(held, 5.0)
    squash = np.diag([0.0, 1.0, 1.0, 1.0])
    failing = {"targets": [{"prim": "/Root/Arm", "world": squash.tolist()},
                           {"prim": "/Root/Arm/Hand", "world": np.eye(4).tolist()}]}
    with pytest.raises(TargetError, match="parent world at time default is singular"):
        rewrite_file(src, failing, output=tmp_path / "failed.usda")  # after the arm was written
    rewrite_file(src, {"targets": [{"prim": "/Root/Arm", "world": np.eye(4).tolist()}], "time": 5},
                 output=tmp_path / "o.usda")
    assert not (tmp_path / "failed.usda").exists()
    assert Sdf.Layer.Find(str(src)) == layer and not layer.dirty and layer.ExportToString() == text
    after = worlds(held, 5.0)
    for path, old in before.items():
        np.testing.assert_array_equal(after[path], old)


def test_an_overlay_fallback_leaves_no_unused_op(tmp_path):
    """Shear under a non-uniform parent: the overlay keeps the input's ops (it cannot
    remove them) and adds a transform op, so the composed result has no unused op."""
    sheared_scene(tmp_path / "s.usda")
    target = np.eye(4)
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    target[:2, :2] = [[c, s], [-s, c]]
    target[3, :3] = (2, 2, 2)
    overlay = tmp_path / "fix.usda"
    report = rewrite_file(tmp_path / "s.usda", {"targets": [{"prim": "/Parent/Child", "world": target.tolist()}]},
                          output=overlay, mode="overlay")
    (result,) = report.targets
    assert "shear" in result.fallback and result.ops[-1] == "xformOp:transform"
    assert result.ops[:3] == ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"]
    assert np.max(np.abs(world(Usd.Stage.Open(str(overlay)), "/Parent/Child") - target)) <= TOL
    assert check_file(overlay, CheckOptions(select=["unused-op"])).findings == []
