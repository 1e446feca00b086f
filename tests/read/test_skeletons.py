"""read_skeletons against usd-core's UsdSkel.SkeletonQuery; malformed skeletons reported."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

from tests.conftest import corpus_params
from usd_xform.read import open_stage, read_skeletons

from .stages import assert_close


def gf_array(value) -> np.ndarray:
    return np.asarray(value, dtype=np.float64).reshape(-1, 4, 4)


def path_parents(joints: list[str]) -> list[int]:
    """Parent rows from the joint paths alone (not through UsdSkel.Topology): the
    nearest ancestor path that is a joint."""
    rows = {Sdf.Path(j): i for i, j in enumerate(joints)}
    parents = []
    for joint in joints:
        ancestors = list(Sdf.Path(joint).GetAncestorsRange())[1:]  # nearest first, self excluded
        parents.append(next((rows[a] for a in ancestors if a in rows), -1))
    return parents


@pytest.mark.corpus
@pytest.mark.parametrize("path", corpus_params())
def test_corpus_skeletons_agree_with_skeleton_query(path):
    stage = open_stage(path)
    skeletons = read_skeletons(stage)
    expected = [p for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies())
                if p.IsA(UsdSkel.Skeleton)]
    assert [s.path for s in skeletons] == [p.GetPath().pathString for p in expected]
    cache = UsdSkel.Cache()
    for skel in skeletons:
        query = cache.GetSkelQuery(UsdSkel.Skeleton(skel.prim))
        assert skel.issues == []
        assert skel.joints == [str(j) for j in query.GetJointOrder()]
        assert skel.parent_index.tolist() == path_parents(skel.joints)
        assert_close(skel.bind, gf_array(query.GetJointWorldBindTransforms()), what="bind")
        rest = gf_array(query.ComputeJointLocalTransforms(Usd.TimeCode.Default(), True))
        assert_close(skel.rest, rest, what="rest")
        assert_close(skel.joint_locals(at_rest=True), rest, what="rest locals")
        assert_close(skel.joint_skel_transforms(at_rest=True),
                     gf_array(query.ComputeJointSkelTransforms(Usd.TimeCode.Default(), True)), what="rest skel")
        world = UsdGeom.XformCache().GetLocalToWorldTransform(skel.prim)
        assert_close(skel.world, np.array(world), what="world")
        anim = skel.animation
        anim_query = query.GetAnimQuery()
        assert (anim is None) == (not anim_query)
        if anim is None:
            continue
        assert anim.path == anim_query.GetPrim().GetPath().pathString
        assert anim.issues == [] and anim.valid.all()
        assert anim.joints == [str(j) for j in anim_query.GetJointOrder()]
        assert anim.times.tolist() == list(anim_query.GetJointTransformTimeSamples())
        for time in [None, *anim.times.tolist()]:
            code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
            assert_close(skel.joint_locals(time), gf_array(query.ComputeJointLocalTransforms(code)),
                         what=f"locals at {time}")
            assert_close(skel.joint_skel_transforms(time), gf_array(query.ComputeJointSkelTransforms(code)),
                         what=f"skel at {time}")
        k = len(anim.times) // 2
        t, r, s = anim_query.ComputeJointLocalTransformComponents(Usd.TimeCode(anim.times[k]))
        np.testing.assert_array_equal(anim.translations[k], np.asarray(t, dtype=np.float64))
        np.testing.assert_array_equal(anim.scales[k], np.asarray(s, dtype=np.float64))
        wxyz = np.array([[q.GetReal(), *q.GetImaginary()] for q in r])
        np.testing.assert_array_equal(anim.rotations[k], wxyz)


def make_skeleton(stage, path="/Root/Skel", joints=("A", "A/B", "A/B/C", "D/E")):
    UsdSkel.Root.Define(stage, "/Root")
    skel = UsdSkel.Skeleton.Define(stage, path)
    skel.GetJointsAttr().Set(Vt.TokenArray(list(joints)))
    rng = np.random.default_rng(0)
    rest = []
    for _ in joints:
        m = Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(*rng.normal(size=3)), float(rng.uniform(-90, 90))))
        m.SetTranslateOnly(Gf.Vec3d(*rng.normal(size=3)))
        rest.append(m)
    skel.GetRestTransformsAttr().Set(Vt.Matrix4dArray(rest))
    skel.GetBindTransformsAttr().Set(Vt.Matrix4dArray(rest))
    return skel


def make_animation(stage, skel, joints, times=(1.0, 2.0), path="/Root/Anim"):
    anim = UsdSkel.Animation.Define(stage, path)
    anim.GetJointsAttr().Set(Vt.TokenArray(list(joints)))
    rng = np.random.default_rng(1)
    for t in times:
        anim.GetTranslationsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(*rng.normal(size=3)) for _ in joints]), t)
        quats = []
        for _ in joints:
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            quats.append(Gf.Quatf(*q.tolist()))
        anim.GetRotationsAttr().Set(Vt.QuatfArray(quats), t)
        anim.GetScalesAttr().Set(Vt.Vec3hArray([Gf.Vec3h(*rng.uniform(0.5, 2, 3)) for _ in joints]), t)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    return anim


def test_subset_animation_in_another_order():
    stage = Usd.Stage.CreateInMemory()
    skel = make_skeleton(stage, joints=("A", "A/B", "A/B/C", "D/E", "A/B/x/F"))
    make_animation(stage, skel, ["A/B/C", "A"])
    (data,) = read_skeletons(stage)
    assert data.joints == ["A", "A/B", "A/B/C", "D/E", "A/B/x/F"]
    # D is no joint and D/E has no joint ancestor: a root; A/B/x is no joint: A/B/x/F hangs under A/B
    assert data.parent_index.tolist() == [-1, 0, 1, -1, 1]
    assert data.parent_index.tolist() == path_parents(data.joints)
    assert data.parent == "/Root"
    anim = data.animation
    assert anim.joint_index.tolist() == [2, 0]
    assert anim.translations.shape == (2, 2, 3) and anim.rotations.shape == (2, 2, 4)
    assert anim.default_rotations is None
    query = UsdSkel.Cache().GetSkelQuery(skel)
    for t in anim.times:
        assert_close(data.joint_locals(t), gf_array(query.ComputeJointLocalTransforms(Usd.TimeCode(t))))
        assert_close(data.joint_skel_transforms(t), gf_array(query.ComputeJointSkelTransforms(Usd.TimeCode(t))))
    assert_close(data.joint_locals(None), data.rest)  # no default values: the rest pose, as usd-core
    with pytest.raises(ValueError, match="not a sample time"):
        data.joint_locals(1.5)


def test_rotations_as_authored_not_normalized():
    stage = Usd.Stage.CreateInMemory()
    skel = make_skeleton(stage, joints=("A",))
    anim = make_animation(stage, skel, ["A"], times=(0.0,))
    anim.GetRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(2.0, 0.0, 0.0, 0.0)]), 0.0)
    (data,) = read_skeletons(stage)
    assert data.animation.rotations[0, 0].tolist() == [2.0, 0.0, 0.0, 0.0]
    query = UsdSkel.Cache().GetSkelQuery(skel)
    assert_close(data.joint_locals(0.0), gf_array(query.ComputeJointLocalTransforms(Usd.TimeCode(0.0))))


def test_malformed_skeleton_and_animation_are_reported():
    stage = Usd.Stage.CreateInMemory()
    skel = make_skeleton(stage)
    skel.GetBindTransformsAttr().Set(Vt.Matrix4dArray([Gf.Matrix4d(1.0)] * 2))  # short
    skel.GetRestTransformsAttr().Clear()
    anim = make_animation(stage, skel, ["A", "A/B", "Nope"], times=(1.0, 2.0, 3.0))
    anim.GetScalesAttr().Clear()
    anim.GetRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(1.0)]), 2.0)  # short at one time
    (data,) = read_skeletons(stage)
    assert data.bind.shape == (4, 4, 4) and data.rest.shape == (4, 4, 4)
    assert_close(data.bind[2:], np.broadcast_to(np.eye(4), (2, 4, 4)))
    assert any("bindTransforms has 2 entries for 4 joints" in i for i in data.issues)
    assert any("restTransforms not authored" in i for i in data.issues)
    issues = data.animation.issues
    assert any("'Nope'" in i for i in issues)
    assert any("scales not authored" in i for i in issues)
    assert any("rotations has 1 entries for 3 joints at time 2" in i for i in issues)
    assert data.animation.joint_index.tolist() == [0, 1, -1]
    assert data.animation.valid.tolist() == [False, False, False]  # no scales at any time
    assert data.animation.scales.shape == (3, 3, 3) and (data.animation.scales == 1.0).all()
    for message in data.issues + issues:
        assert "\n" not in message and message.startswith("/Root/")


def test_invalid_topology_is_reported():
    stage = Usd.Stage.CreateInMemory()
    make_skeleton(stage, joints=("A/B", "A"))  # child listed before its parent
    (data,) = read_skeletons(stage)
    assert any("invalid joint topology" in i for i in data.issues)


TOPOLOGIES = [
    ["A/B", "A"], ["A", "A/B", "A"], ["A", "B/C", "B"], ["A", "A/B/C"], [], ["A/B/C", "A/B", "A"],
    ["Hips", "Hips/Spine", "Hips/Spine/Neck", "Hips/Left_Leg", "Tail/Tip"], ["_a1", "_a1/b_2", "_a1/b_2/c"],
    ["A", "A//B"], ["/A", "/A/B"], ["A", "A/B.c"], ["Hé", "Hé/B"], ["1A", "1A/B"], ["A", "A/../B"],
]


@pytest.mark.parametrize("joints", TOPOLOGIES, ids=[",".join(j) or "none" for j in TOPOLOGIES])
def test_joint_topology_is_usd_cores(joints):
    """Parents and validity as UsdSkel.Topology gives them, whether the joint paths are
    read as strings (identifiers only) or handed to usd-core (anything else)."""
    from usd_xform.read.opening import captured_diagnostics
    from usd_xform.read.skeletons import _topology

    tokens = Vt.TokenArray(joints)
    with captured_diagnostics():
        topology = UsdSkel.Topology(tokens)
        parents, ok, reason = _topology(tokens, list(joints))
    assert parents.tolist() == list(topology.GetParentIndices())
    assert (ok, reason) == tuple(topology.Validate())


def test_empty_skeleton():
    stage = Usd.Stage.CreateInMemory()
    UsdSkel.Skeleton.Define(stage, "/Skel")
    (data,) = read_skeletons(stage)
    assert data.joints == [] and data.bind.shape == (0, 4, 4) and data.parent is None
    assert data.animation is None and any("no joints" in i for i in data.issues)
    assert data.joint_skel_transforms().shape == (0, 4, 4)


#: Arrays authored with another value type than the schema's (crafted hostile input):
#: usd-core reads none of them; the reader reports each and keeps its shapes.
WRONG_TYPES = '''#usda 1.0
def SkelRoot "Root"
{
    def Skeleton "Skel" (prepend apiSchemas = ["SkelBindingAPI"])
    {
        uniform token[] joints = ["A", "A/B"]
        uniform token[] bindTransforms = ["a", "b"]
        uniform float restTransforms = 3
        rel skel:animationSource = </Root/Anim>
    }
    def SkelAnimation "Anim"
    {
        uniform token[] joints = ["A", "A/B"]
        matrix4d[] rotations = [((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))]
        double3[] translations.timeSamples = {1: [(1, 2, 3), (4, 5, 6)], 2: [(1, 2, 3), (4, 5, 6)]}
        float3[] scales = [(1, 2, 3), (1, 1, 1)]
    }
    def Skeleton "Floats" (prepend apiSchemas = ["SkelBindingAPI"])
    {
        uniform float joints = 2
        uniform double[] bindTransforms = [1, 2, 3]
    }
}
'''


def test_wrong_value_types_are_reported_like_usd_core_reads_them():
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(WRONG_TYPES)
    stage = Usd.Stage.Open(layer)
    skel, floats = read_skeletons(stage)
    assert skel.bind.shape == skel.rest.shape == (2, 4, 4) and (skel.bind == np.eye(4)).all()
    assert [(i.prim, i.attr, i.kind, i.time, i.data) for i in skel.array_issues] == [
        ("/Root/Skel", "bindTransforms", "type", None, {"type": "token[]", "expected": "matrix4d[]"}),
        ("/Root/Skel", "restTransforms", "type", None, {"type": "float", "expected": "matrix4d[]"}),
    ]
    anim = skel.animation
    assert [(i.attr, i.kind, i.time, i.data) for i in anim.array_issues] == [
        ("translations", "type", 1.0, {"type": "double3[]", "expected": "float3[]", "times": 2}),
        ("rotations", "type", None, {"type": "matrix4d[]", "expected": "quatf[]"}),
        ("scales", "type", None, {"type": "float3[]", "expected": "half3[]"}),
    ]
    assert not anim.valid.any() and anim.default_rotations is None and anim.default_scales is None
    assert (anim.translations == 0).all() and (anim.rotations == [1, 0, 0, 0]).all()
    query = UsdSkel.Cache().GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/Root/Skel")))
    for t in (1.0, 2.0):  # usd-core cannot read the animation either: the rest pose, as ours
        assert not query.ComputeJointLocalTransforms(Usd.TimeCode(t))
        assert_close(skel.joint_locals(t), skel.rest)
    assert floats.joints == [] and [(i.attr, i.data["type"]) for i in floats.array_issues] == [
        ("joints", "float"), ("bindTransforms", "double[]")]
    for message in skel.issues + anim.issues + floats.issues:
        assert "\n" not in message and message.startswith("/Root/")


def test_mismatched_lengths_are_array_issues_without_reading_the_excess():
    stage = Usd.Stage.CreateInMemory()
    skel = make_skeleton(stage, joints=("A", "A/B"))
    skel.GetBindTransformsAttr().Set(Vt.Matrix4dArray(100_000, Gf.Matrix4d(2.0)))
    anim = make_animation(stage, skel, ["A", "A/B"], times=(1.0, 2.0, 3.0))
    anim.GetRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(1.0)] * 5), 2.0)
    anim.GetRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(1.0)]), 3.0)
    (data,) = read_skeletons(stage)
    assert data.bind.shape == (2, 4, 4) and (data.bind == np.diag([2.0, 2, 2, 2])).all()
    assert [(i.attr, i.kind, i.time, i.data) for i in data.array_issues] == [
        ("bindTransforms", "length", None, {"entries": 100_000, "joints": 2})]
    assert [(i.attr, i.kind, i.time, i.data) for i in data.animation.array_issues] == [
        ("rotations", "length", 2.0, {"entries": 5, "joints": 2, "times": 2})]
    assert data.animation.valid.tolist() == [True, False, False]
    assert data.array_issues[0].message in data.issues


#: Where a skeleton's animation comes from: its own binding, a SkelRoot's (inherited),
#: a target that is no SkelAnimation, two targets, an explicit unbinding below a bound
#: SkelRoot, an invalid topology, an instanced skeleton.
ANIMATION_SOURCES = '''#usda 1.0
def SkelRoot "Inherited" (prepend apiSchemas = ["SkelBindingAPI"])
{
    rel skel:animationSource = </Inherited/Anim>
    def Skeleton "Skel"
    {
        uniform token[] joints = ["A", "A/B"]
    }
    def Skeleton "Unbound" (prepend apiSchemas = ["SkelBindingAPI"])
    {
        uniform token[] joints = ["A"]
        rel skel:animationSource = None
    }
    def SkelAnimation "Anim"
    {
        uniform token[] joints = ["A", "A/B"]
    }
}
def SkelRoot "Own"
{
    def Skeleton "NotAnimation" (prepend apiSchemas = ["SkelBindingAPI"])
    {
        uniform token[] joints = ["A"]
        rel skel:animationSource = </Own/Xf>
    }
    def Skeleton "Two" (prepend apiSchemas = ["SkelBindingAPI"])
    {
        uniform token[] joints = ["A"]
        rel skel:animationSource = [</Own/Anim>, </Own/Other>]
    }
    def Skeleton "BadTopology" (prepend apiSchemas = ["SkelBindingAPI"])
    {
        uniform token[] joints = ["A/B", "A"]
        rel skel:animationSource = </Own/Anim>
    }
    def Xform "Xf"
    {
    }
    def SkelAnimation "Anim"
    {
        uniform token[] joints = ["A"]
    }
    def SkelAnimation "Other"
    {
        uniform token[] joints = ["A"]
    }
}
def SkelRoot "Proto" (prepend apiSchemas = ["SkelBindingAPI"])
{
    rel skel:animationSource = </Proto/Anim>
    def Skeleton "Skel"
    {
        uniform token[] joints = ["A"]
    }
    def SkelAnimation "Anim"
    {
        uniform token[] joints = ["A"]
    }
}
def Xform "Instance" (
    instanceable = true
    prepend references = </Proto>
)
{
}
'''


def test_animation_source_resolves_as_the_skeleton_query():
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(ANIMATION_SOURCES)
    stage = Usd.Stage.Open(layer)
    skeletons = read_skeletons(stage)
    assert len(skeletons) == 7  # the instanced one through its instance proxy
    cache = UsdSkel.Cache()
    found = {}
    for skel in skeletons:
        query = cache.GetSkelQuery(UsdSkel.Skeleton(skel.prim))
        anim_query = query.GetAnimQuery() if query else None
        expected = anim_query.GetPrim().GetPath().pathString if anim_query else None
        found[skel.path] = skel.animation.path if skel.animation else None
        assert found[skel.path] == expected, skel.path
    assert found["/Inherited/Skel"] == "/Inherited/Anim" and found["/Instance/Skel"].endswith("/Anim")
    assert found["/Own/NotAnimation"] is None and found["/Own/BadTopology"] is None
