"""Per-rule bad and clean stages as usda text, written to tmp_path by the tests and
opened by usd-core (so the parser, not the test, decides what each stack is)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

#: A MaterialX look present on disk (this usd-core has no MaterialX plugin), named by its
#: absolute path so that a case's stage may be written anywhere.
LOOK = (Path(__file__).parent / "hero_look.mtlx").as_posix()

HEADER = '#usda 1.0\n(\n    upAxis = "Y"\n)\n\n'


def xform(name: str, body: str, children: str = "") -> str:
    """A ``def Xform`` block with ``body`` lines (indented) and nested children."""
    inner = "".join(f"    {line}\n" for line in body.strip().splitlines())
    nested = "".join(f"    {line}\n" if line else "\n" for line in children.strip("\n").splitlines())
    return f'def Xform "{name}"\n{{\n{inner}{nested}}}\n'


def instancer(name: str, body: str, targets: str | None = None) -> str:
    """A ``def PointInstancer`` block with ``body`` lines, one prototype child ``Proto``
    and ``prototypes`` targeting it (or ``targets``)."""
    inner = "".join(f"    {line}\n" for line in body.strip().splitlines())
    rel = targets or f"</{name}/Proto>"
    return f'def PointInstancer "{name}"\n{{\n    rel prototypes = {rel}\n{inner}    def Scope "Proto"\n    {{\n    }}\n}}\n'


@dataclass(frozen=True)
class Case:
    """A rule's bad stage, what it must report, and a clean twin with no finding of it.

    ``expected`` lists ``(prim, time, attr)`` of every finding of the rule, in report order.
    """

    slug: str
    bad: str
    clean: str
    expected: list


SHEAR = "((1, 0.5, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))"
MOVED = "((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (4, 5, 6, 1))"

CASES = [
    Case(
        "sheared-local",
        xform("Sheared", f'matrix4d xformOp:transform = {SHEAR}\nuniform token[] xformOpOrder = ["xformOp:transform"]')
        + xform(
            "Animated",
            "double3 xformOp:translate = (1, 2, 3)\n"
            "float3 xformOp:scale = (1, 2, 1)\n"
            "float xformOp:rotateZ.timeSamples = {1: 0, 2: 30}\n"
            # scale is more local than the rotation: R @ S ... shear once the angle is not 0
            'uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:scale", "xformOp:rotateZ"]',
        ),
        xform("Fine", "float3 xformOp:rotateXYZ = (10, 20, 30)\nfloat3 xformOp:scale = (1, 2, 3)\n"
                      'uniform token[] xformOpOrder = ["xformOp:rotateXYZ", "xformOp:scale"]'),
        [("/Animated", 2.0, "xformOpOrder"), ("/Sheared", None, "xformOp:transform")],
    ),
    Case(
        "sheared-world",
        xform(
            "Stretched",
            'float3 xformOp:scale = (1, 3, 1)\nuniform token[] xformOpOrder = ["xformOp:scale"]',
            xform("Rotated", 'float xformOp:rotateZ = 45\nuniform token[] xformOpOrder = ["xformOp:rotateZ"]',
                  xform("Leaf", 'double3 xformOp:translate = (1, 0, 0)\nuniform token[] xformOpOrder = ["xformOp:translate"]'))
            + xform("Reset", 'float xformOp:rotateZ = 45\nuniform token[] xformOpOrder = ["!resetXformStack!", "xformOp:rotateZ"]'),
        ),
        xform(
            "Uniform",
            'float3 xformOp:scale = (3, 3, 3)\nuniform token[] xformOpOrder = ["xformOp:scale"]',
            xform("Rotated", 'float xformOp:rotateZ = 45\nuniform token[] xformOpOrder = ["xformOp:rotateZ"]'),
        ),
        [("/Stretched/Rotated", None, None), ("/Stretched/Rotated/Leaf", None, None)],
    ),
    Case(
        "negative-determinant",
        xform("Mirrored", 'float3 xformOp:scale = (-1, 1, 1)\ndouble3 xformOp:translate = (1, 0, 0)\n'
                          'uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:scale"]'),
        xform("Plain", 'float3 xformOp:scale = (-1, -1, 1)\nuniform token[] xformOpOrder = ["xformOp:scale"]'),
        [("/Mirrored", None, "xformOp:scale")],
    ),
    Case(
        "singular",
        xform("Collapsing", "float3 xformOp:scale.timeSamples = {1: (1, 1, 1), 2: (1, 0, 1), 3: (1, 1, 1)}\n"
                            'uniform token[] xformOpOrder = ["xformOp:scale"]'),
        xform("Small", 'float3 xformOp:scale = (0.01, 0.01, 0.01)\nuniform token[] xformOpOrder = ["xformOp:scale"]'),
        [("/Collapsing", 2.0, "xformOp:scale")],
    ),
    Case(
        "non-finite",
        xform("Broken", 'double3 xformOp:translate = (0, nan, 0)\nfloat3 xformOp:scale = (1, 1, 1)\n'
                        'uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:scale"]')
        + xform("Infinite", 'float3 xformOp:scale.timeSamples = {5: (1, inf, 1)}\nuniform token[] xformOpOrder = ["xformOp:scale"]'),
        xform("Finite", 'double3 xformOp:translate = (0, 1e30, 0)\nuniform token[] xformOpOrder = ["xformOp:translate"]'),
        [("/Broken", None, "xformOp:translate"), ("/Infinite", 5.0, "xformOp:scale")],
    ),
    Case(
        "non-unit-quaternion",
        xform("Long", 'quatf xformOp:orient = (2, 0, 0, 0)\nuniform token[] xformOpOrder = ["xformOp:orient"]')
        + xform("Zero", "quatd xformOp:orient.timeSamples = {1: (1, 0, 0, 0), 2: (0, 0, 0, 0)}\n"
                        'uniform token[] xformOpOrder = ["xformOp:orient"]'),
        xform("Unit", 'quatf xformOp:orient = (0.70710677, 0, 0.70710677, 0)\nuniform token[] xformOpOrder = ["xformOp:orient"]'),
        [("/Long", None, "xformOp:orient"), ("/Zero", 2.0, "xformOp:orient")],
    ),
    Case(
        "projective-matrix",
        xform("Projective", 'matrix4d xformOp:transform = ((1, 0, 0, 0.5), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))\n'
                            'uniform token[] xformOpOrder = ["xformOp:transform"]'),
        xform("Affine", f'matrix4d xformOp:transform = {MOVED}\nuniform token[] xformOpOrder = ["xformOp:transform"]'),
        [("/Projective", None, "xformOp:transform")],
    ),
    Case(
        "op-order-missing-op",
        xform("Dangling", 'double3 xformOp:translate = (1, 2, 3)\n'
                          'uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]'),
        xform("Complete", 'double3 xformOp:translate = (1, 2, 3)\nuniform token[] xformOpOrder = ["xformOp:translate"]'),
        [("/Dangling", None, "xformOpOrder")],
    ),
    Case(
        "misplaced-reset-xform-stack",
        xform("Misplaced", f'matrix4d xformOp:transform = {MOVED}\n'
                           'uniform token[] xformOpOrder = ["xformOp:transform", "!resetXformStack!"]'),
        xform("First", f'matrix4d xformOp:transform = {MOVED}\n'
                       'uniform token[] xformOpOrder = ["!resetXformStack!", "xformOp:transform"]'),
        [("/Misplaced", None, "xformOpOrder")],
    ),
    Case(
        "unknown-op-token",
        xform("Glued", f'matrix4d xformOp:transform = {MOVED}\n'
                       'uniform token[] xformOpOrder = ["!resetXformStack!xformOp:transform"]'),
        xform("Split", f'matrix4d xformOp:transform = {MOVED}\n'
                       'uniform token[] xformOpOrder = ["!resetXformStack!", "xformOp:transform"]'),
        [("/Glued", None, "xformOpOrder")],
    ),
    Case(
        "op-wrong-value-type",
        xform("Scalar", 'float xformOp:translate = 5\nuniform token[] xformOpOrder = ["xformOp:translate"]'),
        xform("Vector", 'double3 xformOp:translate = (5, 0, 0)\nuniform token[] xformOpOrder = ["xformOp:translate"]'),
        [("/Scalar", None, "xformOpOrder")],
    ),
    Case(
        "skel-array-mismatch",
        '''def Skeleton "Skel" (prepend apiSchemas = ["SkelBindingAPI"])
{
    uniform token[] joints = ["Hips", "Hips/L"]
    uniform matrix4d[] bindTransforms = [((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0,0,1))]
    uniform token[] restTransforms = ["a", "b"]
    rel skel:animationSource = </Anim>
}
def SkelAnimation "Anim"
{
    uniform token[] joints = ["Hips", "Hips/L"]
    float3[] translations = [(0, 0, 0), (1, 0, 0)]
    quatf[] rotations.timeSamples = {1: [(1, 0, 0, 0), (1, 0, 0, 0)], 2: [(1, 0, 0, 0)]}
    float3[] scales = [(1, 1, 1), (1, 1, 1)]
}
''',
        '''def Skeleton "Skel" (prepend apiSchemas = ["SkelBindingAPI"])
{
    uniform token[] joints = ["Hips", "Hips/L"]
    uniform matrix4d[] bindTransforms = [((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0,0,1)), ((1,0,0,0),(0,1,0,0),(0,0,1,0),(1,0,0,1))]
    uniform matrix4d[] restTransforms = [((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0,0,1)), ((1,0,0,0),(0,1,0,0),(0,0,1,0),(1,0,0,1))]
    rel skel:animationSource = </Anim>
}
def SkelAnimation "Anim"
{
    uniform token[] joints = ["Hips", "Hips/L"]
    float3[] translations = [(0, 0, 0), (1, 0, 0)]
    quatf[] rotations.timeSamples = {1: [(1, 0, 0, 0), (1, 0, 0, 0)], 2: [(1, 0, 0, 0), (1, 0, 0, 0)]}
    half3[] scales = [(1, 1, 1), (1, 1, 1)]
}
''',
        [("/Anim", None, "scales"), ("/Anim", 2.0, "rotations"), ("/Skel", None, "bindTransforms"),
         ("/Skel", None, "restTransforms")],
    ),
    Case(
        "invert-missing-op",
        xform("Pivotless", 'double3 xformOp:translate = (1, 0, 0)\n'
                           'uniform token[] xformOpOrder = ["xformOp:translate", "!invert!xformOp:translate:pivot"]'),
        xform("Pivoted", 'double3 xformOp:translate = (1, 0, 0)\ndouble3 xformOp:translate:pivot = (0, 1, 0)\n'
                         'uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:translate:pivot", '
                         '"!invert!xformOp:translate:pivot"]'),
        [("/Pivotless", None, "xformOpOrder")],
    ),
    Case(
        "unused-op",
        xform("Leftover", 'double3 xformOp:translate = (1, 0, 0)\nfloat3 xformOp:scale = (2, 2, 2)\n'
                          'uniform token[] xformOpOrder = ["xformOp:translate"]'),
        xform("Used", 'double3 xformOp:translate = (1, 0, 0)\nfloat3 xformOp:scale = (2, 2, 2)\n'
                      'uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:scale"]'),
        [("/Leftover", None, "xformOp:scale")],
    ),
    Case(
        "xform-common-api-incompatible",
        xform("Matrix", f'matrix4d xformOp:transform = {MOVED}\nuniform token[] xformOpOrder = ["xformOp:transform"]'),
        xform("Common", 'double3 xformOp:translate = (1, 2, 3)\nfloat3 xformOp:rotateXYZ = (0, 90, 0)\n'
                        'float3 xformOp:scale = (1, 2, 1)\n'
                        'uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"]'),
        [("/Matrix", None, "xformOpOrder")],
    ),
    Case(
        "euler-discontinuity",
        xform("Flip", "float3 xformOp:rotateXYZ.timeSamples = {1: (0, 0, 170), 2: (0, 0, -170), 3: (0, 0, -160)}\n"
                      'uniform token[] xformOpOrder = ["xformOp:rotateXYZ"]')
        + xform("Wrap", "double xformOp:rotateY.timeSamples = {0: 350, 1: 5}\n"
                        'uniform token[] xformOpOrder = ["xformOp:rotateY"]'),
        xform("Smooth", "float3 xformOp:rotateXYZ.timeSamples = {1: (0, 0, 170), 2: (0, 0, 190), 3: (0, 0, 200)}\n"
                        'uniform token[] xformOpOrder = ["xformOp:rotateXYZ"]'),
        [("/Flip", 2.0, "xformOp:rotateXYZ"), ("/Wrap", 1.0, "xformOp:rotateY")],
    ),
    Case(
        "instancer-array-mismatch",
        instancer("Trees", "int[] protoIndices = [0, 0, 0]\npoint3f[] positions = [(0, 0, 0), (1, 0, 0), (2, 0, 0)]\n"
                           "quath[] orientations = [(1, 0, 0, 0), (1, 0, 0, 0)]\n"
                           "float3[] scales.timeSamples = {1: [(1, 1, 1), (1, 1, 1), (1, 1, 1)], 2: [(1, 1, 1)]}"),
        instancer("Orchard", "int[] protoIndices = [0, 0]\npoint3f[] positions = [(0, 0, 0), (1, 0, 0)]\n"
                             "quath[] orientations = [(1, 0, 0, 0), (1, 0, 0, 0)]"),
        [("/Trees", None, "orientations")],
    ),
    Case(
        "instancer-proto-index",
        instancer("Rocks", "int[] protoIndices = [0, 1, -1]\npoint3f[] positions = [(0, 0, 0), (1, 0, 0), (2, 0, 0)]")
        + instancer("Bushes", "int[] protoIndices = [0]\npoint3f[] positions = [(0, 0, 0)]", targets="</Nowhere>"),
        instancer("Hedges", "int[] protoIndices = [0, 0]\npoint3f[] positions = [(0, 0, 0), (1, 0, 0)]"),
        [("/Bushes", None, "prototypes"), ("/Rocks", None, "protoIndices"), ("/Rocks", None, "protoIndices")],
    ),
    Case(
        "unresolved-layer",
        'def Xform "Set" (\n    prepend references = @./no_such_asset.usda@\n)\n{\n}\n',
        xform("Stage", 'double3 xformOp:translate = (1, 0, 0)\nuniform token[] xformOpOrder = ["xformOp:translate"]'),
        [("/Set", None, None)],
    ),
    Case(
        "unavailable-file-format",
        f'def Xform "Hero" (\n    prepend references = @{LOOK}@</Hero>\n)\n{{\n}}\n'
        f'def Xform "Sidekick" (\n    prepend references = @{LOOK}@</Hero>\n)\n{{\n}}\n',
        xform("Stage", 'double3 xformOp:translate = (1, 0, 0)\nuniform token[] xformOpOrder = ["xformOp:translate"]'),
        [("/Hero", None, None)],
    ),
    Case(
        # alone, the rule judges no entry's use (no other rule ran): only names and values
        "unused-suppression",
        'def Xform "Typo" (\n    customData = {\n        dictionary usdXform = {\n'
        '            string[] ignore = ["XF03", "XF003"]\n        }\n    }\n)\n{\n}\n'
        'def Xform "Wrong" (\n    customData = {\n        dictionary usdXform = {\n'
        '            int ignore = 3\n        }\n    }\n)\n{\n}\n',
        'def Xform "Prop" (\n    customData = {\n        dictionary usdXform = {\n'
        '            string[] ignore = ["negative-determinant", "unused-suppression"]\n        }\n    }\n)\n{\n}\n',
        [("/Typo", None, None), ("/Wrong", None, None)],
    ),
]

#: A skeleton with a reflected bind joint (Hips/R), a singular rest joint (Hips/L) and
#: an animation whose sample 2 has a non-unit rotation and a zero scale on Hips/L and a
#: NaN translation on Hips/R.
SKELETON = HEADER + '''def SkelRoot "Root"
{
    def Skeleton "Skel" (
        prepend apiSchemas = ["SkelBindingAPI"]
    )
    {
        uniform token[] joints = ["Hips", "Hips/L", "Hips/R"]
        uniform matrix4d[] bindTransforms = [((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,1,0,1)), ((1,0,0,0),(0,1,0,0),(0,0,1,0),(1,1,0,1)), ((-1,0,0,0),(0,1,0,0),(0,0,1,0),(-1,1,0,1))]
        uniform matrix4d[] restTransforms = [((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,1,0,1)), ((1,0,0,0),(0,0,0,0),(0,0,1,0),(1,0,0,1)), ((1,0,0,0),(0,1,0,0),(0,0,1,0),(-1,0,0,1))]
        rel skel:animationSource = </Root/Skel/Anim>

        def SkelAnimation "Anim"
        {
            uniform token[] joints = ["Hips/L", "Hips/R"]
            float3[] translations.timeSamples = {1: [(1, 0, 0), (-1, 0, 0)], 2: [(1, 0, 0), (nan, 0, 0)]}
            quatf[] rotations.timeSamples = {1: [(1, 0, 0, 0), (1, 0, 0, 0)], 2: [(0.5, 0, 0, 0), (1, 0, 0, 0)]}
            half3[] scales.timeSamples = {1: [(1, 1, 1), (1, 1, 1)], 2: [(0, 1, 1), (1, 1, 1)]}
        }
    }
}
'''
