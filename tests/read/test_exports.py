"""The public names of usd_xform.read: the architecture's contract, each once."""

from __future__ import annotations

import usd_xform.read as read

CONTRACT = {"open_stage", "read_op_stack", "OpStack", "OpInfo", "StackIssue", "read_stage", "StageXforms",
            "read_skeletons", "SkeletonData", "AnimationData", "ArrayIssue"}


def test_all_is_complete_and_unique():
    assert len(read.__all__) == len(set(read.__all__))
    assert CONTRACT <= set(read.__all__)
    for name in read.__all__:
        assert getattr(read, name) is not None, name
        obj = getattr(read, name)
        if callable(obj):
            assert obj.__doc__, f"{name} has no docstring"

